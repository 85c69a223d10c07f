"""The compiled mode search against the reference path, and its counts against 30-digit counts.

The compiled search (:mod:`e2esus.analysis.mode_search`) counts on the pivots of the numeric form on the
compiled kernel and resolves the modes next to the wires' poles from an unfolded pencil in double precision.
The reference (``backend="numpy"``) counts eigenvalues of the conditioned joint form with numpy, in 30-digit
arithmetic next to every pole of its entries (the wires' and the bodies' own), and refines the roots there
in 30 digits.  They share no evaluation of ``T`` and no counting method; the tables must agree.
"""

import math
import pathlib
import re

import numpy as np
import pytest

import e2esus
from e2esus.analysis import mode_search
from e2esus.analysis.mode_problem import Problem
from e2esus.analysis.modes import find_modes
from e2esus.backends.route import kernel_available

pytestmark = pytest.mark.skipif(not kernel_available(), reason="no C compiler")

MODELS = pathlib.Path(__file__).resolve().parent.parent / "models"
LEGS = re.search(r'MODEL = """(.*?)"""', (pathlib.Path(__file__).parent / "test_pole_modes.py").read_text(),
                 re.S).group(1)


@pytest.fixture(scope="module")
def legs(tmp_path_factory):
    d = tmp_path_factory.mktemp("legs")
    sym = d / "four_legs.toml"
    sym.write_text(LEGS)
    pert = d / "perturbed.toml"
    pert.write_text(LEGS.replace('position = ["-xl", "-r", 0]', 'position = ["-xl", "-r", 2e-5]', 1)
                    .replace('position = ["xl", "r", 0]', 'position = ["xl", "r", -1.3e-5]', 1))
    return e2esus.load_model(sym), e2esus.load_model(pert)


def _same_tables(a, b, rel=1e-9):
    assert len(a) == len(b), ([m.frequency for m in a], [m.frequency for m in b])
    for x, y in zip(a, b):
        assert x.multiplicity == y.multiplicity, (x.frequency, y.frequency)
        assert x.frequency == pytest.approx(y.frequency, rel=rel)
        assert x.label == y.label, (x.frequency, x.label, y.label)


def test_double_pendulum_3d_to_400_hz():
    m = e2esus.load_model(MODELS / "double_pendulum_3d.toml")
    a = find_modes(m, 0.1, 400.0)
    b = find_modes(m, 0.1, 400.0, backend="numpy")
    _same_tables(a, b)
    # degenerate pendulum and violin pairs: one line each, the same component named by both paths
    assert [x.multiplicity for x in a] == [2, 2, 1, 1, 2, 2, 2, 2]


def test_modes_at_and_next_to_the_poles_of_four_legs(legs):
    sym, pert = legs
    _same_tables(find_modes(sym, 0.1, 1000.0), find_modes(sym, 0.1, 1000.0, backend="numpy"))
    _same_tables(find_modes(pert, 200.0, 300.0), find_modes(pert, 200.0, 300.0, backend="numpy"))


def test_modes_inside_the_pole_window_against_30_digits(legs):
    """Legs 1e6 times lighter than the mirror: the modes that move it sit 9e-9 and 3e-8 above the legs'
    fixed-fixed frequency, inside the window no count may enter.  The unfolded pencil (double precision)
    places them where the reference's 30-digit search does."""
    sym, _ = legs
    rho = 4.4e-7
    f_ff = math.sqrt(10.0 * 9.81 / 4 / rho) / (2 * 0.5)      # a / (2 l), written out
    a = find_modes(sym, f_ff * 0.999, f_ff * 1.001, params={"rho": rho})
    b = find_modes(sym, f_ff * 0.999, f_ff * 1.001, params={"rho": rho}, backend="numpy")
    assert [x.multiplicity for x in a] == [x.multiplicity for x in b] == [5, 2, 1]
    assert [x.method for x in b] == ["pole", "30-digit", "30-digit"]
    assert a[0].frequency == pytest.approx(f_ff, rel=1e-12)
    for x, y in zip(a[1:], b[1:]):
        offset = y.frequency / f_ff - 1
        assert 1e-9 < offset < mode_search.WINDOW
        # the offsets from the pole to 1e-3 of themselves (the frequencies to some 1e-11)
        assert x.frequency / f_ff - 1 == pytest.approx(offset, rel=1e-3)


