"""Content keys of the compiled libraries: what a library's name, or its index's name, is a hash of.

A library is named by a hash of its C code, the compiler (path and
``--version``), the flags and the CasADi version (:func:`library_path`),
so that two processes that generate the same code share one file.  A
structure library is also found, without generating its code, through an
index file named by :func:`structure_key`: a hash of everything its code
depends on (the assembly's expressions, the options, the versions and the
source of the modules that generate it, :func:`code_generation_modules`).
"""

from __future__ import annotations

import ast
import hashlib
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import BackendError
from . import lanes

__all__ = ["INDEX_VERSION", "ROOT_MODULE", "compiler_id", "library_path", "code_generation_modules", "source_digest",
           "expression_digests", "structure_key"]

#: Version of the layout of the structure libraries' index files (part of their key).
INDEX_VERSION = 2

#: The module whose import closure is the code generation (:func:`code_generation_modules`): the
#: compiled backend's entry module, which imports every module of the backend.
ROOT_MODULE = Path(__file__).resolve().with_name("compiled.py")

_COMPILER_IDS = {}
_SOURCE_DIGEST = []


def compiler_id(cc_path):
    """The first line of ``cc_path --version`` (kept per compiler for the process).

    Parameters
    ----------
    cc_path : str
        The C compiler's path.

    Returns
    -------
    str

    Raises
    ------
    BackendError
        The compiler does not run.
    """
    hit = _COMPILER_IDS.get(cc_path)
    if hit is None:
        try:
            res = subprocess.run([cc_path, "--version"], check=True, capture_output=True, text=True)
            hit = res.stdout.strip().splitlines()[0] if res.stdout.strip() else cc_path
        except (OSError, subprocess.CalledProcessError) as err:
            raise BackendError(f"C compiler {cc_path} does not run: {err}") from err
        _COMPILER_IDS[cc_path] = hit
    return hit


def library_path(code, cc_path, cache_dir, flags):
    """Where the library of ``code`` is cached: a hash of the code, the compiler, the flags and CasADi.

    Parameters
    ----------
    code : str
        C source.
    cc_path : str
        The C compiler's path.
    cache_dir : str or path
        Cache directory.
    flags : sequence of str
        Compiler flags.

    Returns
    -------
    pathlib.Path
        ``cache_dir/e2esus_<hash>.so``.
    """
    ident = compiler_id(cc_path)
    key = hashlib.sha256("\0".join([code, cc_path, ident, *flags, ca.__version__]).encode()).hexdigest()[:24]
    return Path(cache_dir) / f"e2esus_{key}.so"


def code_generation_modules():
    """The package's source files the code generation depends on: the import closure of ``compiled.py``.

    Every ``import`` and ``from ... import`` of the package (at module level or inside functions,
    relative or absolute) is followed from :data:`ROOT_MODULE`, ``backends/compiled.py``, which
    imports every module of the compiled backend (the point and structure functions, the C text,
    the cache, the evaluators); package ``__init__`` files count when a name is imported from the
    package itself.  The structure libraries' key hashes these files, so a change to any of them
    (``ordering.py``, which decides the pivot order, included) builds anew.

    Returns
    -------
    list of pathlib.Path
        Sorted.
    """
    root = Path(__file__).resolve().parents[1]          # the e2esus package directory

    def module_file(dotted):
        parts = dotted.split(".")
        if parts[0] != root.name:
            return None
        base = root.joinpath(*parts[1:])
        if base.with_suffix(".py").is_file():
            return base.with_suffix(".py")
        if (base / "__init__.py").is_file():
            return base / "__init__.py"
        return None

    def package_of(path):
        # e2esus/backends/compiled.py and e2esus/backends/__init__.py are both in e2esus.backends
        return ".".join(path.relative_to(root.parent).with_suffix("").parts[:-1])

    seen, todo = set(), [ROOT_MODULE]
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        pkg = package_of(path)
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[:len(pkg.split(".")) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            for name in targets:
                f = module_file(name)
                if f is not None and f not in seen:
                    todo.append(f.resolve())
    return sorted(seen)


def source_digest():
    """Digest of the code that generates a structure library (:func:`code_generation_modules`), kept for the process.

    Returns
    -------
    str
        sha256 in hex of the files' names and bytes.
    """
    if not _SOURCE_DIGEST:
        h = hashlib.sha256()
        for path in code_generation_modules():
            h.update(str(path.name).encode())
            h.update(path.read_bytes())
        _SOURCE_DIGEST.append(h.hexdigest())
    return _SOURCE_DIGEST[0]


def expression_digests(exprs):
    """Digests of sympy expressions that do not depend on the process (shared sub-trees hashed once).

    Parameters
    ----------
    exprs : iterable of sympy expression
        The expressions (anything :func:`sympy.sympify` takes).

    Returns
    -------
    list of str
        One hex digest per expression, of its tree (``srepr`` of the leaves).
    """
    import sympy as sp

    memo = {}
    keep = []  # ids stay valid while the nodes are alive

    def digest(root):
        stack = [(root, False)]
        while stack:
            e, ready = stack.pop()
            if id(e) in memo:
                continue
            if not e.args:
                text = sp.srepr(e)
            elif not ready:
                stack.append((e, True))
                stack.extend((a, False) for a in e.args if id(a) not in memo)
                continue
            else:
                text = type(e).__name__ + "(" + ",".join(memo[id(a)] for a in e.args) + ")"
            memo[id(e)] = hashlib.blake2b(text.encode(), digest_size=16).hexdigest()
            keep.append(e)
        return memo[id(root)]

    return [digest(sp.sympify(e)) for e in exprs]


def structure_key(assembly, direction, kind, options):
    """Key of a structure library: everything its generated code depends on.

    The assembly's matrices, symbols, channels and tabulated functions, the
    direction, ``kind``, the build ``options``, the CasADi and sympy versions,
    the lockstep variants and the source of the generating modules
    (:func:`source_digest`); a change in any of them gives another key.

    Parameters
    ----------
    assembly : Assembly
        Assembled model (its numeric form).
    direction : {"forward", "transposed"}
        Solve direction.
    kind : {"main", "safe"}
        The fast function or the one with Smith's algorithm throughout.
    options : tuple
        The build options (block, lockstep, fast pivots, flags, compiler and its identity).

    Returns
    -------
    str
        24 hex digits.
    """
    import sympy as sp

    h = hashlib.sha256()

    def put(x):
        b = x if isinstance(x, bytes) else str(x).encode()
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)

    for x in ("e2esus-structure", INDEX_VERSION, direction, kind, repr(options), ca.__version__, sp.__version__,
              source_digest(), repr((lanes.POINTS, lanes._BASE, lanes._WIDE))):
        put(x)
    put(repr(list(assembly.inputs)))
    put(repr(list(assembly.outputs)))
    for M in (assembly.T, assembly.A, assembly.C_R, assembly.C_X):
        put(repr(M.shape))
        for d in expression_digests(list(M)):
            put(d)
    for d in expression_digests([assembly.s, *assembly.parameters]):
        put(d)
    for name, tab in sorted((getattr(assembly, "functions", None) or {}).items()):
        put(name)
        for attr in ("logf", "re_values", "im_values"):
            v = getattr(tab, attr, None)
            put(np.ascontiguousarray(np.asarray(v, dtype=float)).tobytes() if v is not None else "-")
    return h.hexdigest()[:24]

