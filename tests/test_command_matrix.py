"""Every applicable command on small shipped models, each from an empty directory, exits 0.

The whole matrix over every shipped model is ``benchmarks/command_matrix.py`` (minutes; its table is in
``benchmarks/RESULTS.md``); here the two smallest that between them need every command.
"""

import sys
from pathlib import Path

import pytest

from e2esus.cli import main
from e2esus.modelfile import load_model

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from command_matrix import _commands  # noqa: E402


@pytest.mark.parametrize("name", ["simple_pendulum", "double_pendulum_damped"])
def test_every_command_on_a_small_shipped_model(name, tmp_path, capsys):
    model = load_model(name)
    cmds = _commands(model, str(tmp_path / "out"))
    cmds["tf"] = ["tf", name, "--output", model.outputs[0], "--input", model.inputs[0]]
    assert {"info", "sweep", "modes", "report", "codegen", "noise", "tf"} <= set(cmds)
    if name == "double_pendulum_damped":
        assert "loops" in cmds
    for cmd, argv in cmds.items():
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc == 0, (cmd, err[-300:])