def test_inertia_counts_agree_with_30_digit_counts(legs):
    """Across the violin quartet: the numeric form's pivot counts and the 30-digit counts of the conditioned
    joint form change by the same amounts (the forms differ by a constant: no body has its own frequency
    in the band), at points as close as the window's edge to the pole."""
    sym, _ = legs
    p_hz = 236.0903139979
    p = 2 * math.pi * p_hz
    fast = Problem(sym, sym.parameter_vector())
    careful = Problem(sym, sym.parameter_vector(), compiled=False)
    careful.pole_list = [p]
    eps = [-1e-3, -1e-5, -3e-6, -mode_search.WINDOW, mode_search.WINDOW, 3e-6, 1e-5, 2.5e-5, 1e-3]
    w = p * (1 + np.array(eps))
    a = fast.numeric_count(w)
    b = np.array([careful._mp_negative(x) for x in w])
    assert len(set((a - b).tolist())) == 1, (a, b)
    # the quartet's eight modes (4 legs x 2 polarisations) across +-1e-3: the count's drop plus the rise at
    # the pole, the rank of the legs' residue, which the unfolded pencil measures (and its five modes at it)
    rank, modes, ok = mode_search._window_modes(fast, p, p)
    assert ok and rank == 8
    assert int(a[0] - a[-1]) + rank == 8
    assert [m for x, m, _, _ in modes if x == p] == [5]


def test_a_rising_count_sends_the_band_to_the_reference(legs, monkeypatch):
    """A count that rises between samples (an uncut pole) is not trusted: the whole band is searched on
    the reference path."""
    sym, _ = legs
    calls = []

    def reference(prob, lo, hi):
        calls.append((lo, hi))
        return []

    prob = Problem(sym, sym.parameter_vector())
    monkeypatch.setattr(prob, "numeric_count", lambda w: np.arange(len(np.atleast_1d(w))))
    out = mode_search.undamped_on_inertia(prob, 2 * math.pi * 1.0, 2 * math.pi * 10.0, 50, reference)
    assert out == [] and calls == [(2 * math.pi * 1.0, 2 * math.pi * 10.0)]


