"""Element registry: a user's element type is one file (the README's example), and resolution never mutates."""

import math
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import e2esus
from e2esus.elements import DisplacementSource, PointMass, RigidBody, Wire, Wire3D, element_types
from e2esus.errors import ModelError

ROOT = Path(__file__).resolve().parents[1]

MODEL = textwrap.dedent("""
    [model]
    name = "spring_mass"
    connect = [["spring1.a", "ground"], ["spring1.b", "bob"]]

    [parameters]
    k = 250.0
    m_end = 0.05
    M = 2.0
    g = 9.81

    [[elements]]
    name = "ground"
    type = "displacement"

    [[elements]]
    name = "spring1"
    type = "spring"
    stiffness = "k"
    end_mass = "m_end"

    [[elements]]
    name = "bob"
    type = "mass"
    mass = "M"
    force = "push"
""")


def readme_example():
    """The code of the registered-element example, exactly as printed.

    It is in the README and on the documentation's "Writing your own element"
    page (``docs/extending.md``); where both have it, they must agree.
    """
    found = {}
    for page in ("README.md", "docs/extending.md"):
        path = ROOT / page
        if path.is_file():
            m = re.search(r"<!-- example: spring element -->\s*```python\n(.*?)```", path.read_text(), re.S)
            if m:
                found[page] = m.group(1)
    assert found, "README.md and docs/extending.md lost the spring example"
    assert len(set(found.values())) == 1, f"the spring examples of {' and '.join(found)} differ"
    return next(iter(found.values()))


@pytest.fixture(scope="module")
def plugin(tmp_path_factory):
    from e2esus.elements.base import _REGISTRY

    before = dict(_REGISTRY)
    d = tmp_path_factory.mktemp("plugin")
    (d / "spring.py").write_text(readme_example())
    (d / "spring_mass.toml").write_text(MODEL)
    e2esus.elements.import_plugin(str(d / "spring.py"))
    yield d
    # the registry as it was: the example's type must not leak into the modules tested after this one
    _REGISTRY.clear()
    _REGISTRY.update(before)


def closed_form(f, k, m_end, M):
    """Ground -> spring -> mass: (M + m_end) s^2 x = k (x_g - x) + F, written separately."""
    s = 2j * np.pi * np.asarray(f)
    den = k + (M + m_end) * s**2
    return k / den, 1.0 / den        # m/m from ground, m/N from the force


def test_registered_type_is_known(plugin):
    cls = element_types()["spring"]
    assert [k.name for k in cls.table_keys()] == ["stiffness", "end_mass"]
    assert cls.table_keys()[0].unit == "N/m"


@pytest.mark.parametrize("backend", ["numpy", pytest.param("compiled", marks=pytest.mark.compiler)])
def test_registered_element_sweeps(plugin, backend):
    model = e2esus.load_model(plugin / "spring_mass.toml")
    f = np.geomspace(0.1, 100.0, 300)
    H = model.frequency_response(f, outputs=["bob.x"], inputs=["ground.x", "push.x"], backend=backend)
    hg, hf = closed_form(f, 250.0, 0.05, 2.0)
    # relative error allowed: the condition number of k - (M + m) w^2 near the resonance times 1e-11 (the
    # joint-form stamp of a light spring keeps its end-to-end difference to ~1e-12 at low frequency:
    # measured 2.6e-12 compiled, 1.0e-12 numpy)
    w2 = (2 * np.pi * f) ** 2
    cond = (250.0 + 2.05 * w2) / np.abs(250.0 - 2.05 * w2)
    assert np.all(np.abs(H[:, 0, 0] - hg) / np.abs(hg) < 1e-11 * cond)
    assert np.all(np.abs(H[:, 0, 1] - hf) / np.abs(hf) < 1e-11 * cond)


def test_registered_element_info_and_modes(plugin):
    model = e2esus.load_model(plugin / "spring_mass.toml")
    assert model.element_data()["spring1"] == {"stiffness": 250.0, "end_mass": 0.05}
    modes = model.modes(0.1, 100.0)
    # one resonance of the mass on the spring (the spring's own free-free mode is above the band)
    assert len(modes) == 1
    assert modes[0].frequency == pytest.approx(math.sqrt(250.0 / 2.05) / (2 * math.pi), rel=1e-10)
    assert modes[0].element == "bob"


