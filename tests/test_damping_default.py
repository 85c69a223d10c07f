"""The mode finder finds the loss parameters itself (damping rates and loss angles declared by elements)."""

import math

import pytest

import e2esus


def test_quad_loss_angles_are_found_without_naming_them():
    quad = e2esus.load_model("models/aligo_quad.toml")
    phis = sorted({str(x) for el in quad.elements for x in el.damping_symbols()})
    assert phis and all(p in quad.symbols for p in phis)
    auto = quad.modes(0.3, 5.0)
    named = quad.modes(0.3, 5.0, damping=phis)
    assert len(auto) == len(named) == 4
    for a, b in zip(auto, named):
        assert a.frequency == pytest.approx(b.frequency, rel=1e-12)
        assert math.isfinite(a.q) and a.q == pytest.approx(b.q, rel=1e-9)
