"""Every violin group of a mode table counted against the physics: 2N modes per harmonic for N identical
wires between the same two bodies in 3-D (two polarisations), N in 1-D.

The expected sizes come from the model files (``tests/violin_groups.py``: the wires of each stage read
from ``connect`` and their tables), not from the finder.  Degenerate members of a group are one line with
their multiplicity; every root carries a finite error estimate and says how it was resolved.  The damped
modes at a wire's pole are checked against the damped string's closed form.  The 3-D quads' tables (to
1 kHz, with three- and four-wire stages) are counted the same way in ``benchmarks/violin_groups.py``.
"""

import math
import warnings
from importlib.resources import files
from pathlib import Path

import pytest

import e2esus
from violin_groups import count_violin_groups, wire_groups

FOUR_WIRES = """[model]
name = "four_wire_3d"
description = "A cylinder on four identical vertical wires from four suspension points"
connect = [
  ["w_pp.top", "s_pp"], ["w_pp.bottom", "body.p_pp"],
  ["w_mp.top", "s_mp"], ["w_mp.bottom", "body.p_mp"],
  ["w_pm.top", "s_pm"], ["w_pm.bottom", "body.p_pm"],
  ["w_mm.top", "s_mm"], ["w_mm.bottom", "body.p_mm"],
]
outputs = ["body.x", "body.y", "body.z", "body.roll", "body.pitch", "body.yaw"]

[parameters]
m = 10.0                  # kg
radius = 0.1              # m
thickness = 0.1           # m
L = 0.45                  # m, wire length
a = 0.02                  # m, half separation of the wires along x
b = 0.08                  # m, half separation along y
h = 0.005                 # m, attachment points above the centre of mass
wire_radius = 1.5e-4      # m
steel_density = 7800.0    # kg/m^3
E_steel = 2.0e11               # Pa
wire_gamma = 0.0          # 1/s
g = 9.81                  # m/s^2

[derived]
rho_l = "pi*wire_radius**2*steel_density"
EA = "E_steel*pi*wire_radius**2"

[[elements]]
name = "s_pp"
type = "displacement"
position = ["a", "b", 0]
[[elements]]
name = "s_mp"
type = "displacement"
position = ["-a", "b", 0]
[[elements]]
name = "s_pm"
type = "displacement"
position = ["a", "-b", 0]
[[elements]]
name = "s_mm"
type = "displacement"
position = ["-a", "-b", 0]

[[elements]]
name = "w_pp"
type = "wire3d"
linear_density = "rho_l"
axial_stiffness = "EA"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "w_mp"
type = "wire3d"
linear_density = "rho_l"
axial_stiffness = "EA"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "w_pm"
type = "wire3d"
linear_density = "rho_l"
axial_stiffness = "EA"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "w_mm"
type = "wire3d"
linear_density = "rho_l"
axial_stiffness = "EA"
gamma_over_rho = "wire_gamma"

[[elements]]
name = "body"
type = "rigid_body"
mass = "m"
radius = "radius"
length = "thickness"
position = [0, 0, "L + h"]
points = { p_pp = ["a", "b", "-h"], p_mp = ["-a", "b", "-h"], p_pm = ["a", "-b", "-h"], p_mm = ["-a", "-b", "-h"] }
"""

