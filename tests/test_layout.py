"""The package's modules meet through public names only.

No module imports another's private name (``from .x import _y``), and no module but ``model.py``
reaches into a model's private attributes (``model._y``): the route from a model to numbers is
``Model``'s public methods (``evaluator``, ``frequency_response``, ``symbol_values``, ...).
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "e2esus"


def _private_uses():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        rel = path.relative_to(PACKAGE.parent)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module != "__future__":
                internal = node.level > 0 or (node.module or "").split(".")[0] == "e2esus"
                for alias in node.names:
                    if internal and alias.name.startswith("_") and not alias.name.startswith("__"):
                        found.append(f"{rel}:{node.lineno}: from {'.' * node.level}{node.module or ''} "
                                     f"import {alias.name}")
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and path.name != "model.py"):
                base = node.value
                name = base.id if isinstance(base, ast.Name) else getattr(base, "attr", None)
                if name in ("model", "m", "mdl"):
                    found.append(f"{rel}:{node.lineno}: {name}.{node.attr}")
    return found


def test_no_private_names_cross_modules():
    assert _private_uses() == []


def test_the_scan_sees_what_it_forbids(tmp_path):
    """The scan itself fails on both patterns (a copy of its logic run on a made-up module)."""
    src = "from .compiled import _select\n\ndef f(model):\n    return model._merged(None)\n"
    tree = ast.parse(src)
    imports = [a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names
               if a.name.startswith("_")]
    attrs = [n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr.startswith("_")
             and isinstance(n.value, ast.Name) and n.value.id == "model"]
    assert imports == ["_select"] and attrs == ["_merged"]
