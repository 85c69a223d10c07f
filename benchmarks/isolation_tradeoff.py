"""The damped quad's damping against its 10-20 Hz isolation, family by family: the shipped loops' gains scaled.

For each family of ``models/aligo_quad_3d_damped.toml`` whose loops were tuned under the isolation bound
(transverse-roll: ``damp_y``, ``damp_roll``; vertical: ``damp_z``; yaw: ``damp_yaw``) the loops' gains are
multiplied by a series of factors (their filters' shapes kept) and, at each, ``e2esus.analysis.tune.evaluate``
gives the largest closed-loop Q of the family's sensed modes, the smallest phase margin of its loops and the
largest closed-over-open ratio of ground -> test mass in the family's degrees of freedom at 10-20 Hz.  The
shipped design is the factor 1 (tuned with ``e2esus tune`` at a ratio bound of 2, phase margins >= 30 deg).
A scan along one direction, not a tuning at every bound: it shows the trade, not its optimum.

Writes ``docs/img/isolation_tradeoff.png`` and ``benchmarks/isolation_tradeoff.json``.

    python benchmarks/isolation_tradeoff.py [--scales 0.5,0.7,0.85,1,1.2,1.5]
"""

import argparse
import json
import math
import pathlib
import time

from e2esus import load_model
from e2esus.analysis.tune import IsolationBound, evaluate

ROOT = pathlib.Path(__file__).resolve().parents[1]
FREQS = (10.0, 11.0, 12.0, 13.0, 15.0, 17.0, 20.0)
FAMILIES = {"transverse-roll": (["damp_y", "damp_roll"], ["y", "roll"]),
            "vertical": (["damp_z"], ["z"]),
            "yaw": (["damp_yaw"], ["yaw"])}


def scan(model, loops, dofs, scales):
    base = model.parameter_values_for(None)
    iso = [IsolationBound(f"ground_{d}", f"tm.{d}", FREQS, 2.0) for d in dofs]
    rows = []
    for k in scales:
        p = {f"{lp}_gain": k * float(base[f"{lp}_gain"]) for lp in loops}
        t0 = time.perf_counter()
        q, chosen, cons, _ = evaluate(model, p, loops, isolation=iso, fmax=20.0)
        pm = min(c.value for c in cons if c.name.startswith("phase margin"))
        ratio = max(c.value for c in cons if c.name.startswith("isolation"))
        worst = max(chosen, key=lambda m: m.q if math.isfinite(m.q) else 1e300) if chosen else None
        rows.append({"scale": k, "largest_q": q, "phase_margin_deg": pm, "isolation_ratio": ratio,
                     "worst_mode": worst.label if worst else None,
                     "worst_mode_hz": worst.frequency if worst else None, "seconds": time.perf_counter() - t0})
        print(f"  x{k:<5g} largest Q {q:7.3g}  PM {pm:5.1f} deg  isolation {ratio:5.2f}  "
              f"({rows[-1]['worst_mode']}, {rows[-1]['seconds']:.0f} s)", flush=True)
    return rows


def plot(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for (name, rows), c in zip(results.items(), ["C0", "C1", "C2"]):
        x = [r["isolation_ratio"] for r in rows]
        y = [r["largest_q"] for r in rows]
        ax.plot(x, y, "-", color=c, label=name)
        for r in rows:
            ok = r["phase_margin_deg"] >= 30.0
            ax.plot(r["isolation_ratio"], r["largest_q"], "o" if ok else "x", color=c,
                    mfc=c if r["scale"] == 1 else "none", ms=8 if r["scale"] == 1 else 6)
    ax.axvline(2.0, color="0.5", ls="--", lw=1)
    ax.set_yscale("log")
    ax.set_xlabel("largest closed/open |ground -> test mass|, 10-20 Hz")
    ax.set_ylabel("largest closed-loop Q of the family's sensed modes")
    ax.set_title("aligo_quad_3d_damped: loop gains scaled (filled: shipped; x: phase margin < 30 deg)")
    ax.title.set_fontsize(9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scales", default="0.5,0.7,0.85,1,1.2,1.5")
    args = ap.parse_args(argv)
    scales = [float(x) for x in args.scales.split(",")]
    model = load_model("aligo_quad_3d_damped")
    results = {}
    for name, (loops, dofs) in FAMILIES.items():
        print(name, flush=True)
        results[name] = scan(model, loops, dofs, scales)
    (ROOT / "benchmarks" / "isolation_tradeoff.json").write_text(json.dumps(results, indent=1))
    plot(results, ROOT / "docs" / "img" / "isolation_tradeoff.png")


if __name__ == "__main__":
    main()