TWO_STAGES = """[model]
name = "two_stage_3d"
description = "Two cylinders in series, each on four identical vertical wires"
connect = [
  ["w_pp.top", "s_pp"], ["w_pp.bottom", "upper.p_pp"],
  ["w_mp.top", "s_mp"], ["w_mp.bottom", "upper.p_mp"],
  ["w_pm.top", "s_pm"], ["w_pm.bottom", "upper.p_pm"],
  ["w_mm.top", "s_mm"], ["w_mm.bottom", "upper.p_mm"],
  ["v_pp.top", "upper.q_pp"], ["v_pp.bottom", "lower.p_pp"],
  ["v_mp.top", "upper.q_mp"], ["v_mp.bottom", "lower.p_mp"],
  ["v_pm.top", "upper.q_pm"], ["v_pm.bottom", "lower.p_pm"],
  ["v_mm.top", "upper.q_mm"], ["v_mm.bottom", "lower.p_mm"],
]
outputs = ["upper.x", "upper.y", "upper.z", "upper.roll", "upper.pitch", "upper.yaw", "lower.x", "lower.y", "lower.z", "lower.roll", "lower.pitch", "lower.yaw"]

[parameters]
m = 10.0                  # kg
radius = 0.1              # m
thickness = 0.1           # m
L = 0.45                  # m, upper wire length
L2 = 0.3                  # m, lower wire length
a = 0.02                  # m, half separation of the wires along x
b = 0.08                  # m, half separation along y
h = 0.005                 # m, attachment points above the centre of mass
wire_radius = 1.5e-4      # m
steel_density = 7800.0    # kg/m^3
E_steel = 2.0e11               # Pa
wire_gamma = 0.0          # 1/s
g = 9.81                  # m/s^2

r2 = 1.0e-4              # m, lower wire radius

[derived]
rho_2 = "pi*r2**2*steel_density"
EA2 = "E_steel*pi*r2**2"
rho_l = "pi*wire_radius**2*steel_density"
EA = "E_steel*pi*wire_radius**2"

[[elements]]
name = "s_pp"
type = "displacement"
position = ["a", "b", 0]
[[elements]]
name = "s_mp"
type = "displacement"
position = ["-a", "b", 0]
[[elements]]
name = "s_pm"
type = "displacement"
position = ["a", "-b", 0]
[[elements]]
name = "s_mm"
type = "displacement"
position = ["-a", "-b", 0]

[[elements]]
name = "w_pp"
type = "wire3d"
linear_density = "rho_l"
axial_stiffness = "EA"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "w_mp"
type = "wire3d"
linear_density = "rho_l"
axial_stiffness = "EA"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "w_pm"
type = "wire3d"
linear_density = "rho_l"
axial_stiffness = "EA"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "w_mm"
type = "wire3d"
linear_density = "rho_l"
axial_stiffness = "EA"
gamma_over_rho = "wire_gamma"

[[elements]]
name = "v_pp"
type = "wire3d"
linear_density = "rho_2"
axial_stiffness = "EA2"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "v_mp"
type = "wire3d"
linear_density = "rho_2"
axial_stiffness = "EA2"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "v_pm"
type = "wire3d"
linear_density = "rho_2"
axial_stiffness = "EA2"
gamma_over_rho = "wire_gamma"
[[elements]]
name = "v_mm"
type = "wire3d"
linear_density = "rho_2"
axial_stiffness = "EA2"
gamma_over_rho = "wire_gamma"

[[elements]]
name = "upper"
type = "rigid_body"
mass = "m"
radius = "radius"
length = "thickness"
position = [0, 0, "L + h"]
points = { p_pp = ["a", "b", "-h"], p_mp = ["-a", "b", "-h"], p_pm = ["a", "-b", "-h"], p_mm = ["-a", "-b", "-h"], q_pp = ["a", "b", "h"], q_mp = ["-a", "b", "h"], q_pm = ["a", "-b", "h"], q_mm = ["-a", "-b", "h"] }

[[elements]]
name = "lower"
type = "rigid_body"
mass = "m"
radius = "radius"
length = "thickness"
position = [0, 0, "L + 2*h + L2 + h"]
points = { p_pp = ["a", "b", "-h"], p_mp = ["-a", "b", "-h"], p_pm = ["a", "-b", "-h"], p_mm = ["-a", "-b", "-h"] }
"""

THREE_WIRES = """[model]
name = "three_wire_1d"
description = "A mass on three identical wires (1-D)"
connect = [
  ["wire1.top", "top"], ["wire1.bottom", "mass1"],
  ["wire2.top", "top"], ["wire2.bottom", "mass1"],
  ["wire3.top", "top"], ["wire3.bottom", "mass1"],
]
outputs = ["mass1.x"]

[parameters]
m1 = 2.0                # kg
l = 0.5                 # m
wire_radius = 2.0e-4    # m
wire_density = 7.8e3    # kg/m^3
gamma_over_rho = 0.0    # 1/s
g = 9.81

[[elements]]
name = "top"
type = "displacement"
[[elements]]
name = "wire1"
type = "wire"
length = "l"
radius = "wire_radius"
density = "wire_density"
gamma_over_rho = "gamma_over_rho"
tension = "m1*g/3"
[[elements]]
name = "wire2"
type = "wire"
length = "l"
radius = "wire_radius"
density = "wire_density"
gamma_over_rho = "gamma_over_rho"
tension = "m1*g/3"
[[elements]]
name = "wire3"
type = "wire"
length = "l"
radius = "wire_radius"
density = "wire_density"
gamma_over_rho = "gamma_over_rho"
tension = "m1*g/3"
[[elements]]
name = "mass1"
type = "mass"
mass = "m1"
"""


