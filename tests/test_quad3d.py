"""The 3-D quadruple suspension against an independent lumped model (tests/quad3d_ref.py: rigid bodies,
massless elastic wires and blade springs whose axes are fixed in the bodies that carry them, exact
rotations, stiffness from the Hessian of the potential energy)."""

import math

import numpy as np
import pytest
import quad3d_ref as ref

from e2esus.modelfile import load_model

#: wire densities scaled down by 1e-6: the wires of e2esus become as light as the reference's massless ones
LIGHT = {"steel_density": 7800e-6, "silica_density": 2200e-6}
FAMILIES = {"longitudinal-pitch", "transverse-roll", "vertical", "yaw"}
#: the package's parameters -> the reference's
RIGID_BLADES = {"f_blade1": 1e5, "f_blade2": 1e5, "f_blade3": 1e5}
VERTICAL_WIRES = {"y1u": 0.09, "y2u": 0.06, "y3u": 0.1762}


@pytest.fixture(scope="module")
def quad():
    return load_model("aligo_quad_3d")


@pytest.fixture(scope="module")
def light_modes(quad):
    return quad.modes(0.1, 20, params=LIGHT)


@pytest.fixture(scope="module")
def reference():
    return ref.QuadRef()


def test_24_rigid_body_modes_match_the_lumped_model(light_modes, reference):
    """All four families, transverse-roll included (the blades turn with the top mass and the UIM)."""
    assert len(light_modes) == 24 and all(m.multiplicity == 1 for m in light_modes)
    f = np.array([m.frequency for m in light_modes])
    fr = np.asarray(reference.frequencies())
    # measured: 1.1e-10 (the wires' remaining mass)
    assert np.max(np.abs(f / fr - 1)) < 1e-8
    # every mode is labelled with its family and its dominant body and degree of freedom
    for m in light_modes:
        assert m.family in FAMILIES
        assert m.label.startswith(m.family + ": ") and f"({m.element})" in m.label
        assert m.dof in {"x", "y", "z", "roll", "pitch", "yaw"}


@pytest.mark.parametrize("limit", [RIGID_BLADES, VERTICAL_WIRES], ids=["rigid-blades", "vertical-wires"])
def test_limits_reproduce_the_ground_fixed_blade_axes(quad, limit):
    """Where the blades' turning axis cannot matter (stiff blades; wires along the axis, so no static load
    across it), the model agrees to 1e-9 with the reference whose blade axes stay vertical in the GRF (the
    model e2esus had before; see docs/blade.md)."""
    table = quad.modes(0.1, 100, params={**LIGHT, **limit}, shapes=False)     # stiff blades: bounce up to 55 Hz
    f = np.array([m.frequency for m in table for _ in range(m.multiplicity)])
    fixed = np.asarray(ref.QuadRef(limit, blade_frame="ground").frequencies())
    turning = np.asarray(ref.QuadRef(limit, blade_frame="body").frequencies())
    assert len(f) == 24
    assert np.max(np.abs(f / fixed - 1)) < 1e-9
    assert np.max(np.abs(f / turning - 1)) < 1e-9


def test_the_turning_blades_move_only_the_transverse_roll_family(light_modes):
    """Against the GRF-fixed axes: the other three families are untouched (e x F_0 has no component about
    z or along e, and the wires are not inclined in x); transverse-roll moves by up to 17 %."""
    fixed = ref.QuadRef(blade_frame="ground")
    fr, _, dom = fixed.modes()
    f = np.array([m.frequency for m in light_modes])
    for m in light_modes:
        k = int(np.argmin(np.abs(fr - m.frequency)))
        if m.family != "transverse-roll":
            assert abs(m.frequency / fr[k] - 1) < 1e-8, m.label
    roll = [m for m in light_modes if m.family == "transverse-roll"]
    worst = max(min(abs(m.frequency / x - 1) for x in fr) for m in roll)
    assert 0.1 < worst < 0.25
    assert len(f) == 24


def test_modes_do_not_depend_on_the_search_grid(quad, light_modes):
    """The count's sign change can fall one grid interval away from a pitch mode of a body hung 1 mm above
    its centre of mass (its eigenvalue places the root to 1e-3 only); the determinant's root is found anyway."""
    from e2esus.analysis.modes import find_modes

    other = find_modes(quad, 0.1, 20, params=LIGHT, n_grid=1990, shapes=False)
    np.testing.assert_allclose([m.frequency for m in other], [m.frequency for m in light_modes], rtol=1e-9, atol=0)


