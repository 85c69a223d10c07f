"""The on-disk cache of compiled libraries: compile, verify, load, fall back.

Libraries live in the user cache directory (:func:`cache_directory`) under
a name derived from a hash of their code, the compiler and the flags
(:func:`~e2esus.backends.cache_keys.library_path`), so another process
with the same code finds them there.  Each library is compiled in a
``.build-*`` directory of the cache, renamed into place atomically, and
followed by ``<library>.sha256`` (the sha256 of its bytes, written with
:func:`e2esus.atomic.atomic_write`); a library is opened only once its
checksum is verified, and its functions must have the signature they were
generated with, else it is rebuilt (once).  ``.build-*`` directories older
than :data:`STALE_BUILD_AGE` (left by killed compiles) are removed at the
start of a build.  When the cache directory cannot be written the
libraries go to a temporary directory of the process (removed at exit);
when nothing can be compiled or loaded the caller falls back to CasADi's
virtual machine (:func:`load_or_fallback`).  Structure libraries are also
found through small JSON index files (:func:`read_index`, :func:`write_index`).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time
import warnings
from pathlib import Path

import casadi as ca

from ..atomic import atomic_write
from ..errors import BackendError
from .cache_keys import INDEX_VERSION, compiler_id, library_path

__all__ = ["COMPILE_FLAGS", "STALE_BUILD_AGE", "cache_directory", "signature", "load_functions", "clean_stale",
           "compile_code", "compile_all", "compile_library", "load_or_fallback", "usable_compiler", "read_index",
           "write_index", "compiled_count"]

#: Flags of the shared-library build (``-fno-math-errno`` lets the compiler
#: inline ``sqrt``; IEEE results are unchanged).
COMPILE_FLAGS = ("-O3", "-fno-math-errno", "-fno-semantic-interposition", "-shared", "-fPIC")


def cache_directory() -> Path:
    """The directory of compiled libraries: ``$XDG_CACHE_HOME/e2esus`` or ``~/.cache/e2esus``.

    Returns
    -------
    pathlib.Path
    """
    base = os.environ.get("XDG_CACHE_HOME")
    root = Path(base) if base else Path.home() / ".cache"
    return root / "e2esus"


#: Age in seconds after which a ``.build-*`` directory (or ``.tmp-*``/``.index-*`` file) left in the
#: cache by a killed compile is removed; this is done at the start of every build.
STALE_BUILD_AGE = 3600.0
#: Seconds a reader waits for the checksum of a library another process has just renamed into place.
_CHECKSUM_WAIT = 5.0
#: A library modified less than this many seconds ago without a checksum may be mid-install.
_FRESH_AGE = 60.0


def _checksum_path(lib):
    """The checksum file of ``lib``: ``<lib>.sha256`` (the sha256 of the library's bytes, in hex)."""
    lib = Path(lib)
    return lib.with_name(lib.name + ".sha256")


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _verified(lib, wait=_CHECKSUM_WAIT):
    """Whether ``lib`` exists and its checksum file holds the sha256 of its bytes.

    A library renamed into place less than :data:`_FRESH_AGE` seconds ago
    without a checksum file yet (another process is between its rename and
    writing the checksum) is waited for, up to ``wait`` seconds.
    """
    lib = Path(lib)
    deadline = time.monotonic() + wait
    while True:
        try:
            want = _checksum_path(lib).read_text().strip()
        except (OSError, ValueError):
            want = None
        if want is not None:
            try:
                return _sha256(lib) == want
            except OSError:
                return False
        try:
            fresh = time.time() - lib.stat().st_mtime < _FRESH_AGE
        except OSError:
            return False
        if not fresh or time.monotonic() >= deadline:
            return False
        time.sleep(0.05)


def signature(fn):
    """``[[input sizes], [output sizes]]`` of a CasADi function (as lists, for JSON).

    Parameters
    ----------
    fn : casadi.Function

    Returns
    -------
    list
    """
    return [[list(fn.size_in(i)) for i in range(fn.n_in())], [list(fn.size_out(i)) for i in range(fn.n_out())]]


def load_functions(lib, names, signatures):
    """The functions ``names`` of ``lib``, or ``None`` if it fails its checksum, does not load or differs.

    The library is opened only once its checksum is verified; each function
    loaded must have the ``signatures`` (:func:`signature`) of the
    functions it was generated from.

    Parameters
    ----------
    lib : path
        The library.
    names : sequence of str
        Function names.
    signatures : sequence of list
        Their :func:`signature`.

    Returns
    -------
    list of casadi.Function or None
    """
    if not _verified(lib):
        return None
    fns = []
    try:
        for name, sig in zip(names, signatures):
            fn = ca.external(name, str(lib))
            if signature(fn) != sig:
                return None
            fns.append(fn)
    except RuntimeError:
        return None
    return fns


def clean_stale(cache_dir, age=STALE_BUILD_AGE):
    """Remove ``.build-*`` directories and ``.tmp-*``/``.index-*`` files older than ``age`` seconds.

    Parameters
    ----------
    cache_dir : path
        Cache directory (nothing else in it is touched).
    age : float
        Seconds.
    """
    now = time.time()
    try:
        entries = list(Path(cache_dir).iterdir())
    except OSError:
        return
    for entry in entries:
        if not entry.name.startswith((".build-", ".tmp-", ".index-")):
            continue
        try:
            if now - entry.lstat().st_mtime < age:
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink()
        except OSError:
            pass


_TEMP_CACHE = []


def _temporary_cache():
    """A per-process temporary cache directory (made once, removed at exit)."""
    if not _TEMP_CACHE:
        import atexit
        path = Path(tempfile.mkdtemp(prefix="e2esus-cache-"))
        atexit.register(shutil.rmtree, path, ignore_errors=True)
        _TEMP_CACHE.append(path)
    return _TEMP_CACHE[0]


_COMPILED = [0]
_COMPILED_LOCK = threading.Lock()


def compiled_count():
    """The number of libraries this process has compiled so far (every design: unrolled, kernel, entries).

    A library found in the cache is not counted; one rebuilt because its checksum failed is.  Take the
    difference of two calls to count the compiles of a piece of work.

    Returns
    -------
    int
    """
    return _COMPILED[0]


def _build_libraries(todo, cc_path, cache_dir, jobs=2):
    """Compile ``{lib: code}`` into ``cache_dir``, ``jobs`` compilers at once.

    Each library is compiled in its own ``.build-*`` directory (with
    relative file names, so that every process makes the same bytes),
    renamed into place atomically, and then its checksum is written
    (atomically).  Raises ``OSError`` if the cache directory cannot be
    written, :class:`BackendError` if the compiler fails.
    """
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    clean_stale(cache_dir)
    with tempfile.TemporaryDirectory(dir=cache_dir, prefix=".build-") as tmp:
        running = []

        def finish():
            proc, lib, out, cmd = running.pop(0)
            _, err = proc.communicate()
            if proc.returncode != 0:
                raise BackendError(f"compiling the evaluator failed ({' '.join(cmd)}):\n{err}")
            digest = _sha256(out)
            os.replace(out, lib)  # atomic within the cache directory
            atomic_write(_checksum_path(lib), lambda fh: fh.write(digest + "\n"))
            with _COMPILED_LOCK:
                _COMPILED[0] += 1

        try:
            for lib, (code, flags) in todo.items():
                src = Path(tmp) / f"{lib.stem}.c"
                src.write_text(code)
                out = Path(tmp) / lib.name
                cmd = [cc_path, *flags, src.name, "-o", out.name, "-lm"]
                if len(running) >= max(1, int(jobs)):
                    finish()
                try:
                    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp)
                except OSError as err:
                    raise BackendError(f"C compiler {cc_path} does not run: {err}") from err
                running.append((proc, lib, out, cmd))
            while running:
                finish()
        finally:
            for proc, *_ in running:   # after a failure: stop the others
                proc.kill()
                proc.communicate()


