"""Synthetic measured transfer functions of the 1-D aLIGO quad, for the worked example of docs/fitting.md.

The "measured" suspension is ``aligo_quad`` with four parameters off their
design values (``TRUE`` below).  Three transfer functions are "measured" as
a swept sine would measure them, with ``AVERAGES`` averages at every
frequency: top-mass actuator to top mass (``force_top.x -> top_mass.x``),
top-mass actuator to test mass (``force_top.x -> test_mass.x``) and
suspension point to test mass (``top.x -> test_mass.x``).  The coherence of
each point follows a signal-to-noise ratio that grows as the square root of
the response (lower in the dips), ``gamma^2 = SNR^2 / (1 + SNR^2)``, and the
noise of each point is complex Gaussian with the Bendat-Piersol standard
deviation ``|H| sqrt((1 - gamma^2) / (2 n gamma^2))`` in its real and
imaginary part.  Points with a coherence below 0.5 are dropped, and so are
points within 1.5 % of a resonance of the design or of the "measured"
suspension (an undamped quad's peaks have Q ~ 1e6; see "High-Q resonances"
in docs/fitting.md).

Usage::

    python docs/examples/make_fit_data.py measured.csv [--seed 1] [--points 150]

writes the CSV (columns ``f_hz,output,input,re,im,coherence,averages``) and
prints the true values.
"""

from __future__ import annotations

import argparse

import numpy as np

import e2esus
from e2esus.analysis.fit import Measurements, coherence_sigma

#: the "measured" suspension: design values of aligo_quad changed by 0.3 to 0.9 %
TRUE = {"m_top": 22.3, "m_uim": 21.65, "l_top": 0.4185, "l_uim": 0.2755}
#: (output, input) pairs measured
PAIRS = [("top_mass.x", "force_top.x"), ("test_mass.x", "force_top.x"), ("test_mass.x", "top.x")]
#: averages at every frequency
AVERAGES = 10
#: signal-to-noise ratio where the response is at its geometric mean over the band
SNR0 = 30.0


def make(seed=1, points=150, fmin=0.2, fmax=6.0, backend="casadi"):
    """The synthetic measurements (:class:`e2esus.analysis.fit.Measurements`) and the true values.

    Parameters
    ----------
    seed : int
        Seed of the noise (numpy's default generator).
    points : int
        Log-spaced frequencies per pair before the resonances are cut out.
    fmin, fmax : float
        Band, Hz.
    backend : str
        Backend of the responses.

    Returns
    -------
    (Measurements, dict)
    """
    model = e2esus.load_model("aligo_quad")
    rng = np.random.default_rng(seed)
    f = np.geomspace(fmin, fmax, points)
    modes = [m.frequency for p in (None, TRUE) for m in model.modes(0.05, 2 * fmax, params=p, shapes=False)]
    f = f[np.all(np.abs(np.log(f[:, None] / np.array(modes)[None, :])) > np.log(1.015), axis=1)]
    outs = list(dict.fromkeys(o for o, _ in PAIRS))
    ins = list(dict.fromkeys(i for _, i in PAIRS))
    H = model.frequency_response(f, outs, ins, backend=backend, params=TRUE)
    cols = {k: [] for k in ("f", "o", "i", "v", "c")}
    for o, i in PAIRS:
        h = H[:, outs.index(o), ins.index(i)]
        snr = SNR0 * np.sqrt(np.abs(h) / np.exp(np.mean(np.log(np.abs(h)))))
        coh = snr**2 / (1 + snr**2)
        sig = coherence_sigma(h, coh, AVERAGES)
        noisy = h + sig * (rng.standard_normal(len(h)) + 1j * rng.standard_normal(len(h)))
        keep = coh >= 0.5
        for key, val in (("f", f), ("v", noisy), ("c", coh)):
            cols[key].extend(val[keep])
        cols["o"].extend([o] * int(keep.sum()))
        cols["i"].extend([i] * int(keep.sum()))
    data = Measurements.from_arrays(cols["f"], cols["o"], cols["i"], np.array(cols["v"]), coherence=cols["c"],
                                    averages=AVERAGES, source="synthetic aligo_quad", model=model)
    return data, dict(TRUE)


def main(argv=None):
    """Write the CSV named on the command line and print the true values."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv", help="output file")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--points", type=int, default=150)
    args = p.parse_args(argv)
    data, true = make(args.seed, args.points)
    with open(args.csv, "w", newline="") as fh:
        fh.write(f"# synthetic aligo_quad measurements (docs/examples/make_fit_data.py --seed {args.seed}); "
                 f"true values: {', '.join(f'{k}={v}' for k, v in true.items())}\n")
        data.to_csv(fh, form="complex")
    print(f"{args.csv}: {len(data)} rows, pairs {', '.join(f'{o}/{i}' for o, i in data.pairs())}")
    for k, v in true.items():
        print(f"  {k} = {v}")


if __name__ == "__main__":
    main()
