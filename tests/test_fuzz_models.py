"""Property-based fuzzing of model files (Hypothesis, fixed example budget): the suite's counterpart of
``benchmarks/fuzz_cli.py``'s mutated-model class.

A shipped model has one ``key = value`` line mutated as a hostile user or a unit slip would (the key
deleted, the value set to zero, a negative, NaN, infinity, 1e+-300, 5e-324, a power tower, a long
expression, text, a list, a table, a boolean, or the old value times 1000, 1e-6, 1e6).  The property:
``e2esus info`` and a 12-point numpy ``sweep`` exit 0 or 2 (never raise, never another status), an
error is one line of at most 300 characters that names the file, there is no traceback, and
nothing is written outside the output directory.  Longer runs with a per-case process, timeout and
memory cap: ``python benchmarks/fuzz_cli.py``.
"""

import os
import re
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from e2esus.cli import main

ROOT = Path(__file__).resolve().parents[1]
MODELS = ["simple_pendulum", "double_pendulum", "double_pendulum_damped", "triple_pendulum", "aligo_quad",
          "cella_chain"]
ASSIGN = re.compile(r"^(\s*)([A-Za-z_][A-Za-z0-9_.]*)(\s*=\s*)(.+?)\s*$")


def _lines(name):
    return (ROOT / "models" / f"{name}.toml").read_text().splitlines()


def _numeric(text):
    try:
        return float(text)
    except ValueError:
        return None


@st.composite
def mutated_models(draw):
    name = draw(st.sampled_from(MODELS))
    lines = _lines(name)
    candidates = [k for k, line in enumerate(lines) if ASSIGN.match(line) and not line.lstrip().startswith("#")]
    k = draw(st.sampled_from(candidates))
    indent, key, eq, old = ASSIGN.match(lines[k]).groups()
    kind = draw(st.sampled_from(["delete", "zero", "negative", "nan", "inf", "huge", "tiny", "denormal", "tower",
                                 "long", "text", "list", "table", "bool", "scale"]))
    num = _numeric(old)
    value = {
        "zero": "0", "negative": f"-{old}" if num is not None else "-1", "nan": "nan", "inf": "inf",
        "huge": "1e300", "tiny": "1e-300", "denormal": "5e-324", "tower": '"9**9**9"',
        "long": '"' + "+".join(["1"] * 900) + '"', "text": '"abc"', "list": "[1, 2]", "table": "{ a = 1 }",
        "bool": "true",
        "scale": repr(num * draw(st.sampled_from([1e3, 1e-6, 1e6]))) if num is not None and num != 0 else "1e6",
    }.get(kind)
    if kind == "delete":
        lines = lines[:k] + lines[k + 1:]
    else:
        lines = lines[:k] + [f"{indent}{key}{eq}{value}"] + lines[k + 1:]
    return name, key, kind, "\n".join(lines) + "\n"


@settings(max_examples=int(os.environ.get("E2ESUS_FUZZ_EXAMPLES", "40")), deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(mutated_models(), st.sampled_from(["info", "sweep"]))
def test_mutated_model_files_are_run_or_refused_in_one_line(tmp_path_factory, capsys, case, command):
    name, key, kind, text = case
    root = tmp_path_factory.mktemp("model")
    path = root / f"{name}_mutated.toml"
    path.write_text(text)
    out = root / "out"
    argv = [command, str(path)]
    if command == "sweep":
        argv += ["--backend", "numpy", "--points", "12", "--fmin", "0.1", "--fmax", "10", "--out", str(out),
                 "--quiet"]
    cwd = os.getcwd()
    os.chdir(root)
    try:
        try:
            status = main(argv)
        except SystemExit as exc:
            status = exc.code
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    where = (name, key, kind, command, err)
    assert status in (0, 2), where
    assert "Traceback" not in err, where
    lines = [line for line in err.splitlines() if line.strip()]
    assert all(len(line) <= 300 for line in lines), where
    if status == 2:
        errors = [line for line in lines if not line.startswith("e2esus: note:")
                  and not line.startswith("e2esus: warning:")]
        assert len(errors) == 1, where
        assert path.name in errors[0], where
    written = {p for p in root.rglob("*") if p.is_file()} - {path}
    assert all(out in p.parents for p in written), (where, sorted(map(str, written)))
