"""The import graph of the ``e2esus`` package: no cycles, and the command line is a leaf.

Every module of the package is parsed with :mod:`ast` (nothing is imported)
and every ``import`` / ``from ... import`` statement counts, wherever it is:
at module level, inside functions, under ``if``/``try``.  Relative imports are
resolved to absolute module names.  An import names a dependency on

* ``import e2esus.a.b``: the module ``e2esus.a.b`` (a package stands for its
  ``__init__.py``);
* ``from e2esus.a import b``: the submodule ``e2esus.a.b`` if there is one,
  otherwise the module ``e2esus.a`` (the name ``b`` is defined in it);
* a name that is neither a module nor in a module of the package (e.g.
  ``e2esus.a.missing``): its longest prefix that is a module.

The parent packages that Python imports implicitly before a submodule are not
counted, or every ``from .x import y`` in a package would close a cycle
through the package's ``__init__.py``.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import e2esus

PACKAGE = "e2esus"
CLI = "e2esus.cli"


# -- the graph ----------------------------------------------------------------------
def package_modules(root, package):
    """``{module name: path}`` of every ``.py`` file under ``root`` (the directory of ``package``)."""
    root = Path(root)
    mods = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).with_suffix("")
        parts = [package, *rel.parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = path
    return mods


def _is_package(path):
    return path.name == "__init__.py"


def _resolve_base(module, path, node):
    """Absolute name of the module ``node`` (an ``ImportFrom``) imports from."""
    if node.level == 0:
        return node.module
    package = module if _is_package(path) else module.rpartition(".")[0]
    parts = package.split(".")
    if node.level - 1 >= len(parts):
        raise ValueError(f"{path}:{node.lineno}: relative import beyond the top-level package")
    base = ".".join(parts[:len(parts) - (node.level - 1)])
    return f"{base}.{node.module}" if node.module else base


def _known_prefix(name, modules):
    """The longest prefix of the dotted ``name`` that is a module of the package, or ``None``."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        cand = ".".join(parts[:n])
        if cand in modules:
            return cand
    return None


def import_edges(modules, package):
    """``{(importer, imported): [line numbers]}`` between modules of ``package``."""
    edges = {}

    def add(src, target, line):
        dep = _known_prefix(target, modules)
        if dep is not None:
            edges.setdefault((src, dep), []).append(line)

    inside = lambda name: name == package or name.startswith(package + ".")  # noqa: E731
    for module, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if inside(alias.name):
                        add(module, alias.name, node.lineno)
            elif isinstance(node, ast.ImportFrom):
                base = _resolve_base(module, path, node)
                if not inside(base):
                    continue
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    add(module, sub if alias.name != "*" and sub in modules else base, node.lineno)
    return {k: sorted(set(v)) for k, v in edges.items()}


def strongly_connected(nodes, edges):
    """The strongly connected components of the graph (Tarjan), each a sorted list."""
    succ = {n: [] for n in nodes}
    for a, b in edges:
        succ[a].append(b)
    index, low, stack, on_stack, comps = {}, {}, [], set(), []

    def visit(v):
        # iterative Tarjan: (node, iterator over its successors)
        work = [(v, iter(succ[v]))]
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        while work:
            node, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(succ[w])))
                    break
                if w in on_stack:
                    low[node] = min(low[node], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == node:
                            break
                    comps.append(sorted(comp))

    for n in sorted(nodes):
        if n not in index:
            visit(n)
    return comps


def _cycle_in(component, edges):
    """One closed path ``[a, b, ..., a]`` through the first module of a cyclic component."""
    members = set(component)
    succ = {n: sorted(b for (a, b) in edges if a == n and b in members) for n in component}
    start = component[0]
    # breadth-first: the shortest cycle through ``start``
    prev, frontier = {start: None}, [start]
    while frontier:
        nxt = []
        for n in frontier:
            for w in succ[n]:
                if w == start:
                    path = [n]
                    while prev[path[-1]] is not None:
                        path.append(prev[path[-1]])
                    return [*reversed(path), start]
                if w not in prev:
                    prev[w] = n
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"{component} has no cycle")  # pragma: no cover


def import_cycles(modules, edges):
    """Every import cycle: one closed path ``[a, b, ..., a]`` per cyclic strongly connected component."""
    cycles = []
    for comp in strongly_connected(modules, edges):
        if len(comp) > 1 or (comp[0], comp[0]) in edges:
            cycles.append((comp, _cycle_in(comp, edges)))
    return cycles


def describe_cycles(cycles, modules, edges):
    """A readable report: each cycle as ``a -> b -> a`` with the import lines of its steps."""
    root = Path(e2esus.__file__).parent.parent
    lines = []
    for comp, path in cycles:
        lines.append(" -> ".join(path) + (f"   (component of {len(comp)} modules: {', '.join(comp)})"
                                          if len(comp) > len(path) - 1 else ""))
        for a, b in zip(path, path[1:]):
            where = modules[a]
            try:
                where = where.relative_to(root)
            except ValueError:
                pass
            lines.append(f"    {a} imports {b} at {where}:{','.join(map(str, edges[(a, b)]))}")
    return "\n".join(lines)


def _graph():
    modules = package_modules(Path(e2esus.__file__).parent, PACKAGE)
    return modules, import_edges(modules, PACKAGE)


