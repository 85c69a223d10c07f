"""Helpers shared by the subcommands of the ``e2esus`` command.

The subcommand modules of :mod:`e2esus.cli` import from here and never from
each other or from the :mod:`e2esus.cli` package itself, so the imports of the
command line run one way: ``e2esus.cli`` -> subcommand module -> this module
-> the rest of :mod:`e2esus`.
"""

from __future__ import annotations

import argparse
import os

from ..elements import import_plugin
from ..errors import ModelError
from ..modelfile import load_model
from ..plot import bode_plot, save_figure

__all__ = ["parse_sets", "load_plugins", "load_model_arg", "add_model_args", "output_directory", "write_sweep"]


def parse_sets(items):
    """Parse the ``--set NAME=VALUE`` parameter overrides.

    Parameters
    ----------
    items : list of str or None
        The ``NAME=VALUE`` strings as given on the command line; values are in
        the SI units of the parameter.  ``None`` (no ``--set``) gives no
        overrides.

    Returns
    -------
    dict
        ``{name: value}`` with the names stripped of surrounding blanks and the
        values as floats (SI units); a later item overrides an earlier one.

    Raises
    ------
    e2esus.errors.ModelError
        An item has no ``=`` or its value is not a number.
    """
    out = {}
    for it in items or []:
        if "=" not in it:
            raise ModelError("--set", it, "expected name=value")
        k, v = it.split("=", 1)
        k = k.strip()
        try:
            out[k] = float(v)
        except ValueError:
            raise ModelError("--set", k, f"value {v!r} is not a number") from None
    return out


def load_plugins(items):
    """Import the ``--plugin`` modules (files or module names) that register element types.

    Parameters
    ----------
    items : list of str or None
        Paths of Python files or importable module names.

    Raises
    ------
    e2esus.errors.ModelError
        A plugin cannot be found or imported (one line naming it).
    """
    for spec in items or []:
        try:
            import_plugin(spec)
        except (ImportError, SyntaxError, OSError) as exc:
            raise ModelError(spec, "--plugin", f"cannot import: {exc}") from None


def load_model_arg(args):
    """Load the model named on the command line, with its ``--set`` overrides.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a subcommand registered with
        :func:`add_model_args`: ``args.model`` is the path of the model file
        (TOML) and ``args.set`` the optional ``NAME=VALUE`` overrides (SI
        units).

    Returns
    -------
    e2esus.model.Model
        The loaded model.

    Raises
    ------
    e2esus.errors.ModelError
        The file cannot be read or is invalid, or an override is malformed or
        names an unknown parameter.
    """
    load_plugins(getattr(args, "plugin", None))
    return load_model(args.model, params=parse_sets(getattr(args, "set", None)))


def add_model_args(parser: argparse.ArgumentParser):
    """Add the model-file arguments shared by the subcommands.

    Adds the positional ``model`` (path of the TOML model file), the
    repeatable ``--set NAME=VALUE`` (a parameter override in SI units) and
    the repeatable ``--plugin FILE_OR_MODULE`` (element types to register),
    as read by :func:`load_model_arg`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser of one subcommand; modified in place.
    """
    parser.add_argument("model", help="model file (TOML), or the name of a shipped model (see e2esus models)")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="override a parameter (SI units); repeatable")
    parser.add_argument("--plugin", action="append", metavar="FILE_OR_MODULE",
                        help="import a Python file or module that registers element types; repeatable")


def output_directory(path):
    """Create the ``--out`` directory if needed.

    Parameters
    ----------
    path : str or os.PathLike
        Directory for the output files; created with its parents if missing.

    Returns
    -------
    str or os.PathLike
        ``path``, unchanged.

    Raises
    ------
    e2esus.errors.ModelError
        ``path`` exists and is not a directory.
    """
    if os.path.exists(path) and not os.path.isdir(path):
        raise ModelError(path, "--out", "exists and is not a directory")
    os.makedirs(path, exist_ok=True)
    return path


def write_sweep(resp, name, args, kind, what):
    """Write the CSV, the NPZ and one Bode plot per input (or drive) of a sweep.

    The files are ``{name}_{kind}.csv``, ``{name}_{kind}.npz`` and
    ``{name}_bode_{input}.png`` (dots of the input name replaced by ``_``) in
    the directory ``args.out``; their paths are printed one a line unless
    ``args.quiet``.

    Parameters
    ----------
    resp : e2esus.response.FrequencyResponse
        The swept response (frequencies in Hz, responses in the SI units of
        each output/input pair).
    name : str
        Base name of the files, normally the model name.
    args : argparse.Namespace
        Parsed arguments with ``out`` (output directory) and ``quiet``.
    kind : str
        File-name tag of the data files, e.g. ``"response"`` or ``"drives"``.
    what : str
        Word naming the columns in the plot titles, e.g. ``"input"`` or
        ``"drive"``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    e2esus.errors.ModelError
        ``args.out`` exists and is not a directory.
    """
    out = output_directory(args.out)
    stem = os.path.join(out, name)
    resp.to_csv(f"{stem}_{kind}.csv")
    resp.to_npz(f"{stem}_{kind}.npz")
    files = [f"{stem}_{kind}.csv", f"{stem}_{kind}.npz"]
    for inp in resp.inputs:
        plot = bode_plot(resp, pairs=[(o, inp) for o in resp.outputs], title=f"{name}: {what} {inp}")
        png = f"{stem}_bode_{inp.replace('.', '_')}.png"
        save_figure(plot.figure, png)
        plot.figure.clf()
        files.append(png)
    if not args.quiet:
        for p in files:
            print(p)
    return 0