def test_families_follow_the_symmetry(light_modes):
    # 6 modes per family-pair by symmetry: 8 longitudinal-pitch, 8 transverse-roll, 4 vertical, 4 yaw
    count = {fam: sum(1 for m in light_modes if m.family == fam) for fam in FAMILIES}
    assert count == {"longitudinal-pitch": 8, "transverse-roll": 8, "vertical": 4, "yaw": 4}
    members = {"longitudinal-pitch": ("x", "pitch"), "transverse-roll": ("y", "roll"), "vertical": ("z",),
               "yaw": ("yaw",)}
    for m in light_modes:
        allowed = members[m.family]
        other = max(abs(v) for ch, v in m.shape.items() if ch.rpartition(".")[2] not in allowed
                    and ch.count(".") == 1)
        # (before inverse iteration, the null vectors of T from the SVD leaked up to 3e-3 across families; the
        # responses keep the families apart to 1e-12, test_each_family_stays_in_its_family)
        assert other < 1e-9, (m.label, other)


def test_nominal_wire_mass_shifts_are_of_the_order_of_the_wire_mass(quad, light_modes):
    """With the real wire densities every rigid-body mode moves by about the wires' mass over the stage mass."""
    nominal = quad.modes(0.1, 20)
    assert len(nominal) == 24
    shift = np.array([abs(a.frequency / b.frequency - 1) for a, b in zip(nominal, light_modes)])
    info = quad.element_data()
    wire_mass = sum(info[name]["linear_density"] * info[name]["length"] for name in info
                    if name.startswith("w") and "linear_density" in info[name])
    lightest_stage = 22.011
    assert 1e-6 < np.max(shift) < wire_mass / lightest_stage
    # the shifts are downwards (added inertia) except where the wires' own weight adds restoring force
    assert np.median(shift) > 1e-5


def _away_from_modes(f, modes, margin=0.05):
    return all(abs(f / m.frequency - 1) > margin for m in modes)


_TM = ["tm.x", "tm.y", "tm.z", "tm.roll", "tm.pitch", "tm.yaw"]


@pytest.mark.parametrize("drive", ["ground_x", "ground_y", "ground_z", "ground_roll", "ground_pitch", "ground_yaw"])
def test_ground_responses_match_the_lumped_model(quad, light_modes, reference, drive):
    """Every structure drive to every test-mass degree of freedom, away from the resonances; ground_roll
    turns the blades clamped to the structure as well."""
    f = np.array([0.05, 0.15, 0.8, 1.7, 6.0, 15.0, 40.0, 100.0])
    f = np.array([x for x in f if _away_from_modes(x, light_modes)])
    h = quad.drive_response(f, drive, _TM, backend="numpy", params=LIGHT)
    hr = reference.transfer(f, drive)[:, 18:24]
    scale = max(float(np.max(np.abs(hr))), 1e-300)
    # measured: 5e-9 relative where the response is above 1e-6 of its largest entry, 1e-12 of it elsewhere
    assert np.all(np.abs(h - hr) <= 1e-7 * np.abs(hr) + 1e-11 * scale)


def _reference_force_response(reference, f, coord):
    """Response of every body coordinate to a unit generalised force on ``coord`` (0..23), from K and M."""
    out = []
    for x in f:
        w = 2 * math.pi * x
        e = np.zeros(24)
        e[coord] = 1.0
        out.append(np.linalg.solve(reference.K - w**2 * reference.M, e))
    return np.array(out)


def test_test_mass_force_response_matches_the_lumped_model(quad, light_modes, reference):
    f = np.array([0.05, 0.8, 6.0, 40.0, 200.0])
    for k, out in ((18, "tm.x"), (19, "tm.y"), (21, "tm.roll"), (23, "tm.yaw")):
        h = quad.frequency_response(f, [out], [out], backend="numpy", params=LIGHT)[:, 0, 0]
        np.testing.assert_allclose(h, _reference_force_response(reference, f, k)[:, k], rtol=1e-7, atol=0)


