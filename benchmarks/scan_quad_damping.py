"""Scan the top-mass damping gains of one symmetry family of the damped 3-D quad (``aligo_quad_3d_damped``).

For every combination of the given gains the closed-loop modes 0.1-20 Hz are found
(``model.modes``) and the family's modes are printed with their Q, then the largest Q of the
family's modes the top mass sees (holding at least ``--min-top`` of the mode's kinetic energy).
The loops of one family do not move the modes of another (``docs/control.md``), so each
family is scanned alone.  Each point takes about two minutes on one core.

    python benchmarks/scan_quad_damping.py --family transverse-roll \\
        --gain damp_y_gain=-3000,-5000,-8000 --gain damp_roll_gain=-10,-20,-40
"""

from __future__ import annotations

import argparse
import itertools
import time


def main(argv=None):
    from e2esus.errors import E2esusError
    from e2esus.modelfile import load_model

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="aligo_quad_3d_damped")
    ap.add_argument("--family", default="transverse-roll", help="mode family (the model's mode_families)")
    ap.add_argument("--gain", action="append", default=[], metavar="NAME=V1,V2,...",
                    help="a loop parameter and the values to scan")
    ap.add_argument("--min-top", type=float, default=0.01,
                    help="share of a mode's kinetic energy in the top mass for it to count as sensed")
    args = ap.parse_args(argv)
    model = load_model(args.model)
    names, values = [], []
    for spec in args.gain:
        name, _, vals = spec.partition("=")
        names.append(name)
        values.append([float(v) for v in vals.split(",")])
    print(f"# {args.model}, family {args.family!r}; columns: {', '.join(names)}, worst sensed Q, modes (f Hz, Q, top share)")
    for combo in itertools.product(*values):
        params = dict(zip(names, combo))
        t0 = time.perf_counter()
        cells = " ".join(f"{v:g}" for v in combo)
        try:
            modes = model.modes(0.1, 20.0, params=params)
        except E2esusError as exc:          # e.g. a closed-loop root that no longer converges
            print(f"{cells} | failed: {exc}", flush=True)
            continue
        family = [m for m in modes if m.family == args.family]
        sensed = [m for m in family if m.energy.get("top", 0.0) >= args.min_top]
        worst = max((m.q for m in sensed), default=float("nan"))
        listing = "; ".join(f"{m.frequency:.4g} Hz Q {m.q:.3g} top {m.energy.get('top', 0.0):.2g}" for m in family)
        print(f"{cells} | worst {worst:.3g} | {listing} | {time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()
