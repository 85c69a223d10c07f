"""``e2esus cache``: list or clear the compiled libraries e2esus keeps between processes."""

from __future__ import annotations

import time
from pathlib import Path

from ..backends.compiled import cache_directory
from ..errors import ModelError

__all__ = ["register", "cmd_cache", "cache_files"]

#: What e2esus writes into its cache directory: libraries, their checksums and the structure indexes.
_PATTERNS = ("e2esus_*.so", "e2esus_*.so.sha256", "e2esus_*.json")


def cache_files(directory):
    """The files e2esus wrote in ``directory`` (libraries, checksums, indexes), sorted by name.

    Parameters
    ----------
    directory : path
        A cache directory.

    Returns
    -------
    list of pathlib.Path
        Only files matching e2esus's own names: nothing else in the directory is listed or touched.
    """
    d = Path(directory)
    if not d.is_dir():
        return []
    found = set()
    for pattern in _PATTERNS:
        found.update(p for p in d.glob(pattern) if p.is_file() and not p.is_symlink())
    return sorted(found)


def cmd_cache(args):
    """List (default) or clear the cache of compiled libraries.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (``list``, ``clear``, ``dir``).

    Returns
    -------
    int
        Exit status 0 (2 for a ``--dir`` that is not a directory).
    """
    directory = Path(args.dir) if args.dir else cache_directory()
    if args.dir and not directory.is_dir():
        raise ModelError("<command line>", "--dir", f"{str(directory)!r} is not a directory")
    files = cache_files(directory)
    if args.clear:
        freed = 0
        for p in files:
            try:
                size = p.stat().st_size
                p.unlink()
                freed += size
            except OSError:
                continue         # another process removed it, or it is not ours to remove
        print(f"{directory}: removed {len(files)} files, {freed / 1e6:.1f} MB")
        return 0
    libs = [p for p in files if p.suffix == ".so"]
    total = sum(p.stat().st_size for p in files)
    print(f"{directory}: {len(libs)} libraries, {len(files)} files, {total / 1e6:.1f} MB")
    for p in libs:
        st = p.stat()
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(st.st_mtime))
        print(f"  {p.name}  {st.st_size / 1e6:7.2f} MB  {when}")
    return 0


def register(sub):
    """Add the ``cache`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser("cache", help="list or clear the compiled libraries kept between processes "
                                     "($XDG_CACHE_HOME/e2esus or ~/.cache/e2esus)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--list", action="store_true", help="list the libraries with their size and date (default)")
    g.add_argument("--clear", action="store_true", help="remove e2esus's libraries, checksums and indexes "
                                                         "(nothing else in the directory)")
    p.add_argument("--dir", help="another cache directory")
    p.set_defaults(func=cmd_cache)
