"""The conditioned form numeric backends evaluate: same H, and accurate where the joint form is not."""

import mpmath
import numpy as np
import pytest
import sympy as sp

import e2esus

MODS = [{"coth": mpmath.coth, "csch": mpmath.csch, "sech": mpmath.sech}, "mpmath"]


def mp_response(asm, s, pvec, dps=30):
    """H(s) of an assembly in `dps`-digit arithmetic (all inputs)."""
    with mpmath.workdps(dps):
        args = [asm.s, *asm.parameters]
        pm = [mpmath.mpf(float(x)) for x in pvec]
        T, A, C, X = (mpmath.matrix(sp.lambdify(args, M, modules=MODS)(s, *pm)) for M in (asm.T, asm.A, asm.C_R, asm.C_X))
        R = mpmath.matrix(T.rows, A.cols)
        for j in range(A.cols):
            col = mpmath.lu_solve(T, A.column(j))
            for i in range(T.rows):
                R[i, j] = col[i]
        return C * R + X


@pytest.mark.parametrize("name", ["double_pendulum", "los_mirror", "aligo_quad"])
def test_conditioned_form_has_the_same_response(name):
    """Both forms agree to 25 digits at complex Laplace points: the congruence is exact."""
    m = e2esus.load_model(f"models/{name}.toml")
    asm = m.assembly
    cond = asm.conditioned
    assert cond is not None and cond.T.shape == asm.T.shape
    rng = np.random.default_rng(5)
    for _ in range(3):
        s = mpmath.mpc(rng.uniform(-0.5, 0.5), rng.uniform(0.5, 3000))
        a = mp_response(asm, s, m.parameter_vector(), dps=40)
        b = mp_response(cond, s, m.parameter_vector(), dps=40)
        with mpmath.workdps(40):
            assert mpmath.mnorm(a - b, 1) <= mpmath.mpf("1e-25") * mpmath.mnorm(a, 1)


@pytest.mark.parametrize("backend", ["numpy", pytest.param("compiled", marks=pytest.mark.compiler)])
def test_low_frequency_accuracy_against_30_digits(backend):
    """||dH(f)||/||H(f)|| <= 1e-11 against 30-digit mpmath of the joint-form T, A, 0.1 Hz - 2 kHz.

    In the joint form every wire's two end accelerances agree to (s'l)^2/2 at
    low frequency and the pendulum physics is their difference; evaluated
    in double precision that form gives 1e-11 - 1e-10 below 1 Hz.
    """
    import shutil

    if backend == "compiled" and shutil.which("cc") is None:
        pytest.skip("no C compiler")
    m = e2esus.load_model("models/cella_chain.toml")
    f = np.array([0.1, 0.17, 0.3, 0.7, 1.3, 2.5, 11.0, 60.0, 333.0, 2000.0])
    H = m.frequency_response(f, inputs=["top.x"], backend=backend)
    for k, fk in enumerate(f):
        ref = mp_response(m.assembly, mpmath.mpc(0, 2 * mpmath.pi * fk), m.parameter_vector())
        r = np.array([complex(ref[i, 0]) for i in range(ref.rows)])
        err = np.linalg.norm(H[k, :, 0] - r) / np.linalg.norm(r)
        assert err <= 1e-11, (fk, err)