def compile_code(code, cc_path, cache_dir, flags=COMPILE_FLAGS, rebuild=False):
    """Compile ``code`` into the cache (unless a verified library is there, or ``rebuild``).

    Parameters
    ----------
    code : str
        C source.
    cc_path : str
        The C compiler's path.
    cache_dir : str or path
        Cache directory.
    flags : sequence of str
        Compiler flags (part of the library's key).
    rebuild : bool
        Compile even if the library is cached.

    Returns
    -------
    (pathlib.Path, bool)
        The library and whether this call compiled it.
    """
    lib = library_path(code, cc_path, cache_dir, flags)
    if not rebuild and _verified(lib):
        return lib, False
    _build_libraries({lib: (code, tuple(flags))}, cc_path, cache_dir)
    return lib, True


def compile_library(code, compiler="cc", cache_dir=None, flags=COMPILE_FLAGS, rebuild=False):
    """Compile C ``code`` into a shared library in the cache (unless a verified one is there).

    Parameters
    ----------
    code : str
        C source.
    compiler : str
        C compiler (name on ``PATH`` or path).
    cache_dir : path, optional
        Default :func:`cache_directory`.
    flags : sequence of str
        Compiler flags (part of the library's key).
    rebuild : bool
        Compile even if the library is cached.

    Returns
    -------
    (pathlib.Path, bool)
        The library and whether this call compiled it.
    """
    cc_path = shutil.which(compiler)
    if cc_path is None:
        raise BackendError(f"no C compiler ({compiler!r}) found")
    return compile_code(code, cc_path, cache_dir or cache_directory(), tuple(flags), rebuild=rebuild)


