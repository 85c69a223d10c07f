"""Plot objects: lines, labels, the signed view's sign changes; a figures smoke test."""

import numpy as np
import pytest

import e2esus
from e2esus.plot import bode_plot, error_plot, signed_plot, structure_plot


@pytest.fixture(scope="module")
def undamped():
    m = e2esus.load_model("models/double_pendulum.toml", params={"gamma_over_rho": 0.0})
    return m, m.sweep(np.geomspace(0.1, 400, 3000), backend="numpy")


def test_signed_view_segments_follow_the_sign_of_re_h(undamped):
    _, r = undamped
    p = signed_plot(r, pairs=[("mass1.x", "top.x")], phase=True)
    h = r["mass1.x", "top.x"].real
    pos, neg = p.lines[("mass1.x", "top.x")]
    ypos, yneg = np.asarray(pos.get_ydata(), float), np.asarray(neg.get_ydata(), float)
    assert np.array_equal(np.isfinite(ypos), h > 0)
    assert np.array_equal(np.isfinite(yneg), h < 0)
    assert np.allclose(ypos[h > 0], np.abs(h[h > 0])) and np.allclose(yneg[h < 0], np.abs(h[h < 0]))
    flips = np.nonzero(np.diff(np.sign(h)) != 0)[0]
    assert len(p.sign_changes[("mass1.x", "top.x")]) == len(flips) > 4   # 2 poles, a zero, violin pairs
    assert neg.get_color() == "#00b5e2"
    assert p.axes[0].get_ylabel() == "|H| [m/m]" and p.axes[0].get_yscale() == "log"
    assert p.axes[1].get_xlabel() == "frequency [Hz]"


def test_bode_units_and_user_axes(undamped):
    import matplotlib.pyplot as plt

    m, _ = undamped
    r = m.sweep(np.geomspace(0.1, 10, 50), inputs=["force2.x"], backend="numpy")
    fig, ax = plt.subplots(2, 1)
    p = bode_plot(r, ax=ax)
    assert p.axes == tuple(ax) and p.figure is fig
    assert p.axes[0].get_ylabel() == "magnitude [m/N]" and p.axes[1].get_ylabel() == "phase [deg]"
    assert len(p.lines) == 2 and p.axes[0].get_xscale() == "log"
    plt.close(fig)


def test_error_view_is_im_over_re():
    m = e2esus.load_model("models/double_pendulum.toml", params={"gamma_over_rho": 1.0})
    r = m.sweep(np.geomspace(0.1, 10, 40), backend="numpy")
    p = error_plot(r, pairs=[("mass2.x", "top.x")])
    h = r["mass2.x", "top.x"]
    assert np.allclose(p.lines[("mass2.x", "top.x")].get_ydata(), np.abs(h.imag / h.real))
    assert p.axes[0].get_ylabel() == "|Im H / Re H|"


def test_structure_of_t_matches_the_assembly():
    m = e2esus.load_model("models/cella_chain.toml")
    asm = m.assembly
    p = structure_plot(asm)
    ref = np.array([[asm.T[i, k] != 0 for k in range(asm.T.cols)] for i in range(asm.T.rows)])
    assert np.array_equal(p.mask, ref)
    assert p.mask.shape == (19, 19) or p.mask.shape == (18, 18)
    labels = [t.get_text() for t in p.axes[0].get_yticklabels()]
    assert labels[1] == "wire1.bottom | mass1.p"
    assert p.owners[(1, 2)] == ["mass1"]           # two joints on mass1 couple through the mass
    q = structure_plot(np.eye(3))
    assert q.mask.sum() == 3


def test_figures_smoke(tmp_path):
    from e2esus.cli import main

    assert main(["figures", "--out", str(tmp_path), "--only", "4", "--only", "19", "--backend", "numpy",
                 "--quiet"]) == 0
    assert (tmp_path / "fig04.png").stat().st_size > 10000 and (tmp_path / "fig19.png").exists()
    page = (tmp_path / "index.html").read_text()
    assert "fig04.png" in page and "first violin mode" in page
    assert main(["figures", "--out", str(tmp_path), "--only", "5", "--quiet"]) == 2
