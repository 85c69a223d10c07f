"""``e2esus report``: the files it writes, and one-line errors for bad pairs."""

import json
import os
import subprocess
import sys


def run(args, cwd):
    return subprocess.run([sys.executable, "-m", "e2esus.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


def test_report_writes_the_mode_table_and_one_plot_per_pair(tmp_path):
    r = run(["report", "los_mirror", "--out", "out", "--fmin", "0.3", "--fmax", "30", "--points", "200",
             "--backend", "numpy", "--quiet", "--pair", "common_x:mirror.x", "--pair", "force1.x:mirror.pitch"],
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    files = set(os.listdir(tmp_path / "out"))
    assert {"los_mirror_modes.txt", "los_mirror_modes.json", "los_mirror_common_x_to_mirror.x.png",
            "los_mirror_force1.x_to_mirror.pitch.png", "los_mirror_mode_shapes.png"} <= files
    table = json.loads((tmp_path / "out" / "los_mirror_modes.json").read_text())
    # the six rigid-body modes of the mirror, each with a bar chart of its shape
    assert len(table["modes"]) == 6
    assert sum(1 for f in files if f.startswith("los_mirror_mode0")) == 6


def test_bad_pair_is_one_line_with_exit_2(tmp_path):
    for pair in ("common_x", "nowhere:mirror.x", "common_x:mirror.nothing"):
        r = run(["report", "los_mirror", "--out", "out", "--pair", pair], cwd=tmp_path)
        assert r.returncode == 2
        assert len(r.stderr.strip().splitlines()) == 1 and "--pair" in r.stderr
    assert not (tmp_path / "out").exists() or not os.listdir(tmp_path / "out")