def _load_built(compile_step, codes, specs, cc_path, cache_dir, flags):
    """Compile (as needed), verify and load ``codes``; what does not load is rebuilt once.

    ``compile_step(codes, cc_path, cache_dir, flags, rebuild=...)`` returns
    ``[(lib, fresh)]``; ``specs`` gives per code ``(names, signatures)``.
    Returns per code ``(lib, fresh, functions)``.  Raises ``OSError`` (the
    cache cannot be written) or :class:`BackendError` (compilation fails,
    or a rebuilt library still does not load).
    """
    out = [None] * len(codes)
    for attempt in range(2):
        todo = [t for t, o in enumerate(out) if o is None]
        if not todo:
            break
        made = compile_step([codes[t] for t in todo], cc_path, cache_dir, flags, rebuild=attempt > 0)
        for t, (lib, fresh) in zip(todo, made):
            fns = load_functions(lib, *specs[t])
            if fns is not None:
                out[t] = (lib, fresh, fns)
    if any(o is None for o in out):
        bad = [str(library_path(codes[t], cc_path, cache_dir, flags)) for t, o in enumerate(out) if o is None]
        raise BackendError(f"the compiled library {', '.join(bad)} does not load, even rebuilt")
    return out


def load_or_fallback(compile_step, codes, specs, cc_path, cache_dir, flags):
    """Compile (as needed), verify and load ``codes`` into ``cache_dir``, else into a temporary directory.

    What does not load is rebuilt once.

    Parameters
    ----------
    compile_step : callable
        ``compile_step(codes, cc_path, cache_dir, flags, rebuild=...) -> [(lib, fresh)]``
        (:func:`compile_all`).
    codes : list of str
        C sources.
    specs : list of (list of str, list)
        Per source, the names and :func:`signature` of the functions to load.
    cc_path : str
        The C compiler's path.
    cache_dir : path
        Cache directory.
    flags : sequence of str
        Compiler flags.

    Returns
    -------
    (list or None, path, str or None)
        Per source ``(lib, fresh, functions)``, or ``None`` if neither directory works; the
        cache directory used; the warning to give, or ``None``.
    """
    try:
        return _load_built(compile_step, codes, specs, cc_path, cache_dir, flags), cache_dir, None
    except BackendError as err:
        return None, cache_dir, (f"the compiled evaluator could not be built ({err}): using the CasADi "
                                 "virtual machine (backend='casadi'), which is slower")
    except OSError as err:
        first = err
    try:
        tmp = _temporary_cache()
        res = _load_built(compile_step, codes, specs, cc_path, tmp, flags)
    except (OSError, BackendError) as err:
        return None, cache_dir, (f"the cache directory {cache_dir} cannot be written ({first}) and no temporary "
                                 f"one works ({err}): using the CasADi virtual machine (backend='casadi'), "
                                 "which is slower")
    return res, tmp, (f"the cache directory {cache_dir} cannot be written ({first}): the compiled libraries "
                      f"are kept in the temporary directory {tmp} for this process only")