def check_groups(path, table):
    """Every (group, harmonic) of the table holds the expected number; harmonics 1.. of every group present."""
    counts, per, mixed = count_violin_groups(path, table)
    assert mixed == []
    assert per, "the model has wires"
    for g, expected in per.items():
        orders = sorted(n for gg, n in counts if gg == g)
        assert orders and orders == list(range(1, orders[-1] + 1)), (g, orders)
        for n in orders:
            assert counts[(g, n)] == expected, (path, g, n, counts[(g, n)], expected)
    # degenerate members are one line: no two lines of a group closer than the finder's resolution
    f = sorted(m.frequency for m in table)
    assert all(b - a > 1e-9 * b for a, b in zip(f, f[1:]))
    for m in table:
        assert math.isfinite(m.error) and 0 < m.error < 1e-6 * abs(m.s), (m.label, m.error)
        assert m.method in ("double", "30-digit", "pole", "damped pole", "window")
    return counts, per


@pytest.fixture(scope="module")
def files_(tmp_path_factory):
    d = tmp_path_factory.mktemp("groups")
    out = {}
    for name, text in (("four_wire_3d", FOUR_WIRES), ("two_stage_3d", TWO_STAGES), ("three_wire_1d", THREE_WIRES)):
        (d / f"{name}.toml").write_text(text)
        out[name] = d / f"{name}.toml"
    damped = FOUR_WIRES.replace('wire_gamma = 0.0 ', 'wire_gamma = 0.05').replace(
        'name = "four_wire_3d"', 'name = "four_wire_3d_damped"')
    (d / "four_wire_3d_damped.toml").write_text(damped)
    out["four_wire_3d_damped"] = d / "four_wire_3d_damped.toml"
    return out


def test_the_expected_sizes_come_from_the_files(files_):
    """The reading of the files itself: four wires in 3-D (8), three in 1-D (3), the quad's stages (4, 8, 8, 8)."""
    assert [per for _, per in wire_groups(files_["four_wire_3d"]).values()] == [8]
    assert [per for _, per in wire_groups(files_["three_wire_1d"]).values()] == [3]
    assert [per for _, per in wire_groups(files_["two_stage_3d"]).values()] == [8, 8]
    quad = Path(str(files("e2esus") / "models" / "aligo_quad_3d.toml"))
    assert sorted(per for _, per in wire_groups(quad).values()) == [4, 8, 8, 8]


@pytest.mark.parametrize("name, fmax, harmonics", [("four_wire_3d", 500.0, 2), ("three_wire_1d", 700.0, 2),
                                                   ("two_stage_3d", 600.0, 1)])
def test_violin_groups_of_small_models(files_, name, fmax, harmonics):
    """``two_stage_3d`` has 48 unknowns: its counts next to the poles are the large models' (the quad's 84)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        table = e2esus.load_model(str(files_[name])).modes(0.1, fmax)
    counts, per = check_groups(files_[name], table)
    assert min(max(n for gg, n in counts if gg == g) for g in per) >= harmonics


@pytest.mark.parametrize("name, fmax", [("double_pendulum_3d", 400.0), ("los_mirror", 800.0),
                                        ("triple_pendulum", 1000.0)])
def test_violin_groups_of_shipped_models(name, fmax):
    model = e2esus.load_model(name)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        table = model.modes(0.1, fmax)
    counts, _ = check_groups(model.source, table)
    assert max(n for _, n in counts) >= 2


def test_damped_modes_at_the_pole_follow_the_damped_string(files_):
    """With a viscous loss gamma/rho on identical wires, the modes at their common pole (bodies at rest) obey
    the damped string's s^2 + (gamma/rho) s + omega_n^2 = 0, omega_n the undamped pole."""
    undamped = e2esus.load_model(str(files_["four_wire_3d"])).modes(0.1, 500.0)
    damped = e2esus.load_model(str(files_["four_wire_3d_damped"])).modes(0.1, 500.0)
    check_groups(files_["four_wire_3d_damped"], damped)
    poles = [m for m in undamped if m.method == "pole"]
    at = [m for m in damped if m.method == "damped pole"]
    assert len(poles) == len(at) == 2
    for p, d in zip(poles, at):
        assert d.multiplicity == p.multiplicity
        wn = 2 * math.pi * p.frequency
        g = 0.05
        assert d.s.real == pytest.approx(-g / 2, rel=1e-9)
        assert d.s.imag == pytest.approx(math.sqrt(wn**2 - (g / 2) ** 2), rel=1e-12)
