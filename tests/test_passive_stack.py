"""The shipped passive isolation stack (models/passive_stack.toml) against its design and springref's lumped model."""

import math
import subprocess
import sys

import numpy as np
import pytest

import springref as sr
from e2esus import load_model

N = 4                        # stages
TWO_PI = 2 * np.pi
# the design of the file's comments, written here again: plate side, thickness, density; pads
A, T, RHO, HP, B, EPS, EC, SHEAR, PHI, G = 0.9, 0.1, 7900.0, 0.025, 0.35, 0.1, 8.0e6, 0.25, 0.1, 9.81
MASS = RHO * A * A * T


@pytest.fixture(scope="module")
def stack():
    return load_model("passive_stack")


def design():
    """springref's bodies and springs of the stack (GRF z down; the floor at z = 0)."""
    inertia = np.diag([MASS * (A * A + T * T) / 12] * 2 + [MASS * A * A / 6])
    bodies = [dict(mass=MASS, inertia=inertia, com=np.array([0, 0, -(j * HP + (j - 1) * T + T / 2)]))
              for j in range(1, N + 1)]
    springs = []
    for j in range(1, N + 1):
        kv = (N - j + 1) * MASS * G / (4 * EPS * HP)       # a pad of layer j carries (N - j + 1) stages / 4
        kh = SHEAR * kv
        d2 = 4 * kv * HP / (EC * math.pi)                    # pad diameter squared
        K6 = sr.spring_K6((kh, kh, kv), (kv * d2 / 16, kv * d2 / 16, kh * d2 / 8))
        z = -((j - 1) * (HP + T) + HP / 2)
        for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            springs.append(dict(point=(sx * B, sy * B, z), a=j - 1, b=j, K6=K6))
    return bodies, springs


def test_modes_match_the_lumped_reference(stack):
    bodies, springs = design()
    want, _ = sr.modes(bodies, springs)
    got = np.sort(stack.modes(0.5 * want[0], 1.5 * want[-1], params={"phi": 0.0}, shapes=False).frequencies)
    assert got.size == 6 * N
    assert np.allclose(got, want, rtol=1e-8, atol=0)


def test_one_loss_angle_everywhere_gives_every_mode_the_same_q(stack):
    """K -> K (1 + i phi) for every spring: s^2 = -w0^2 (1 + i phi), so |s| = w0 r^(1/2), Q = sqrt(r / (2 (r - 1)))."""
    want, _ = sr.modes(*design())
    modes = stack.modes(0.5 * want[0], 1.5 * want[-1], shapes=False)
    r = math.sqrt(1 + PHI * PHI)
    assert np.allclose(np.sort(modes.frequencies), want * math.sqrt(r), rtol=1e-8, atol=0)
    assert all(m.q == pytest.approx(math.sqrt(r / (2 * (r - 1))), rel=1e-8) for m in modes)


def test_transmissibility_matches_the_lumped_reference(stack):
    bodies, springs = design()
    for s in springs:
        s["K6"] = s["K6"] * (1 + 1j * PHI)
    f = np.geomspace(0.5, 200, 25)
    drives = ["ground_x", "ground_y", "ground_z", "ground_roll", "ground_pitch", "ground_yaw"]
    H = stack.drive_response(f, drives, backend="numpy")
    ref = sr.transmissibility(f, bodies, springs)
    for j in range(N):
        for rows in (slice(6 * j, 6 * j + 3), slice(6 * j + 3, 6 * j + 6)):
            for cols in (slice(0, 3), slice(3, 6)):
                scale = np.max(np.abs(ref[:, rows, cols]), axis=(1, 2))
                err = np.max(np.abs(H[:, rows, cols] - ref[:, rows, cols]), axis=(1, 2))
                assert np.all(err <= 1e-8 * scale)


def test_transmissibility_falls_as_f_to_the_minus_2n_above_the_modes(stack):
    f = np.array([3e3, 1e4])
    drives = ["ground_x", "ground_y", "ground_z", "ground_roll", "ground_pitch", "ground_yaw"]
    outs = [f"stage{N}.{d}" for d in ("x", "y", "z", "roll", "pitch", "yaw")]
    H = stack.drive_response(f, drives, outputs=outs, backend="numpy")
    slope = np.log(np.abs(np.diagonal(H[1], 0, 0, 1) / np.diagonal(H[0], 0, 0, 1))) / np.log(f[1] / f[0])
    # the corrections are (f_mode / f)^2 ~ (41 Hz / 3 kHz)^2: 2e-4 of the slope's 8
    assert np.all(np.abs(slope + 2 * N) < 2e-3), slope
    # vertical: every stage is a mass on its layer's springs, H -> prod_j K_j / (m (-w^2)), K_j = 4 k_v,j (1 + i phi)
    w = TWO_PI * f[1]
    asym = np.prod([4 * (N - j + 1) * MASS * G / (4 * EPS * HP) * (1 + 1j * PHI) / (-MASS * w * w)
                    for j in range(1, N + 1)])
    assert abs(H[1, 2, 2] / asym - 1) < 3e-5       # measured 1.6e-5 at 10 kHz: (f_mode / f)^2 terms


def test_cli_info_modes_sweep(tmp_path):
    def run(*args):
        return subprocess.run([sys.executable, "-m", "e2esus.cli", *args], cwd=tmp_path, capture_output=True,
                              text=True, timeout=600)

    r = run("info", "passive_stack")
    assert r.returncode == 0 and "spring6" not in r.stderr and "pad44" in r.stdout and "kind=six-axis" in r.stdout
    r = run("modes", "passive_stack", "--fmin", "25", "--fmax", "35")     # (the whole band: the tests above)
    assert r.returncode == 0 and "resonance(s)" in r.stdout and "vertical/z (stage1)" in r.stdout
    r = run("sweep", "passive_stack", "--fmin", "1", "--fmax", "100", "--points", "50", "--drive", "ground_z",
            "--output", "stage4.z", "--out", str(tmp_path / "out"), "--quiet")
    assert r.returncode == 0, r.stderr[-400:]
    assert any((tmp_path / "out").iterdir())
