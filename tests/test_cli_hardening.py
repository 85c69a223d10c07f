"""The command line never writes where it was not asked to and never crashes (defects found by fuzzing).

Every bad option gives exit status 2 and one line on stderr (at most 300
characters, no traceback, no RuntimeWarning) naming the option and its
value, before any work: no output directory created, no file written
anywhere else, no partial set of files left.
"""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from e2esus.cli import common, main
from e2esus.errors import ModelError, NumericalError
from e2esus.response import FrequencyResponse


def run_cli(argv, capsys):
    """Run ``e2esus ARGV`` in-process: (exit status, stdout, stderr); RuntimeWarnings are failures."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            status = main([str(a) for a in argv])
        except SystemExit as exc:      # argparse
            status = exc.code
    cap = capsys.readouterr()
    runtime = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not runtime, [str(w.message) for w in runtime]
    return status, cap.out, cap.err


def assert_one_line(err, *words):
    """``err`` is one error line of at most 300 characters containing every one of ``words``."""
    assert "Traceback" not in err and "RuntimeWarning" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert len(lines[0]) <= 300, lines[0]
    assert "error:" in lines[0], lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def tree(root):
    """Every file and directory under ``root`` (relative paths)."""
    out = set()
    for d, dirs, files in os.walk(root):
        for n in dirs + files:
            out.add(os.path.relpath(os.path.join(d, n), root))
    return out


@pytest.fixture
def work(tmp_path, monkeypatch):
    """An empty working directory (the current one) inside ``tmp_path``."""
    w = tmp_path / "work"
    w.mkdir()
    monkeypatch.chdir(w)
    return w


@pytest.fixture
def pendulum(models_dir):
    return str(models_dir / "simple_pendulum.toml")


# -- 1. frequencies on the command line ----------------------------------------------------------------
BAD_BANDS = [
    (["--fmin", "1e-300"], "--fmin", "1e-300"),
    (["--fmin", "1e-320"], "--fmin", "1e-320"),
    (["--fmax", "inf"], "--fmax", "inf"),
    (["--fmax", "1e300"], "--fmax", "1e+300"),
    (["--fmin", "nan"], "--fmin", "nan"),
    (["--fmin", "-1"], "--fmin", "-1"),
    (["--fmin", "0"], "--fmin", "0"),
    (["--fmin", "10", "--fmax", "1"], "--fmin/--fmax", "10"),
]


@pytest.mark.parametrize("extra,option,value", BAD_BANDS)
@pytest.mark.parametrize("command", ["sweep", "modes", "simulate"])
def test_band_refused_before_any_work(command, extra, option, value, work, pendulum, capsys):
    argv = [command, pendulum, *extra]
    if command != "modes":
        argv += ["--out", work / "out"]
    if command == "simulate":
        argv += ["--rate", "1000", "--seismic-demo", "--duration", "1"]
    status, _, err = run_cli(argv, capsys)
    assert status == 2
    assert_one_line(err, option, value)
    assert tree(work) == set()       # not even the output directory


def test_fmax_inf_in_a_subprocess(work, pendulum):
    """The real command: no RuntimeWarning line from the grid, no traceback from matplotlib, no NaN files."""
    r = subprocess.run([sys.executable, "-m", "e2esus.cli", "sweep", pendulum, "--out", "out", "--fmax", "inf"],
                       cwd=work, capture_output=True, text=True, check=False)
    assert r.returncode == 2
    assert_one_line(r.stderr, "--fmax", "inf")
    assert tree(work) == set()


def _response(H, inputs=("top.x", "force1.x")):
    f = np.logspace(-1, 3, H.shape[0])
    return FrequencyResponse(f=f, H=H, outputs=["mass1.x"], inputs=list(inputs), output_units=["m"],
                             input_units=["m", "N"][:len(inputs)], model="simple_pendulum")


def test_nonfinite_sweep_is_not_written(work, pendulum, monkeypatch, capsys):
    """A response with NaN/inf (finite inputs): exit 2 naming the frequencies and channels, no file."""
    import e2esus.cli.sweep as sweep_cmd

    H = np.ones((40, 1, 2), dtype=complex)
    H[7:9, 0, 1] = np.inf
    H[30, 0, 0] = np.nan

    def overflowing(model, f, reporter, **kw):
        return _response(H)

    monkeypatch.setattr(sweep_cmd, "sweep_with_progress", overflowing)
    status, _, err = run_cli(["sweep", pendulum, "--out", "out", "--points", "40", "--grid", "exact"], capsys)
    assert status == 2
    f = np.logspace(-1, 3, 40)
    line = assert_one_line(err, "response", "not finite", "3 of 40", repr(float(f[7])), "mass1.x / force1.x")
    assert "nothing written" in line
    assert tree(work / "out") == set()


def test_write_sweep_refuses_nan_directly(tmp_path):
    H = np.full((5, 1, 2), np.nan + 0j)
    args = type("A", (), {"out": str(tmp_path / "o"), "quiet": True, "model": "m.toml"})()
    with pytest.raises(NumericalError, match=r"m\.toml: response: not finite at 5 of 5 frequencies"):
        common.write_sweep(_response(H), "simple_pendulum", args, kind="response", what="input")
    assert not (tmp_path / "o").exists()


# -- 2. names become paths --------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["../escaped", "a/b", "a\0b", "x" * 300, "..", ".", "", ".hidden", "/etc/passwd",
                                  "a\\b", "é:*?<>|\n"])
def test_safe_output_path_stays_inside(tmp_path, name):
    out = tmp_path / "out"
    out.mkdir()
    p = common.safe_output_path(out, name, "_bode_" + common.safe_component(name) + ".png")
    base = os.path.basename(p)
    assert os.path.dirname(os.path.realpath(p)) == os.path.realpath(out)
    assert not base.startswith(".") and "/" not in base and "\0" not in base
    assert len(base) <= 220
    assert set(base) <= set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-")
    with open(p, "w") as fh:       # a file system takes it (length, characters)
        fh.write("x")


def test_safe_output_path_keeps_ordinary_names(tmp_path):
    assert common.safe_output_path(tmp_path, "double_pendulum", "_response.csv") == \
        os.path.join(str(tmp_path), "double_pendulum_response.csv")
    assert common.safe_component("top.x") == "top.x"


def test_write_sweep_with_hostile_names_writes_only_inside(tmp_path, capsys):
    """Model and channel names that are paths: every file lands inside --out, with exit status 0."""
    H = np.ones((20, 1, 2), dtype=complex)
    out = tmp_path / "a" / "out"
    args = type("A", (), {"out": str(out), "quiet": False, "model": "m.toml"})()
    resp = _response(H, inputs=("../../evil.x", "/a/b:c*.y"))
    assert common.write_sweep(resp, "../escaped", args, kind="response", what="input") == 0
    printed = capsys.readouterr().out.split()
    assert len(printed) == 4
    for p in printed:
        assert os.path.dirname(os.path.realpath(p)) == os.path.realpath(out)
    assert tree(tmp_path) == {"a", "a/out"} | {f"a/out/{os.path.basename(p)}" for p in printed}
    assert "_escaped_response.csv" in {os.path.basename(p) for p in printed}


def test_write_sweep_numbers_colliding_channel_names(tmp_path, capsys):
    H = np.ones((10, 1, 2), dtype=complex)
    args = type("A", (), {"out": str(tmp_path), "quiet": False, "model": "m.toml"})()
    common.write_sweep(_response(H, inputs=("a.b", "a_b")), "m", args, kind="response", what="input")
    names = sorted(os.path.basename(p) for p in capsys.readouterr().out.split())
    assert names == ["m_bode_a_b.png", "m_bode_a_b_2.png", "m_response.csv", "m_response.npz"]


@pytest.mark.parametrize("name", ["../x", "a/b", "a\0b", "a" * 300, "__x", "x_", "a__b", "1abc", ""])
def test_codegen_name_must_be_an_identifier(name, work, pendulum, capsys):
    status, _, err = run_cli(["codegen", pendulum, "--out", "out", "--name", name], capsys)
    assert status == 2
    assert_one_line(err, "--name", repr(name)[:40])
    assert tree(work) == set()


@pytest.mark.parametrize("model_name,stem", [("_pend", "pend"), ("a__b", "a_b"), ("x" * 300, "x" * 100)])
def test_codegen_default_name_from_a_model_name(model_name, stem, work, pendulum, capsys):
    """Model names that are identifiers but not C prefixes CasADi accepts: made one."""
    text = Path(pendulum).read_text().replace('name = "simple_pendulum"', f'name = "{model_name}"')
    (work / "m.toml").write_text(text)
    status, _, err = run_cli(["codegen", "m.toml", "--out", "out"], capsys)
    assert status == 0, err
    assert tree(work) == {"m.toml", "out", f"out/{stem}.c", f"out/{stem}.h"}


# -- 3. output directories ----------------------------------------------------------------------------------
def _out_cases(work):
    (work / "afile").write_text("x")
    return [
        (str(work / "afile" / "sub"), "Not a directory"),
        (str(work / "afile" / "sub" / "deeper"), "Not a directory"),
        (str(work / "afile"), "exists and is not a directory"),
        ("", "not a usable directory name"),
        ("a\0b", "not a usable directory name"),
    ]


@pytest.mark.parametrize("case", range(5))
@pytest.mark.parametrize("command", ["sweep", "codegen", "simulate", "figures"])
def test_bad_output_directory(command, case, work, pendulum, capsys):
    out, reason = _out_cases(work)[case]
    argv = {"sweep": ["sweep", pendulum, "--points", "5", "--grid", "exact", "--backend", "numpy"],
            "codegen": ["codegen", pendulum],
            "simulate": ["simulate", pendulum, "--rate", "100", "--seismic-demo", "--duration", "1"],
            "figures": ["figures", "--only", "2"]}[command]
    status, _, err = run_cli(argv + ["--out", out], capsys)
    assert status == 2
    assert_one_line(err, "--out", reason, out if out and "\0" not in out else "'")
    assert tree(work) == {"afile"}


def test_unwritable_parent(work, monkeypatch, capsys, pendulum):
    """A read-only parent (simulated: the tests may run as root, who may write anywhere)."""
    def denied(path, *a, **kw):
        raise PermissionError(13, "Permission denied", os.fspath(path))

    monkeypatch.setattr(common.os, "makedirs", denied)
    status, _, err = run_cli(["codegen", pendulum, "--out", "ro/out"], capsys)
    assert status == 2
    assert_one_line(err, "ro/out", "--out", "cannot create the directory", "Permission denied")


def test_unwritable_directory(work, monkeypatch, capsys, pendulum):
    (work / "ro").mkdir()
    monkeypatch.setattr(common.os, "access", lambda path, mode: False)
    status, _, err = run_cli(["codegen", pendulum, "--out", "ro"], capsys)
    assert status == 2
    assert_one_line(err, "ro", "--out", "not writable")
    assert tree(work) == {"ro"}


def test_write_failure_leaves_no_partial_set(tmp_path):
    def fails(path):
        raise OSError(28, "No space left on device")

    written = str(tmp_path / "a.csv")
    with pytest.raises(ModelError, match=r"--out: cannot write .*b\.npz: No space left on device"):
        common.write_files([(written, lambda p: Path(p).write_text("")), (str(tmp_path / "b.npz"), fails)], "m.toml")
    assert tree(tmp_path) == set()


# -- 4. memory and threads ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("points", ["1000000000", "1e20", "1e9"])
def test_points_beyond_the_memory_budget(points, work, pendulum, capsys):
    status, _, err = run_cli(["sweep", pendulum, "--out", "out", "--points", points], capsys)
    assert status == 2
    assert_one_line(err, "--points", "GiB", "budget", str(int(float(points))))
    assert tree(work) == set()


@pytest.mark.parametrize("points,words", [("abc", ["--points", "'abc'"]), ("1.5", ["--points", "'1.5'"]),
                                          ("1", ["--points", "at least 2"])])
def test_points_not_a_count(points, words, work, pendulum, capsys):
    status, _, err = run_cli(["sweep", pendulum, "--out", "out", "--points", points], capsys)
    assert status == 2
    assert_one_line(err, *words)
    assert tree(work) == set()


def test_argparse_errors_are_one_line(work, pendulum, capsys):
    status, _, err = run_cli(["sweep", pendulum], capsys)     # --out missing
    assert status == 2
    assert_one_line(err, "--out", "e2esus sweep --help")


def test_memory_budget():
    assert 0 < common.memory_budget() <= common.MEMORY_BUDGET_BYTES == 2 * 2**30
    assert common.sweep_bytes(1000, 2, 3) == 1000 * (16 * 6 + 8 + 32)


def test_threads_capped_with_a_note(work, pendulum, capsys):
    status, _, err = run_cli(["sweep", pendulum, "--out", "out", "--points", "8", "--grid", "exact",
                                "--backend", "numpy", "--threads", "100000", "--quiet"], capsys)
    assert status == 0, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "note" in lines[0] and "--threads 100000" in lines[0], err
    assert f"using {os.cpu_count()}" in lines[0]
    assert len(tree(work / "out")) == 4


@pytest.mark.parametrize("threads", ["0", "-3"])
def test_threads_below_one(threads, work, pendulum, capsys):
    status, _, err = run_cli(["sweep", pendulum, "--out", "out", "--threads", threads], capsys)
    assert status == 2
    assert_one_line(err, "--threads", threads)
    assert tree(work) == set()


# -- 5. simulate ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("extra,option,value", [
    (["--rate", "inf"], "--rate", "inf"),
    (["--rate", "nan"], "--rate", "nan"),
    (["--rate", "1e300"], "--rate", "1e+300"),
    (["--rate", "100", "--duration", "0"], "--duration", "0"),
    (["--rate", "100", "--duration", "-1"], "--duration", "-1"),
    (["--rate", "100", "--duration", "inf"], "--duration", "inf"),
    (["--rate", "100", "--duration", "0.001"], "--duration", "0.001"),
    (["--rate", "100", "--duration", "1e12"], "--duration", "GiB"),
    (["--rate", "100", "--tol", "0"], "--tol", "0"),
    (["--rate", "100", "--tol", "-1"], "--tol", "-1"),
    (["--rate", "100", "--tol", "nan"], "--tol", "nan"),
    (["--rate", "100", "--tol", "2"], "--tol", "2"),
    (["--rate", "100", "--seed", "-1"], "--seed", "-1"),
    (["--rate", "100", "--fmax", "60"], "--fmax", "60"),
])
def test_simulate_bad_options(extra, option, value, work, pendulum, capsys):
    status, _, err = run_cli(["simulate", pendulum, "--out", "out", "--seismic-demo", *extra], capsys)
    assert status == 2
    assert_one_line(err, option, value)
    assert tree(work) == set()


def test_simulate_binary_input(work, pendulum, capsys):
    (work / "binary").write_bytes(bytes(range(256)) * 4)
    status, _, err = run_cli(["simulate", pendulum, "--out", "out", "--rate", "100", "--input", "top.x=binary"],
                             capsys)
    assert status == 2
    assert_one_line(err, "binary", "--input")
    assert tree(work) == {"binary"}


# -- main's other exits stay as they were ----------------------------------------------------------------------------
def test_interrupt(monkeypatch, capsys, pendulum):
    import e2esus.cli.info as info_cmd

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(info_cmd, "load_model_arg", interrupted)
    assert main(["info", pendulum]) == 130
    assert capsys.readouterr().err == "e2esus: interrupted\n"