def test_registered_element_bad_value(plugin, tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(MODEL.replace('stiffness = "k"', "stiffness = -3.0"))
    with pytest.raises(ModelError, match=r"elements\.spring1\.stiffness.*> 0"):
        e2esus.load_model(p)
    p.write_text(MODEL.replace('end_mass = "m_end"', 'end_mass = "m_end"\nstifness = 3'))
    with pytest.raises(ModelError, match=r"elements\.spring1\.stifness: unknown key for a spring"):
        e2esus.load_model(p)


def test_registered_element_on_the_command_line(plugin, tmp_path):
    env = dict(os.environ)
    run = [sys.executable, "-m", "e2esus.cli"]
    info = subprocess.run([*run, "info", str(plugin / "spring_mass.toml"), "--plugin", str(plugin / "spring.py")],
                          capture_output=True, text=True, env=env)
    assert info.returncode == 0, info.stderr
    assert "spring1: stiffness=250, end_mass=0.05" in info.stdout
    modes = subprocess.run([*run, "modes", str(plugin / "spring_mass.toml"), "--plugin", str(plugin / "spring.py"),
                            "--fmax", "100", "--quiet", "--json"], capture_output=True, text=True, env=env)
    assert modes.returncode == 0, modes.stderr
    assert f"{math.sqrt(250.0 / 2.05) / (2 * math.pi):.6f}"[:7] in modes.stdout
    without = subprocess.run([*run, "info", str(plugin / "spring_mass.toml")], capture_output=True, text=True, env=env)
    assert without.returncode == 2
    assert "unknown element type 'spring'" in without.stderr
    assert "Traceback" not in without.stderr


# -- resolution never mutates the user's elements ---------------------------------------------
def test_one_element_list_two_models():
    g, m, l = (sp.Symbol(n, positive=True) for n in ("g", "m", "l"))
    w = Wire("w", l, 1e-3)
    els = [DisplacementSource("top"), w, PointMass("bob", m)]
    joints = [("w.top", "top"), ("w.bottom", "bob")]
    a = e2esus.Model(els, joints, {"g": 9.81, "m": 1.0, "l": 1.0}, symbols={"g": g, "m": m, "l": l})
    # a second model from the same list with other parameter Symbols and values
    g2, m2, l2 = (sp.Symbol(n, positive=True) for n in ("g", "m", "l"))
    b = e2esus.Model(els, joints, {"g": 1.62, "m": 3.0, "l": 1.0}, symbols={"g": g2, "m": m2, "l": l2})
    assert w.tension is None                       # the user's wire is untouched
    assert a.elements[1] is not w and b.elements[1] is not w
    for model, gv, mv in ((a, 9.81, 1.0), (b, 1.62, 3.0)):
        # pendulum with a light wire: omega^2 = (g/l)(1 - rho l/(3 m)) to first order in the wire mass
        (mode,) = model.modes(0.05, 2.0)
        w2 = gv * (1 - 1e-3 / (3 * mv))
        assert mode.frequency == pytest.approx(math.sqrt(w2) / (2 * math.pi), rel=1e-6)


def test_one_3d_element_list_two_models():
    wires = [Wire3D(f"w{k}", 1e-3, 1e4) for k in range(2)]
    body = RigidBody("b", 2.0, (0.01, 0.02, 0.03), (0, 0, 0.5), {"p0": (0.1, 0, -0.05), "p1": (-0.1, 0, -0.05)})
    tops = [DisplacementSource(f"t{k}", dofs=("x", "y", "z"), position=(0.1 * (1 - 2 * k), 0, 0)) for k in range(2)]
    els = [*tops, *wires, body]
    joints = [("w0.top", "t0"), ("w1.top", "t1"), ("w0.bottom", "b.p0"), ("w1.bottom", "b.p1")]
    a = e2esus.Model(els, joints, {"g": 9.81})
    b = e2esus.Model(els, joints, {"g": 3.0})
    assert all(w.length is None and w.tension is None for w in wires)
    assert body.restoring_symbols is None and all(f == sp.zeros(3, 1) for f in body.equilibrium_forces.values())
    ta = a.element_data()["w0"]["tension"]
    tb = b.element_data()["w0"]["tension"]
    # two vertical wires symmetric about the CM: each carries half the body's weight at its bottom end
    assert ta == pytest.approx(2.0 * 9.81 / 2, rel=1e-12) and tb == pytest.approx(2.0 * 3.0 / 2, rel=1e-12)


def test_core_never_branches_on_element_type():
    """model, modelfile, statics, assembly and the mode finder ask elements, never test their type."""
    import ast

    import e2esus.elements as E

    classes = {n for n in dir(E) if isinstance(getattr(E, n), type) and issubclass(getattr(E, n), E.Element)}
    pkg = ROOT / "e2esus"
    for rel in ("model.py", "modelfile.py", "statics.py", "assembly.py", "analysis/modes.py",
                "analysis/mode_undamped.py", "analysis/mode_damped.py", "analysis/mode_closed_bands.py",
                "analysis/mode_closed_loop.py"):
        tree = ast.parse((pkg / rel).read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = {a.name.split(".")[-1] for a in node.names}
                assert not (names & classes), f"{rel}:{node.lineno} imports element class(es) {names & classes}"
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") in ("isinstance", "hasattr", "type"):
                text = ast.unparse(node)
                assert not any(c in text for c in classes), f"{rel}:{node.lineno} tests an element type: {text}"
                assert not text.startswith("hasattr(el"), f"{rel}:{node.lineno} duck-types an element: {text}"
            if isinstance(node, ast.Compare) and isinstance(node.left, ast.Attribute) and node.left.attr == "kind":
                raise AssertionError(f"{rel}:{node.lineno} compares an element's kind: {ast.unparse(node)}")