def test_a_worker_searches_with_the_shipped_data_and_no_symbolic_assembly(tmp_path):
    """What a study ships (the model without its assembly, and its ProblemData with the compiled T_n as C
    source): another process finds the same modes at new parameters without building the assembly."""
    import subprocess
    import sys

    import cloudpickle

    from e2esus.analysis.mode_problem import problem_data

    m = e2esus.load_model(MODELS / "double_pendulum_3d.toml")
    params = {"m1": m.parameter_values["m1"] * 1.01}
    here = [(x.frequency, x.multiplicity) for x in find_modes(m, 0.1, 400.0, params=params, shapes=False)]
    blob = tmp_path / "task.pkl"
    blob.write_bytes(cloudpickle.dumps((e2esus.load_model(MODELS / "double_pendulum_3d.toml"), problem_data(m),
                                        params)))
    code = (f"import cloudpickle; from e2esus.analysis.modes import find_modes\n"
            f"m, d, p = cloudpickle.loads(open({str(blob)!r}, 'rb').read())\n"
            f"out = [(x.frequency, x.multiplicity) for x in find_modes(m, 0.1, 400.0, params=p, shapes=False, data=d)]\n"
            f"print(repr(out)); print(m._assembly is None)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    out, untouched = res.stdout.strip().splitlines()
    there = eval(out)
    assert untouched == "True"
    assert [k for _, k in there] == [k for _, k in here]
    # the same compiled kernel and code path: the same numbers to rounding
    assert np.allclose([f for f, _ in there], [f for f, _ in here], rtol=1e-13, atol=0)


OSCILLATOR = re.search(r'OSCILLATOR = """(.*?)"""', (pathlib.Path(__file__).parent / "test_platforms.py").read_text(),
                       re.S).group(1)


@pytest.mark.parametrize("gain", [-50.0, 600.0])
def test_a_loop_that_splits_a_degenerate_mode(tmp_path, gain):
    """A body on a spring with three equal translational modes (k = 800 N/m, m = 2 kg, c = 4 N s/m) and a
    lagged position loop on x alone, K = gain / (1 + s/wp): the loop splits the triple.  The x mode and the
    filter's pole are the roots of (m s^2 + c s + k)(1 + s/wp) - gain, written out here; y and z stay at
    sqrt(k/m) with Q = sqrt(k m)/c = 10."""
    path = tmp_path / "osc.toml"
    path.write_text(OSCILLATOR.format(wp_hz=5.0, gain=gain))
    table = find_modes(e2esus.load_model(str(path)), 0.1, 100.0, shapes=False)
    m, k, c, wp = 2.0, 800.0, 4.0, 2 * np.pi * 5.0
    roots = np.roots(np.polymul([m, c, k], [1 / wp, 1]) - np.array([0, 0, 0, gain]))
    pair = roots[np.argmax(np.abs(roots.imag))]
    real = roots[np.argmin(np.abs(roots.imag))].real
    by_f = {round(x.frequency, 6): x for x in table}
    x_mode = by_f[round(abs(pair) / (2 * np.pi), 6)]
    assert x_mode.multiplicity == 1
    assert x_mode.q == pytest.approx(abs(pair) / (-2 * pair.real), rel=1e-9)
    assert by_f[round(abs(real) / (2 * np.pi), 6)].q == pytest.approx(0.5, rel=1e-9)
    yz = by_f[round(math.sqrt(k / m) / (2 * np.pi), 6)]
    assert yz.multiplicity == 2 and yz.q == pytest.approx(math.sqrt(k * m) / c, rel=1e-9)


@pytest.mark.parametrize("name, lo, hi", [("hlts_triple", 330.0, 340.0), ("mirror_two_loops", 985.0, 995.0)])
def test_near_degenerate_groups_get_one_label_on_both_paths(name, lo, hi):
    """Lines closer than LABEL_CLUSTER are one group of identical wires split by rounding: each line of the group
    gets the group's label, whatever basis either path's null vectors happen to take.

    Before: HLTS's w3 line 2.7e-9 above its x4 line was "violin 1 of w3_xm_yp (y')" on the reference path and
    "violin 1, collective: w3_xm_ym, w3_xp_ym" on the compiled one; the two loops' violin-4 lines named three
    loops on one path and four on the other.
    """
    from e2esus.analysis.modes import LABEL_CLUSTER

    a = find_modes(e2esus.load_model(name), lo, hi)
    b = find_modes(e2esus.load_model(name), lo, hi, backend="numpy")
    _same_tables(a, b)
    groups = [[0]]
    for k in range(1, len(a)):
        if abs(a[k].s - a[k - 1].s) <= LABEL_CLUSTER * abs(a[k].s):
            groups[-1].append(k)
        else:
            groups.append([k])
    groups = [g for g in groups if len(g) > 1]
    assert groups, [m.frequency for m in a]
    for g in groups:
        assert len({a[k].label for k in g}) == 1, [a[k].label for k in g]
        assert all(abs(a[k].s - a[g[0]].s) <= len(g) * LABEL_CLUSTER * abs(a[k].s) for k in g)
    # identical wires related by the model's symmetry: every wire of the group is named
    assert all(a[k].label.count(",") >= 3 for g in groups for k in g), [m.label for m in a]