_ZERO = {"ground_x": ("y", "roll", "yaw", "z"), "ground_y": ("x", "pitch", "yaw", "z"),
         "ground_z": ("x", "y", "roll", "pitch", "yaw"), "ground_yaw": ("x", "y", "z", "roll", "pitch"),
         "ground_roll": ("x", "pitch", "yaw", "z")}


@pytest.mark.parametrize("drive", sorted(_ZERO))
def test_each_family_stays_in_its_family(quad, drive):
    f = np.geomspace(0.1, 300, 23)
    H = quad.drive_response(f, drive, backend="numpy")
    scale = np.max(np.abs(H), axis=1)
    for k, o in enumerate(quad.outputs):
        if o.rpartition(".")[2] in _ZERO[drive]:
            assert np.all(np.abs(H[:, k]) <= 1e-12 * scale), (drive, o, np.max(np.abs(H[:, k]) / scale))


def test_ground_pitch_about_the_suspension_points_moves_nothing(quad):
    # both suspension points lie on the y axis through the reference point: a pitch of the structure only turns
    # the frames of the blades clamped to it, whose static loads have no torque about y (e x F_0 is along x)
    assert quad.drives["ground_pitch"] == {"susp_yp.pitch": 1, "susp_ym.pitch": 1}
    h = quad.drive_response(np.array([0.3, 2.0]), "ground_pitch", backend="numpy")
    assert np.all(h == 0)
    assert set(quad.drives["ground_x"]) == {"susp_yp.x", "susp_ym.x"}


def test_statics_balance_every_body(quad):
    """Tensions (e2esus info) against the reference's statics, and every body's force and torque balance."""
    g = 9.81
    tensions = {"w1": 648.240, "w2": 278.555, "w3": 195.342, "w4": 97.119}     # N, the lumped statics
    for name, data in quad.element_data(LIGHT).items():
        if name.startswith("w") and "tension" in data:
            # the reference's wires are massless: compare with light wires
            assert data["tension"] == pytest.approx(tensions[name[:2]], rel=2e-6)
    info = quad.element_data()          # nominal wires: their own weight is part of the balance
    masses = {"top": 22.11, "uim": 22.011, "pum": 39.6, "tm": 39.6}
    partner = {}
    for j in quad.joints:
        partner[j.a], partner[j.b] = j.b, j.a
    for body, mass in masses.items():
        force = np.array([0.0, 0.0, mass * g])           # weight (GRF z down)
        torque = np.zeros(3)
        for name, data in info.items():
            if not (name.startswith("w") and "direction" in data):
                continue
            u, t = np.array(data["direction"]), data["tension"]     # top -> bottom, N
            for end, f_end in (("top", t * u + np.array([0, 0, data["linear_density"] * data["length"] * g])),
                               ("bottom", -t * u)):
                other = partner[(name, end)]
                if other[0] != body:
                    continue
                force += f_end
                torque += np.cross(quad_points(quad, body, other[1]), f_end)
        assert np.max(np.abs(force)) < 1e-9 * mass * g, (body, force)
        assert np.max(np.abs(torque)) < 1e-9 * mass * g, (body, torque)
    # blades: load = the vertical pull of the wires they hold, deflection = load / k
    blades = [name for name in info if name.startswith("blade")]
    assert len(blades) == 6
    for name in blades:
        data = info[name]
        load = 0.0
        for carried in data["carries"]:
            w = info[carried.split(".")[0]]
            load += w["tension"] * w["direction"][2] + w["linear_density"] * w["length"] * g
        assert data["load"] == pytest.approx(load, rel=1e-12)
        assert data["deflection"] == pytest.approx(load / data["stiffness"], rel=1e-12)


def quad_points(quad, body, port):
    """Body-frame position (m) of an attachment point, from the resolved element."""
    el = {e.name: e for e in quad.elements}[body]
    sub = {quad.symbols[k]: v for k, v in quad.parameter_values.items()}
    sub.update({s: v for s, v in zip(quad.assembly.parameters, quad.parameter_vector())})
    return [float(c.xreplace(sub)) for c in el.points[port]]


def test_blade_stiffness_from_the_uncoupled_frequency(quad):
    info = quad.element_data()
    for stage, fc, m in ((1, 2.33, 22.11), (2, 2.48, 22.011), (3, 1.78, 39.6)):
        assert info[f"blade{stage}_yp"]["stiffness"] == pytest.approx(0.5 * (2 * math.pi * fc) ** 2 * m, rel=1e-12)
