"""Modes exactly at a wire's fixed-fixed frequency (the wire vibrates between motionless ends) are found.

A mirror on four identical legs (two wire loops): near the legs' first violin frequency there are eight
modes (four legs x two transverse polarisations).  Five of them leave the mirror still and sit exactly at
the pole of the wire entries of T; the count must not lose them.  The independent check is continuity:
a slightly asymmetric geometry separates the eight modes, which the ordinary search finds one by one.
"""

import math

import pytest

import e2esus

MODEL = """[model]
name = "four_legs"
description = "Mirror on two wire loops (four legs)"
connect = [
  ["leg1.top", "s1"], ["leg1.bottom", "mirror.a1"],
  ["leg2.top", "s2"], ["leg2.bottom", "mirror.a2"],
  ["leg3.top", "s3"], ["leg3.bottom", "mirror.b1"],
  ["leg4.top", "s4"], ["leg4.bottom", "mirror.b2"],
]
outputs = ["mirror.x", "mirror.y", "mirror.z", "mirror.roll", "mirror.pitch", "mirror.yaw"]

[parameters]
m = 10.0
r = 0.125
L = 0.10
xl = 0.03
g = 9.81
rho = 4.4e-4
EA = 1.5e4

[[elements]]
name = "s1"
type = "displacement"
position = ["-xl", "-r", 0]
[[elements]]
name = "s2"
type = "displacement"
position = ["-xl", "r", 0]
[[elements]]
name = "s3"
type = "displacement"
position = ["xl", "-r", 0]
[[elements]]
name = "s4"
type = "displacement"
position = ["xl", "r", 0]

[[elements]]
name = "leg1"
type = "wire3d"
linear_density = "rho"
axial_stiffness = "EA"
[[elements]]
name = "leg2"
type = "wire3d"
linear_density = "rho"
axial_stiffness = "EA"
[[elements]]
name = "leg3"
type = "wire3d"
linear_density = "rho"
axial_stiffness = "EA"
[[elements]]
name = "leg4"
type = "wire3d"
linear_density = "rho"
axial_stiffness = "EA"

[[elements]]
name = "mirror"
type = "rigid_body"
mass = "m"
radius = "r"
length = "L"
position = [0, 0, 0.5]
points = { a1 = ["-xl", "-r", 0], a2 = ["-xl", "r", 0], b1 = ["xl", "-r", 0], b2 = ["xl", "r", 0] }
"""


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    d = tmp_path_factory.mktemp("legs")
    sym = d / "four_legs.toml"
    sym.write_text(MODEL)
    pert = d / "perturbed.toml"
    text = MODEL.replace('position = ["-xl", "-r", 0]', 'position = ["-xl", "-r", 2e-5]', 1)
    text = text.replace('position = ["xl", "r", 0]', 'position = ["xl", "r", -1.3e-5]', 1)
    assert text != MODEL
    pert.write_text(text)
    return e2esus.load_model(sym), e2esus.load_model(pert)


def test_all_eight_violin_modes_are_counted(models):
    sym, pert = models
    a = sym.modes(230.0, 240.0)
    b = pert.modes(230.0, 240.0)
    assert sum(m.multiplicity for m in b) == 8 and all(m.multiplicity == 1 for m in b)
    assert sum(m.multiplicity for m in a) == 8
    # the symmetric modes lie within the spread of the perturbed ones (continuity of the spectrum)
    lo, hi = min(m.frequency for m in b), max(m.frequency for m in b)
    assert all(lo * (1 - 1e-5) < m.frequency < hi * (1 + 1e-5) for m in a)


def test_modes_at_the_pole_are_the_fixed_fixed_string_frequency(models):
    sym, _ = models
    # (two of the other three are a pair 5e-11 apart, within their rounding errors: one line of multiplicity 2)
    table = sym.modes(230.0, 240.0)
    assert sorted(m.multiplicity for m in table) == [1, 2, 5]
    (at,) = [m for m in table if m.multiplicity == 5]
    # vertical legs of length 0.5 m each carry a quarter of the weight; a/(2 l) written out here
    tension = 10.0 * 9.81 / 4
    f_ff = math.sqrt(tension / 4.4e-4) / (2 * 0.5)
    assert at.frequency == pytest.approx(f_ff, rel=1e-12)
    # the mirror stays still and all four legs share the energy: a collective mode
    assert at.energy["mirror"] < 1e-12
    assert at.label == "violin 1, collective: leg1, leg2, leg3, leg4"
    assert all(0.15 < at.energy[f"leg{k}"] < 0.35 for k in range(1, 5))
