"""The structure libraries' key covers every source file the code generation imports."""

import ast
import importlib.util
from pathlib import Path

from e2esus.backends.compiled import code_generation_modules


def _closure(start):
    """The package modules ``start`` imports, transitively (resolved by importlib, not by path arithmetic)."""
    seen, todo = set(), [start]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None or not name.startswith("e2esus"):
            continue
        seen.add(name)
        package = name if spec.submodule_search_locations else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(Path(spec.origin).read_text())):
            if isinstance(node, ast.Import):
                todo.extend(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                mod = importlib.util.resolve_name("." * node.level + (node.module or ""), package) \
                    if node.level else node.module
                todo.append(mod)
                for a in node.names:
                    full = f"{mod}.{a.name}"
                    try:
                        if importlib.util.find_spec(full) is not None:
                            todo.append(full)
                    except ModuleNotFoundError:
                        pass
    return {Path(importlib.util.find_spec(n).origin).resolve() for n in seen}


def test_the_key_covers_the_import_closure_of_the_code_generation():
    got = set(code_generation_modules())
    assert got == _closure("e2esus.backends.compiled")
    names = {p.name for p in got}
    # what decides the generated code: the pivot order, the elimination, the translation, the lanes
    assert {"ordering.py", "csolve.py", "translate.py", "casadi_complex.py", "lanes.py"} <= names
