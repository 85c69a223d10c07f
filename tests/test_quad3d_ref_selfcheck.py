"""Self-checks of the independent references (tests/quad3d_ref.py, tests/roll_sway_ref.py): equilibrium,
analytic Hessians against complex-step and high-precision differences of the literal potentials, limits."""

import numpy as np
import pytest
import quad3d_ref
import roll_sway_ref


def test_quad_reference_selfcheck():
    res = quad3d_ref.selfcheck(verbose=False)
    assert res


def test_roll_sway_reference_selfcheck():
    res = roll_sway_ref.selfcheck(verbose=False, symbolic=False)
    assert res


def test_quad_reference_blade_loads_carry_the_weight():
    """Each blade holds half the weight of the stages below it (vertical component), by symmetry."""
    q = quad3d_ref.QuadRef()
    loads = q.blade_static_loads()
    g = 9.81
    below = {1: 22.11 + 22.011 + 39.6 + 39.6, 2: 22.011 + 39.6 + 39.6, 3: 39.6 + 39.6}
    for name, load in loads.items():
        stage = int(name[5])
        assert load == pytest.approx(0.5 * g * below[stage], rel=1e-12), name
    assert np.allclose(q.K, q.K.T, rtol=0, atol=1e-9 * np.max(np.abs(q.K)))
