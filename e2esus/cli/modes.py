"""The ``e2esus modes`` subcommand: the resonance table of a model."""

from __future__ import annotations

from ..progress import Reporter
from .common import add_band_args, add_model_args, check_band, load_model_arg

__all__ = ["register", "cmd_modes"]


def cmd_modes(args):
    """Run ``e2esus modes``: print the resonance table (frequency in Hz, Q, label).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``modes`` subparser: the search band
        ``fmin``/``fmax`` (Hz), the ``damping`` parameters set to zero for the
        undamped starting search (``None``: the loss parameters the elements
        declare), ``json`` and ``quiet``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    e2esus.errors.ModelError
        Invalid band (finite, within :data:`~e2esus.model.FREQUENCY_RANGE_HZ`,
        1e-6 Hz to 1e9 Hz, fmin < fmax), model file or damping parameter
        name.
    """
    check_band(args.fmin, args.fmax, args.model)
    rep = Reporter(quiet=args.quiet or args.json)
    model = load_model_arg(args)
    with rep.status(f"searching the resonances of {model.name} in {args.fmin:g}-{args.fmax:g} Hz"):
        table = model.modes(args.fmin, args.fmax, damping=args.damping)
    reports = None
    if model.control is not None and model.control.loops:
        from ..analysis.loops import loop_reports

        with rep.status("stability margins of the loops"):
            reports = loop_reports(model, fmin=min(args.fmin, 0.01), fmax=max(args.fmax, 100.0),
                                   resonances=[m.open_frequency for m in table])
    if args.json:
        if reports is None:
            print(table.to_json())
        else:
            import json

            data = json.loads(table.to_json())
            data["loops"] = [r.as_dict() for r in reports]
            print(json.dumps(data, indent=2))
    else:
        print(f"{model.name}: {len(table)} resonance(s) in {args.fmin:g}-{args.fmax:g} Hz"
              + (" (closed loop; open-loop f and Q beside)" if reports is not None else ""))
        print(table.format())
        if reports is not None:
            from ..analysis.loops import margins_text, stability

            ok, bad = stability(table)
            print("\nstability margins (each loop, the others open):")
            print(margins_text(reports))
            print("closed loop stable in the band" if ok else
                  "UNSTABLE: " + ", ".join(f"{m.frequency:.6g} Hz ({m.label})" for m in bad))
    return 0


def register(subparsers):
    """Add the ``modes`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand registry of :func:`e2esus.cli.build_parser`.
    """
    md = subparsers.add_parser("modes", help="resonance frequencies, Q and dominant degree of freedom")
    add_model_args(md)
    add_band_args(md)
    md.add_argument("--damping", action="append", metavar="NAME",
                    help="damping parameter set to zero for the starting undamped search (repeatable; "
                         "default: the loss parameters the elements declare: damping rates, loss angles)")
    md.add_argument("--json", action="store_true", help="print JSON")
    md.add_argument("--quiet", action="store_true", help="no progress display")
    md.set_defaults(func=cmd_modes)