def _in_cli(name):
    return name == CLI or name.startswith(CLI + ".")


# -- the package ----------------------------------------------------------------------
def test_the_graph_sees_the_package():
    modules, edges = _graph()
    assert {"e2esus", "e2esus.model", "e2esus.cli", "e2esus.cli.common", "e2esus.cli.__main__"} <= set(modules)
    assert ("e2esus.cli", "e2esus.cli.sweep") in edges           # from . import ..., sweep, ...
    assert ("e2esus.cli.sweep", "e2esus.cli.common") in edges    # from .common import ...
    assert ("e2esus.cli.__main__", "e2esus.cli") in edges        # from . import main (a function)
    assert ("e2esus.cli.common", "e2esus.modelfile") in edges    # from ..modelfile import load_model


def test_no_import_cycles():
    modules, edges = _graph()
    cycles = import_cycles(modules, edges)
    assert not cycles, (f"{len(cycles)} import cycle(s) in the e2esus package:\n"
                        + describe_cycles(cycles, modules, edges))


def test_command_line_imports_run_one_way():
    """No cycle touches ``e2esus.cli`` (reported on its own: the rest of the package may have others)."""
    modules, edges = _graph()
    cycles = [c for c in import_cycles(modules, edges) if any(_in_cli(m) for m in c[0])]
    assert not cycles, "import cycle(s) through the command line:\n" + describe_cycles(cycles, modules, edges)


def test_only_the_command_line_imports_the_command_line():
    modules, edges = _graph()
    bad = sorted((a, b, lines) for (a, b), lines in edges.items() if _in_cli(b) and not _in_cli(a))
    assert not bad, "modules outside e2esus.cli import it:\n" + "\n".join(
        f"    {a} imports {b} at {modules[a].name}:{','.join(map(str, lines))}" for a, b, lines in bad)


def test_subcommand_modules_import_only_common():
    """``e2esus.cli.<command>`` modules import ``e2esus.cli.common`` and nothing else of the command line."""
    modules, edges = _graph()
    commands = {m for m in modules if _in_cli(m) and m not in (CLI, CLI + ".common", CLI + ".__main__")}
    assert {f"{CLI}.{c}" for c in ("sweep", "tf", "info", "modes", "figures", "codegen", "simulate")} <= commands
    bad = sorted((a, b) for (a, b) in edges if a in commands and _in_cli(b) and b != CLI + ".common")
    assert not bad, f"subcommand modules import other parts of the command line: {bad}"


# -- the graph builder itself, on a small synthetic package ---------------------------------
def _write(root, files):
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text))


def test_builder_resolves_every_kind_of_import(tmp_path):
    pkg = tmp_path / "pk"
    _write(pkg, {
        "__init__.py": "from .a import f\n",
        "a.py": "import os\nfrom . import sub\nfrom .sub import thing\n\ndef f():\n    from .sub.deep import g\n",
        "b.py": "import pk.sub\nfrom pk import a, name_in_init\nfrom pk.sub.deep import *\n",
        "sub/__init__.py": "thing = 1\n",
        "sub/deep.py": "from .. import b\nfrom ..a import f\nfrom ..missing import x\n\ntry:\n    import pk.c\nexcept ImportError:\n    pass\n",
        "c.py": "",
    })
    modules = package_modules(pkg, "pk")
    assert set(modules) == {"pk", "pk.a", "pk.b", "pk.c", "pk.sub", "pk.sub.deep"}
    edges = import_edges(modules, "pk")
    assert set(edges) == {
        ("pk", "pk.a"),
        ("pk.a", "pk.sub"),            # from . import sub: the submodule (a package: its __init__)
        ("pk.a", "pk.sub.deep"),       # inside a function
        ("pk.b", "pk.sub"), ("pk.b", "pk.a"), ("pk.b", "pk"), ("pk.b", "pk.sub.deep"),
        ("pk.sub.deep", "pk.b"), ("pk.sub.deep", "pk.a"),
        ("pk.sub.deep", "pk"),         # from ..missing import x: the longest existing prefix
        ("pk.sub.deep", "pk.c"),       # under try
    }
    assert edges[("pk.a", "pk.sub")] == [2, 3]
    cycles = import_cycles(modules, edges)
    assert [c for c, _ in cycles] == [["pk", "pk.a", "pk.b", "pk.sub.deep"]]
    comp, path = cycles[0]
    assert path[0] == path[-1] == "pk" and len(path) >= 3
    assert all((x, y) in edges for x, y in zip(path, path[1:]))
    text = describe_cycles(cycles, modules, edges)
    assert "pk -> pk.a -> " in text and "pk.a imports pk.sub.deep at" in text


def test_builder_without_cycles_and_self_import(tmp_path):
    pkg = tmp_path / "pq"
    _write(pkg, {"__init__.py": "", "a.py": "from . import b\n", "b.py": "import pq.c\n", "c.py": "x = 1\n"})
    modules = package_modules(pkg, "pq")
    edges = import_edges(modules, "pq")
    assert set(edges) == {("pq.a", "pq.b"), ("pq.b", "pq.c")}
    assert import_cycles(modules, edges) == []
    (pkg / "c.py").write_text("from .c import x\n")   # a module importing itself
    edges = import_edges(modules, "pq")
    assert import_cycles(modules, edges) == [(["pq.c"], ["pq.c", "pq.c"])]
