"""Property-based fuzzing of the command line (Hypothesis, fixed example budget).

The property: ``e2esus`` with generated arguments exits 0 or 2 (never raises, never another status), an
error is one line on stderr of at most 300 characters, and nothing is written outside the output directory.
"""

import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from e2esus.cli import main

VALUES = ["0", "-1", "1e-300", "1e300", "inf", "nan", "1e20", "2", "7", "100000", "abc", "", "1e-320", "0.5"]
OPTIONS = {
    "sweep": ["--fmin", "--fmax", "--points", "--threads", "--output", "--input", "--drive", "--grid", "--set"],
    "modes": ["--fmin", "--fmax", "--set", "--damping"],
    "info": ["--set"],
    "codegen": ["--name", "--output", "--input"],
}
NAMES = ["mass1.x", "top.x", "nope", "../x", "a/b", "n" * 300, "gamma_over_rho=0", "mass=-1", "x\x01y"]


@st.composite
def command_lines(draw):
    cmd = draw(st.sampled_from(sorted(OPTIONS)))
    args = [cmd, draw(st.sampled_from(["simple_pendulum", "no_such_model", "", "../../etc/passwd"]))]
    for _ in range(draw(st.integers(0, 4))):
        opt = draw(st.sampled_from(OPTIONS[cmd]))
        args += [opt, draw(st.sampled_from(VALUES + NAMES))]
    return args


@settings(max_examples=int(os.environ.get("E2ESUS_FUZZ_EXAMPLES", "30")), deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(command_lines())
def test_generated_command_lines(tmp_path_factory, capsys, args):
    root = tmp_path_factory.mktemp("cli")
    out = root / "out"
    argv = list(args)
    if args[0] in ("sweep", "codegen"):
        argv += ["--out", str(out)]
    if args[0] == "sweep":
        argv += ["--backend", "numpy", "--quiet"]
    cwd = os.getcwd()
    os.chdir(root)
    try:
        try:
            status = main(argv)
        except SystemExit as exc:        # argparse
            status = exc.code
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    assert status in (0, 2), (argv, status, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert all(len(line) <= 300 for line in lines), (argv, err)
    assert "Traceback" not in err and "Warning" not in err, (argv, err)
    if status == 2:
        errors = [line for line in lines if not line.startswith("e2esus: note:")]
        assert len(errors) == 1, (argv, err)
    written = {p for p in root.rglob("*") if p.is_file()}
    assert all(out in p.parents for p in written), (argv, sorted(map(str, written)))