def compile_all(codes, cc_path, cache_dir, flags=COMPILE_FLAGS, jobs=2, rebuild=False):
    """Compile the sources not in the cache yet (or all, if ``rebuild``), up to ``jobs`` compilers at once.

    A library counts as in the cache only if its checksum is verified.

    Parameters
    ----------
    codes : list of str
        C sources.
    cc_path : str
        The C compiler.
    cache_dir : str or path
        Cache directory.
    flags : sequence of str
        Compiler flags.
    jobs : int
        Compiler processes running concurrently.
    rebuild : bool
        Compile even the libraries found in the cache.

    Returns
    -------
    list of (pathlib.Path, bool)
        Per source, the library and whether this call compiled it.
    """
    libs = [library_path(code, cc_path, cache_dir, flags) for code in codes]
    todo = {}
    for lib, code in zip(libs, codes):
        if lib not in todo and (rebuild or not _verified(lib)):
            todo[lib] = (code, tuple(flags))
    if todo:
        _build_libraries(todo, cc_path, cache_dir, jobs)
    first = {}
    for t, lib in enumerate(libs):
        first.setdefault(lib, t)
    return [(lib, lib in todo and first[lib] == t) for t, lib in enumerate(libs)]


def read_index(path):
    """The index ``path`` (a dict), or ``None`` if it is missing, unreadable or its library is gone.

    Parameters
    ----------
    path : path
        Index file (JSON) of a structure library.

    Returns
    -------
    dict or None
        Its entries, ``"library"`` made the library's path.
    """
    try:
        data = json.loads(Path(path).read_text())
        lib = Path(path).parent / data["library"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if data.get("version") != INDEX_VERSION or not lib.exists():
        return None
    data["library"] = lib
    return data


def write_index(path, data):
    """Write the index ``path`` atomically (:func:`e2esus.atomic.atomic_write`).

    Parameters
    ----------
    path : path
        Index file.
    data : dict
        JSON-able entries (``version``, ``library`` by name, ``function``, ``signature``, ``layout``).
    """
    atomic_write(path, lambda fh: json.dump(data, fh))


def usable_compiler(compiler, stacklevel=2):
    """The path of ``compiler`` if it is found and runs; else ``None``, with one warning.

    Parameters
    ----------
    compiler : str
        C compiler (name on ``PATH`` or path).
    stacklevel : int
        Of the warning, counted from the caller.

    Returns
    -------
    str or None
    """
    cc_path = shutil.which(compiler)
    if cc_path is None:
        warnings.warn(f"no C compiler ({compiler!r}) found: using the CasADi virtual machine "
                      "(backend='casadi'), which is slower", RuntimeWarning, stacklevel=stacklevel + 1)
        return None
    try:
        compiler_id(cc_path)
    except BackendError as err:
        warnings.warn(f"the C compiler ({compiler!r}) does not work ({err}): using the CasADi virtual machine "
                      "(backend='casadi'), which is slower", RuntimeWarning, stacklevel=stacklevel + 1)
        return None
    return cc_path
