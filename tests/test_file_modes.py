"""Output files get the permissions any other tool would give them (umask), not mkstemp's 0600."""

import os
import stat

import pytest

from e2esus.response import atomic_write


@pytest.fixture
def umask022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


def test_new_file_respects_umask(tmp_path, umask022):
    p = tmp_path / "a.txt"
    atomic_write(p, lambda fh: fh.write("x"))
    assert mode(p) == 0o644
    os.umask(0o077)
    q = tmp_path / "b.txt"
    atomic_write(q, lambda fh: fh.write("x"))
    assert mode(q) == 0o600


def test_replaced_file_keeps_its_mode(tmp_path, umask022):
    p = tmp_path / "a.txt"
    p.write_text("old")
    os.chmod(p, 0o640)
    atomic_write(p, lambda fh: fh.write("new"))
    assert p.read_text() == "new" and mode(p) == 0o640


def test_sweep_outputs_are_shareable(tmp_path, umask022, models_dir):
    from e2esus.cli import main

    assert main(["sweep", str(models_dir / "simple_pendulum.toml"), "--out", str(tmp_path / "o"), "--backend",
                 "numpy", "--points", "20", "--quiet"]) == 0
    files = list((tmp_path / "o").iterdir())
    assert files and all(mode(f) == 0o644 for f in files)
    assert not any(f.name.startswith(".tmp-") for f in files)
    assert any(f.suffix == ".png" for f in files)
