"""Synthetic measured transfer functions of the 3-D aLIGO quad, for the second worked example of docs/fitting.md.

The "measured" suspension is ``aligo_quad_3d`` with the d-value, the three
blade frequencies and the pitch moment of inertia of the top mass off their
design values by 2.5 to 4 % (``TRUE`` below): the kind of error a real build
has (wire clamps a fraction of a millimetre off, blades a little stiffer or
softer than specified).  Four transfer functions are "measured" as a
commissioner measures a suspension with its top-mass (M1) actuators and
sensors, a swept sine with ``AVERAGES`` averages at every frequency:
longitudinal force to longitudinal displacement (``top.x -> top.x``, m/N),
pitch torque to pitch angle (``top.pitch -> top.pitch``, rad/(N m)),
vertical force to vertical displacement (``top.z -> top.z``, m/N) and the
longitudinal-to-pitch cross-coupling (``top.x -> top.pitch``, rad/N).  The
coherence of each point follows a signal-to-noise ratio that grows as the
square root of the response (lower in the dips), ``gamma^2 = SNR^2 / (1 +
SNR^2)``, and the noise of each point is complex Gaussian with the
Bendat-Piersol standard deviation ``|H| sqrt((1 - gamma^2) / (2 n
gamma^2))`` in its real and imaginary part (as in ``make_fit_data.py``).
Points with a coherence below 0.5 are dropped, and so are points within
1.5 % of a resonance of the design or of the "measured" suspension in the
mode family of the pair (longitudinal-pitch for the x and pitch pairs,
vertical for the z pair; the other families do not appear in these
transfer functions of the symmetric suspension).

Usage::

    python docs/examples/make_fit_data_quad3d.py measured_quad3d.csv [--seed 1] [--points 200]

writes the CSV (columns ``f_hz,output,input,re,im,coherence,averages``) and
prints the true values.  Finding the resonances of the two suspensions (the
mode finder, with mode shapes for the families) takes most of the run
(2 min 38 s for the whole script on one core of a shared machine).
"""

from __future__ import annotations

import argparse

import numpy as np

import e2esus
from e2esus.analysis.fit import Measurements, coherence_sigma

MODEL = "aligo_quad_3d"
#: the "measured" suspension: design values of aligo_quad_3d changed by 2.5 to 4 %
#: (design: d = 1 mm, f_blade1 = 2.33 Hz, f_blade2 = 2.48 Hz, f_blade3 = 1.78 Hz, top_Iyy = 0.0712 kg m^2)
TRUE = {"d": 1.04e-3, "f_blade1": 2.40, "f_blade2": 2.41, "f_blade3": 1.83, "top_Iyy": 0.0730}
#: (output, input) pairs measured, and the mode family whose resonances appear in each
PAIRS = [("top.x", "top.x"), ("top.pitch", "top.pitch"), ("top.z", "top.z"), ("top.pitch", "top.x")]
FAMILY = {"top.x": "longitudinal-pitch", "top.pitch": "longitudinal-pitch", "top.z": "vertical"}
#: averages at every frequency
AVERAGES = 10
#: signal-to-noise ratio where the response is at its geometric mean over the band
SNR0 = 30.0
#: points closer than this (relative) to a resonance of their family are dropped
CUT = 0.015


def resonances(model, fmin=0.1, fmax=10.0):
    """Resonance frequencies by mode family of the design and of the "measured" suspension.

    Parameters
    ----------
    model : e2esus.model.Model
        ``aligo_quad_3d``.
    fmin, fmax : float
        Band, Hz (searched a little wider, by the cut).

    Returns
    -------
    dict
        ``{family: [Hz, ...]}`` over both parameter sets.
    """
    out = {}
    for p in (None, TRUE):
        for m in model.modes(fmin / (1 + 2 * CUT), fmax * (1 + 2 * CUT), params=p):
            out.setdefault(m.family, []).append(float(m.frequency))
    return out


def make(seed=1, points=200, fmin=0.1, fmax=10.0, backend="casadi", modes=None, model=None):
    """The synthetic measurements (:class:`e2esus.analysis.fit.Measurements`) and the true values.

    Parameters
    ----------
    seed : int
        Seed of the noise (numpy's default generator).
    points : int
        Log-spaced frequencies per pair before points are cut out.
    fmin, fmax : float
        Band, Hz.
    backend : str
        Backend of the responses.
    modes : dict, optional
        ``{family: [Hz, ...]}`` from :func:`resonances` (computed if not given).
    model : e2esus.model.Model, optional
        ``aligo_quad_3d`` (loaded if not given).

    Returns
    -------
    (Measurements, dict)
    """
    model = e2esus.load_model(MODEL) if model is None else model
    if modes is None:
        modes = resonances(model, fmin, fmax)
    rng = np.random.default_rng(seed)
    f = np.geomspace(fmin, fmax, points)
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
        fam = {FAMILY[o], FAMILY[i]}
        res = np.array([x for fm in fam for x in modes.get(fm, [])])
        keep = coh >= 0.5
        if res.size:
            keep &= np.all(np.abs(np.log(f[:, None] / res[None, :])) > np.log(1 + CUT), axis=1)
        for key, val in (("f", f), ("v", noisy), ("c", coh)):
            cols[key].extend(val[keep])
        cols["o"].extend([o] * int(keep.sum()))
        cols["i"].extend([i] * int(keep.sum()))
    data = Measurements.from_arrays(cols["f"], cols["o"], cols["i"], np.array(cols["v"]), coherence=cols["c"],
                                    averages=AVERAGES, source=f"synthetic {MODEL}", model=model)
    return data, dict(TRUE)


def main(argv=None):
    """Write the CSV named on the command line and print the true values."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv", help="output file")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--points", type=int, default=200)
    args = p.parse_args(argv)
    data, true = make(args.seed, args.points)
    with open(args.csv, "w", newline="") as fh:
        fh.write(f"# synthetic {MODEL} measurements (docs/examples/make_fit_data_quad3d.py --seed {args.seed} "
                 f"--points {args.points}); true values: {', '.join(f'{k}={v}' for k, v in true.items())}\n")
        data.to_csv(fh, form="complex")
    print(f"{args.csv}: {len(data)} rows, pairs {', '.join(f'{o}/{i}' for o, i in data.pairs())}")
    for k, v in true.items():
        print(f"  {k} = {v}")


if __name__ == "__main__":
    main()
