"""Bad input: one line naming file, key and value; exit status 2; no traceback; nothing half-written."""

import subprocess
import sys
import textwrap

import pytest

import e2esus
from e2esus.errors import ChannelError, ModelError, ParameterError

GOOD = textwrap.dedent("""
    [model]
    name = "p"
    connect = [["wire1.top", "top"], ["wire1.bottom", "mass1"]]

    [parameters]
    mass = 10.0
    length = 1.0
    g = 9.81

    [[elements]]
    name = "top"
    type = "displacement"

    [[elements]]
    name = "wire1"
    type = "wire"
    length = "length"
    radius = 1e-3
    density = 8e3

    [[elements]]
    name = "mass1"
    type = "mass"
    mass = "mass"
    force = "force1"
""")


def write(tmp_path, text, name="m.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_good_model_loads(tmp_path):
    m = e2esus.load_model(write(tmp_path, GOOD))
    assert m.inputs == ["top.x", "force1.x"]


CASES = [
    # (description, transform of GOOD, expected substrings in the message)
    ("broken toml", lambda t: t.replace('name = "p"', 'name = "p'), ["toml", "invalid TOML"]),
    ("empty model", lambda t: "[parameters]\nx = 1.0\n", ["elements"]),
    ("unknown type", lambda t: t.replace('type = "displacement"', 'type = "sprng"'), ["elements.top.type", "sprng"]),
    ("unknown key", lambda t: t.replace('radius = 1e-3', 'radius = 1e-3\nlenght = 2'), ["elements.wire1.lenght"]),
    ("missing parameter", lambda t: t.replace('length = "length"', 'length = "len"'), ["elements.wire1.length", "'len'"]),
    ("non-numeric parameter", lambda t: t.replace("mass = 10.0", 'mass = "ten"'), ["parameters.mass", "'ten'"]),
    ("negative mass", lambda t: t.replace("mass = 10.0", "mass = -10.0"), ["parameters.mass", "-10"]),
    ("zero length", lambda t: t.replace("length = 1.0", "length = 0.0"), ["parameters.length", "> 0"]),
    ("zero radius", lambda t: t.replace("radius = 1e-3", "radius = 0.0"), ["elements.wire1.radius", "> 0"]),
    ("negative density", lambda t: t.replace("density = 8e3", "density = -8e3"), ["elements.wire1.density"]),
    ("unconnected port", lambda t: t.replace('["wire1.bottom", "mass1"]', '').replace(', ]', ']'),
     ["elements.wire1.bottom", "not connected"]),
    ("unknown port", lambda t: t.replace('"wire1.bottom"', '"wire1.middle"'), ["model.connect", "middle"]),
    ("unknown element in joint", lambda t: t.replace('"mass1"]', '"mass7"]'), ["model.connect", "mass7"]),
    ("unknown output", lambda t: t.replace('name = "p"', 'name = "p"\noutputs = ["mass9.x"]'), ["outputs", "mass9.x"]),
]


@pytest.mark.parametrize("desc, change, expected", CASES, ids=[c[0] for c in CASES])
def test_library_error(tmp_path, desc, change, expected):
    path = write(tmp_path, change(GOOD))
    with pytest.raises(ModelError) as exc:
        e2esus.load_model(path)
    msg = str(exc.value)
    assert msg.startswith(path + ": ")
    assert "\n" not in msg
    for sub in expected:
        assert sub in msg


def test_missing_file():
    with pytest.raises(ModelError, match="no such file"):
        e2esus.load_model("does/not/exist.toml")


def test_unknown_override_and_bad_value(tmp_path):
    path = write(tmp_path, GOOD)
    with pytest.raises(ParameterError, match="parameters.nope"):
        e2esus.load_model(path, params={"nope": 1})
    with pytest.raises(ParameterError, match="parameters.mass.*> 0"):
        e2esus.load_model(path, params={"mass": 0})


def test_unknown_channel(tmp_path):
    m = e2esus.load_model(write(tmp_path, GOOD))
    with pytest.raises(ChannelError, match="mass2.x"):
        m.frequency_response([1.0], outputs=["mass2.x"], backend="numpy")
    with pytest.raises(ChannelError, match="force9.x"):
        m.transfer_function("mass1.x", "force9.x")


def run_cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "e2esus.cli", *args], cwd=cwd, capture_output=True, text=True)


@pytest.mark.parametrize("desc, change, expected", CASES[:6], ids=[c[0] for c in CASES[:6]])
def test_cli_exit_2_one_line(tmp_path, desc, change, expected):
    path = write(tmp_path, change(GOOD))
    out = tmp_path / "out"
    r = run_cli(["sweep", path, "--out", str(out), "--backend", "numpy"], cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert path in lines[0]
    assert not out.exists() or not any(out.iterdir())


def test_cli_bad_set(tmp_path):
    path = write(tmp_path, GOOD)
    for bad, key in (["mass=abc", "mass"], ["mass=-1", "parameters.mass"], ["nosuch=1", "parameters.nosuch"]):
        r = run_cli(["info", path, "--set", bad], cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        assert key in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_cli_unknown_channel(tmp_path):
    path = write(tmp_path, GOOD)
    r = run_cli(["tf", path, "--output", "mass1.y", "--input", "top.x"], cwd=tmp_path)
    assert r.returncode == 2 and "mass1.y" in r.stderr and "Traceback" not in r.stderr
