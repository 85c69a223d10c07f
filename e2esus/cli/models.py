"""``e2esus models``: the models installed with the package."""

from __future__ import annotations

from ..modelfile import shipped_models

__all__ = ["register", "cmd_models"]


def cmd_models(args):
    """Print the shipped models, one per line: name, description (and the path with ``--paths``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (``paths``).

    Returns
    -------
    int
        Exit status 0.
    """
    models = shipped_models()
    width = max((len(n) for n in models), default=0)
    for name, (path, desc) in models.items():
        line = f"{name:<{width}}  {desc}"
        print(f"{line}\n{'':<{width}}  {path}" if args.paths else line)
    return 0


def register(sub):
    """Add the ``models`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser("models", help="list the models shipped with e2esus (usable by name instead of a path)")
    p.add_argument("--paths", action="store_true", help="also print where each model file is")
    p.set_defaults(func=cmd_models)
