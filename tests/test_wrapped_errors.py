"""Bad model files and plugins that used to escape as foreign exceptions: each is one line naming the
file, key and value, exit status 2 on the command line, an e2esus.errors exception in the API."""

import re
from pathlib import Path

import numpy as np
import pytest

from e2esus.cli import main
from e2esus.elements import import_plugin
from e2esus.errors import ModelError, PluginError
from e2esus.modelfile import MAX_TOML_DEPTH, load_model

ROOT = Path(__file__).resolve().parents[1]
DAMPED = (ROOT / "models" / "double_pendulum_damped.toml").read_text()


def _cases():
    return {
        "drive channel with loops": (DAMPED + '\n[drives]\nbad = { "nope.x" = 1 }\n', "drives.bad.nope.x"),
        "loop name a list": (re.sub(r'name = "damp"', 'name = ["a", "b"]', DAMPED, count=1), "loops[0].name"),
        "norm_hz text": (re.sub(r"norm_hz = [0-9.]+", 'norm_hz = "abc"', DAMPED, count=1), "norm_hz"),
        "deep nesting": ("x = " + "[" * 3000 + "]" * 3000 + "\n" + DAMPED, "toml"),
    }


@pytest.mark.parametrize("case", list(_cases()))
def test_bad_model_files_are_one_line_errors(case, tmp_path, capsys):
    text, key = _cases()[case]
    assert ("norm_hz" not in key) or ("norm_hz" in DAMPED)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as err:
        load_model(str(path)).assembly
    assert key in str(err.value) and "bad.toml" in str(err.value)
    assert main(["info", str(path)]) == 2
    msg = capsys.readouterr().err.strip()
    assert "\n" not in msg and key in msg and "Traceback" not in msg


def test_nesting_at_the_limit_is_read():
    from e2esus.modelfile import _depth_ok as depth_ok   # noqa: PLC2701 (the reader's own check)

    at = "x = " + "[" * MAX_TOML_DEPTH + "1" + "]" * MAX_TOML_DEPTH
    assert depth_ok(at) and not depth_ok("x = [" + at[4:] + "]")
    # brackets in strings and comments do not count
    assert depth_ok('s = "' + "[" * 100 + '"  # ' + "{" * 100)


def test_devices_are_refused_without_reading(capsys):
    assert main(["info", "/dev/zero"]) == 2
    assert "not a regular file" in capsys.readouterr().err


