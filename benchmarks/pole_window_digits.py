"""Roots of ``det T`` beside a wire's pole in extended precision: the reference for the mode finder's window.

The model's own joint-form ``T`` (its symbolic assembly, lambdified on mpmath) is evaluated in 50 digits at
``s = i p (1 + e)``, ``p`` the first fixed-end pole of the named wire (``Im z(i p) = pi`` of its hyperbolic
argument, solved in 50 digits); the roots are found by a complex secant on ``det T * e^order`` from the
given offsets (``order``: the order of the pole of ``det T``, the residue's rank minus the modes at the
pole; any value gives the same roots, it keeps the function moderate).  Nothing of the mode finder's
searches is used.  The cancellation that makes double precision fail there (relative size ``e^2``) leaves
some 30 digits at ``e = 1e-9``.  Each case sets some parameters to zero: ``closed`` (none), ``open`` (the
loop gains), ``undamped`` (the gains and the losses).

Run: ``python benchmarks/pole_window_digits.py [--model aligo_quad_3d_damped] [--wire w2_]
[--offsets 2.33e-9,2.14e-8] [--cases undamped,open,closed]`` (some 20 s a root).
"""

from __future__ import annotations

import argparse
import math

import mpmath
import sympy as sp

import e2esus
from e2esus import dag
from e2esus.analysis.mode_problem import hyperbolic_arguments
from e2esus.analysis.mode_damped import damping_parameters
from e2esus.assembly import S


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="aligo_quad_3d_damped")
    ap.add_argument("--wire", default="w2_", help="prefix of the wire's element name")
    ap.add_argument("--f0", type=float, default=493.7285, help="the pole's frequency to start from, Hz")
    ap.add_argument("--offsets", default="2.33e-9,2.14e-8", help="starting offsets e = omega / p - 1")
    ap.add_argument("--order", type=int, default=6)
    ap.add_argument("--cases", default="undamped,open,closed")
    ap.add_argument("--dps", type=int, default=50)
    args = ap.parse_args(argv)
    mpmath.mp.dps = args.dps
    model = e2esus.load_model(args.model)
    asm = model.assembly
    plain = [sp.Symbol(f"_p{k}") for k in range(len(asm.parameters))]
    sub = dict(zip(asm.parameters, plain))
    mods = [{"coth": mpmath.coth, "csch": mpmath.csch, "sech": mpmath.sech}, "mpmath"]
    f = dag.lambdify([S, *plain], dag.xreplace(asm.T, sub), modules=mods)
    name, kind, arg = next(a for a in hyperbolic_arguments(model) if a[0].startswith(args.wire))
    z = dag.lambdify([S, *plain], dag.xreplace(arg, sub), modules=mods)
    gains = model.control.gain_names() if model.control is not None else []
    losses = damping_parameters(model.plant if gains else model, None)
    cases = {"closed": {}, "open": {g: 0.0 for g in gains},
             "undamped": {**{g: 0.0 for g in gains}, **{n: 0.0 for n in losses}}}
    print(f"{args.model}: the first pole of {name} ({kind}); det T in {args.dps} digits")
    for case in args.cases.split(","):
        pm = [mpmath.mpf(float(v)) for v in model.parameter_vector(cases[case])]
        target = mpmath.pi * (1 if kind == "sinh" else mpmath.mpf(1) / 2)
        p = mpmath.findroot(lambda w: mpmath.im(z(1j * w, *pm)) - target, mpmath.mpf(2 * math.pi * args.f0))
        print(f"{case}: pole {mpmath.nstr(p / (2 * mpmath.pi), 22)} Hz")

        def g(e, pm=pm, p=p):
            return mpmath.det(mpmath.matrix(f(1j * p * (1 + e), *pm))) * e**args.order

        for e0 in (mpmath.mpf(x) for x in args.offsets.split(",")):
            x0, x1 = mpmath.mpc(e0, 0), mpmath.mpc(e0 * (1 + mpmath.mpf("1e-3")), mpmath.mpf("1e-13"))
            g0, g1 = g(x0), g(x1)
            for _ in range(40):
                x0, g0, x1 = x1, g1, x1 - g1 * (x1 - x0) / (g1 - g0)
                g1 = g(x1)
                if abs(x1 - x0) < mpmath.mpf(10) ** (-args.dps + 20):
                    break
            s = 1j * p * (1 + x1)
            q = mpmath.nstr(abs(s) / (-2 * s.real), 8) if s.real < 0 else "inf (Re s >= 0)"
            print(f"  e = {mpmath.nstr(x1.real, 12)}: f = {mpmath.nstr(abs(s) / (2 * mpmath.pi), 20)} Hz, "
                  f"Re s = {mpmath.nstr(s.real, 8)} rad/s, Q = {q}  (last step {mpmath.nstr(abs(x1 - x0), 2)})",
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
