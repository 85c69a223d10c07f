"""The ``modes`` and ``figures`` subcommands of the ``e2esus`` command."""

from __future__ import annotations

from .errors import ModelError

__all__ = ["register_cli"]


def cmd_modes(args):
    """``e2esus modes``: print the resonance table (Hz, Q, label); returns the exit status."""
    from .cli import _load
    from .progress import Reporter

    if not (args.fmin > 0 and args.fmax > args.fmin):
        raise ModelError(args.model, "--fmin/--fmax", f"need 0 < fmin < fmax, got {args.fmin:g}, {args.fmax:g}")
    rep = Reporter(quiet=args.quiet or args.json)
    model = _load(args)
    with rep.status(f"searching the resonances of {model.name} in {args.fmin:g}-{args.fmax:g} Hz"):
        table = model.modes(args.fmin, args.fmax, damping=args.damping)
    if args.json:
        print(table.to_json())
    else:
        print(f"{model.name}: {len(table)} resonance(s) in {args.fmin:g}-{args.fmax:g} Hz")
        print(table.format())
    return 0


def cmd_figures(args):
    """``e2esus figures``: recompute the seed's figures into ``--out``; returns the exit status."""
    from .figures import build_figures
    from .progress import Reporter

    rep = Reporter(quiet=args.quiet)
    done = build_figures(args.out, only=args.only, models_dir=args.models, backend=args.backend, reporter=rep)
    if not args.quiet:
        for number, path, text in done:
            print(f"Fig. {number}: {path}" if path else f"Fig. {number}: {text}")
        print(f"{args.out}/index.html")
    return 0


def register_cli(sub):
    """Add ``modes`` and ``figures`` to the subparsers ``sub``."""
    from .cli import _add_model_args

    md = sub.add_parser("modes", help="resonance frequencies, Q and dominant degree of freedom")
    _add_model_args(md)
    md.add_argument("--fmin", type=float, default=0.1, help="lowest frequency, Hz (default 0.1)")
    md.add_argument("--fmax", type=float, default=1000.0, help="highest frequency, Hz (default 1000)")
    md.add_argument("--damping", action="append", metavar="NAME",
                    help="damping parameter set to zero for the starting undamped search (repeatable; "
                         "default: parameters whose name contains 'gamma')")
    md.add_argument("--json", action="store_true", help="print JSON")
    md.add_argument("--quiet", action="store_true", help="no progress display")
    md.set_defaults(func=cmd_modes)

    fg = sub.add_parser("figures", help="recompute the seed's figures (PNG) and write index.html")
    fg.add_argument("--out", required=True, help="output directory")
    fg.add_argument("--only", action="append", metavar="N", help="figure number (repeatable; default all)")
    fg.add_argument("--models", default=None, help="directory of the model files (default: ./models)")
    fg.add_argument("--backend", default="compiled", choices=["compiled", "casadi", "numpy"])
    fg.add_argument("--quiet", action="store_true", help="print nothing on success")
    fg.set_defaults(func=cmd_figures)