def test_a_plugin_that_raises_is_reported_as_its_failure(tmp_path, capsys):
    plugin = tmp_path / "plug.py"
    plugin.write_text('raise RuntimeError("boom in plugin")\n')
    with pytest.raises(PluginError, match="plugin .*plug.py raised RuntimeError: boom in plugin"):
        import_plugin(str(plugin))
    assert main(["info", "--plugin", str(plugin), "double_pendulum"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "raised RuntimeError: boom in plugin" in err


def test_a_band_with_millions_of_violin_modes_is_refused_before_the_search(capsys):
    """A unit slip (a 1000 km wire) used to run the mode finder for hours and allocate terabytes."""
    import time

    from e2esus.errors import PlausibilityWarning

    # the slip is flagged when the model is loaded, and refused when modes are sought
    with pytest.warns(PlausibilityWarning, match=r"elements\.wire1\.length: .*1e\+06 m is outside"):
        model = load_model("double_pendulum", params={"l1": 1e6})
    t0 = time.perf_counter()
    with pytest.raises(ModelError, match=r"about [0-9,]+ modes .*wire1: [0-9,]+.*--fmax.*--max-modes"):
        model.modes(0.1, 1000.0)
    assert time.perf_counter() - t0 < 30
    # the count is the wire's string frequencies f_n = n c / (2 l): about 2 l f_max / c, millions here
    msg = str(pytest.raises(ModelError, model.modes, 0.1, 1000.0).value)
    count = int(re.search(r"wire1: ([0-9,]+)", msg).group(1).replace(",", ""))
    assert count > 10**6
    assert main(["modes", "double_pendulum", "--set", "l1=1e6", "--quiet"]) == 2
    assert "--max-modes" in capsys.readouterr().err
    # the shipped model is far below the limit, and a tight limit refuses it by name
    assert len(load_model("double_pendulum").modes(0.1, 100.0)) > 0
    with pytest.raises(ModelError, match="max_modes = 1:"):
        load_model("aligo_quad").modes(0.1, 1000.0, max_modes=1)


@pytest.mark.parametrize("value, why", [
    ("10**10**10", "power tower"), ("9**(9**9)", "power tower"), ("2**100000", "power beyond"),
    ("1" + "0" * 500, "digits"),
])
def test_expressions_that_would_not_finish_are_refused_by_key(value, why, tmp_path):
    text = (ROOT / "models" / "double_pendulum.toml").read_text().replace('length = "l1"', f'length = "{value}"', 1)
    path = tmp_path / "slow.toml"
    path.write_text(text)
    with pytest.raises(ModelError, match=why) as err:
        load_model(str(path))
    assert "elements.wire1.length" in str(err.value)


def test_large_but_finite_expressions_still_read(tmp_path):
    text = (ROOT / "models" / "double_pendulum.toml").read_text().replace('length = "l1"', 'length = "(10**10)**-10 * 1e100 * l1"', 1)
    path = tmp_path / "ok.toml"
    path.write_text(text)
    model = load_model(str(path))
    assert model.modes(0.1, 2.0)[0].frequency > 0


def test_a_sweep_of_absurd_values_still_draws(tmp_path, capsys):
    """Responses from 1e-316 to 1e277 (a wire density of 1e300) used to overflow matplotlib's log ticks."""
    text = (ROOT / "models" / "cella_chain.toml").read_text()
    text = re.sub(r"^wire_density = .*$", "wire_density = 1e300", text, count=1, flags=re.M)
    path = tmp_path / "dense.toml"
    path.write_text(text)
    out = tmp_path / "out"
    rc = main(["sweep", str(path), "--out", str(out), "--points", "60", "--quiet"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    # the density is implausible, and the mode finder refuses the band: one warning line each
    assert "wire_density" in err or "density" in err
    assert all(line.startswith("e2esus: ") for line in err.strip().splitlines())
    # measured: the compiled backend's response is finite (Smith's reciprocals where needed) and is drawn;
    # a backend whose response overflows to NaN says so in one line instead
    if rc == 0:
        assert any(p.suffix == ".png" for p in out.iterdir())
    else:
        assert rc == 2 and "not finite" in err


def test_noise_of_a_model_without_loss_says_so(tmp_path, capsys):
    """Zero loss at the given values: an error that says so, not a plot of zeros."""
    model = load_model("double_pendulum")
    assert np.all(model.thermal_noise([1.0, 10.0], "mass2.x", backend="numpy").total > 0)
    with pytest.raises(ModelError, match="no loss at these parameter values"):
        model.thermal_noise([1.0, 10.0], "mass2.x", backend="numpy", params={"gamma_over_rho": 0.0})
    rc = main(["noise", "double_pendulum", "--output", "mass2.x", "--out", str(tmp_path), "--set",
               "gamma_over_rho=0", "--backend", "numpy", "--quiet"])
    assert rc == 2 and "no loss" in capsys.readouterr().err


def test_implausible_values_warn_once_and_strict_refuses(capsys):
    from e2esus.errors import PlausibilityWarning
    from e2esus.modelfile import shipped_models

    with pytest.warns(PlausibilityWarning, match=r"elements\.mass1\.mass: .*1e\+300 kg is outside the plausible range"):
        load_model("double_pendulum", params={"m1": 1e300})
    with pytest.raises(ModelError, match="elements.wire1.length"):
        load_model("double_pendulum", params={"l1": 1000.0}, strict=True)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        for name in shipped_models():       # every shipped model is plausible as shipped
            load_model(name)
    assert main(["info", "double_pendulum", "--set", "l1=5e-324", "--strict"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "elements.wire1.length" in err and "e-324 m" in err
    assert main(["info", "double_pendulum", "--set", "l1=1000"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("e2esus: warning:") and "1000 m" in err[0]


def test_fuzz_findings_are_one_line_errors(tmp_path, capsys):
    """What benchmarks/fuzz_cli.py found: a 6000-character expression, an 'extends' name too long for the
    file system, and a wire radius of 1e-300 under the mode finder."""
    base = (ROOT / "models" / "simple_pendulum.toml").read_text()
    long = tmp_path / "long.toml"
    long.write_text(re.sub(r'^(\s*length = ).*$', r'\g<1>"' + "+".join(["1"] * 3000) + '"', base, count=1,
                           flags=re.M))
    ext = tmp_path / "ext.toml"
    ext.write_text(DAMPED.replace('extends = "double_pendulum"', 'extends = "' + "x" * 400 + '"'))
    for path, key in ((long, "length"), (ext, "model.extends")):
        assert main(["info", str(path)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and key in err and "Traceback" not in err
    tiny = (ROOT / "models" / "triple_pendulum.toml").read_text()
    tiny = re.sub(r"^radius = .*$", "radius = 1e-300", tiny, flags=re.M)
    path = tmp_path / "tiny.toml"
    path.write_text(tiny)
    rc = main(["modes", str(path), "--fmax", "100", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc in (0, 2) and all(line.startswith("e2esus: ") for line in err)


@pytest.mark.parametrize("argv", [["loops", "double_pendulum_damped"], ["noise", "double_pendulum", "--output", "mass2.x"],
                                  ["report", "double_pendulum"]])
def test_point_counts_beyond_memory_are_refused_before_the_work(argv, tmp_path, capsys):
    """``--points`` of loops, noise and report is checked against the memory budget, as for sweep."""
    from e2esus.cli import main

    status = main(argv + ["--points", "100000000000", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "--points" in err[0] and "memory" in err[0], err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
