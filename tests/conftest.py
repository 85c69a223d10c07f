import os

# many small linear-algebra problems: BLAS threads only contend (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
import pathlib

import pytest
from hypothesis import settings

# property tests draw a fixed set of examples (the same on every machine and run: a failure is
# reproducible, not a coin toss); E2ESUS_HYPOTHESIS_RANDOM=1 draws new ones, for exploring
settings.register_profile("e2esus", derandomize=os.environ.get("E2ESUS_HYPOTHESIS_RANDOM") != "1",
                          database=None)
settings.load_profile("e2esus")

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


@pytest.fixture
def models_dir():
    return MODELS


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path_factory, monkeypatch):
    # compiled evaluators go to a per-session cache, never the user's; under pytest-xdist the workers share
    # one (the session's base directory's parent; every library and index is written atomically)
    base = tmp_path_factory.getbasetemp()
    cache = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "xdg-cache"
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache))
    monkeypatch.setenv("MPLBACKEND", "Agg")
