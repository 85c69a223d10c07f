"""Writing a file whole or not at all: the one atomic writer of the package."""

from __future__ import annotations

import os
import tempfile

__all__ = ["atomic_write"]


def _umask():
    """The process umask (read without changing it for longer than the call)."""
    old = os.umask(0o022)
    os.umask(old)
    return old


def atomic_write(path, writer, mode="w", **open_kw):
    """Write a file through a temporary name in the same directory, then rename.

    The file gets the permissions any other tool would give it: those of
    the file it replaces, or ``0666`` minus the umask for a new file (the
    temporary file's private ``0600`` is not kept).

    Parameters
    ----------
    path : str or Path
        Final file name.
    writer : callable
        Called with the open file object.
    mode : str
        ``"w"`` (text) or ``"wb"`` (binary).
    """
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=os.path.basename(path))
    try:
        with os.fdopen(fd, mode, **open_kw) as fh:
            writer(fh)
        try:
            perm = os.stat(path).st_mode & 0o7777
        except FileNotFoundError:
            perm = 0o666 & ~_umask()
        os.chmod(tmp, perm)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
