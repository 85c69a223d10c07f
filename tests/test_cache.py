"""The compiled cache never crashes a run: corrupted, foreign, unwritable and concurrently built libraries.

Each case runs in a fresh process (a bus error or abort would show as a negative return code) and must
give the numpy reference's numbers with at most one warning.
"""

import json
import os
import shutil
import stat
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

pytestmark = pytest.mark.compiler

SCRIPT = textwrap.dedent("""
    import json, sys, warnings
    import numpy as np
    import e2esus
    warnings.simplefilter("always")
    with warnings.catch_warnings(record=True) as caught:
        m = e2esus.load_model(sys.argv[1])
        f = np.geomspace(0.1, 500.0, 64)
        H = m.frequency_response(f, backend="compiled")
    ref = m.frequency_response(f, backend="numpy")
    err = float(np.max(np.abs(H - ref)) / np.max(np.abs(ref)))
    print(json.dumps({"err": err, "warnings": [str(w.message) for w in caught]}))
""")


def run(cache, model="double_pendulum", env_extra=None):
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), **(env_extra or {}))
    r = subprocess.run([sys.executable, "-c", SCRIPT, model], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["err"] < 1e-12, out
    assert len(out["warnings"]) <= 1, out["warnings"]
    return out


def libraries(cache):
    return sorted((cache / "e2esus").rglob("*.so"))


@pytest.fixture
def built(tmp_path):
    cache = tmp_path / "cache"
    run(cache)
    libs = libraries(cache)
    assert libs
    return cache, libs


@pytest.mark.parametrize("damage", ["truncate", "empty", "random", "foreign"])
def test_damaged_library_is_rebuilt(built, damage, tmp_path):
    cache, libs = built
    for lib in libs:
        data = lib.read_bytes()
        if damage == "truncate":
            lib.write_bytes(data[: len(data) // 2])
        elif damage == "empty":
            lib.write_bytes(b"")
        elif damage == "random":
            lib.write_bytes(np.random.default_rng(1).bytes(len(data)))
        else:
            src = tmp_path / "foreign.c"
            src.write_text("double foreign(double x) { return 2 * x; }\n")
            subprocess.run(["cc", "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    run(cache)
    # the damaged libraries were replaced, and a third run uses them without any warning
    assert run(cache)["warnings"] == []


def test_unwritable_cache_falls_back(tmp_path):
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("a file where the cache directory should be")
    out = run(blocker)
    assert len(out["warnings"]) == 1


def test_broken_compiler_falls_back(tmp_path):
    bindir = tmp_path / "bin"
    bindir.mkdir()
    cc = bindir / "cc"
    cc.write_text("#!/bin/sh\necho 'cc: internal error' >&2\nexit 1\n")
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    out = run(tmp_path / "cache", env_extra={"PATH": f"{bindir}{os.pathsep}{os.environ['PATH']}"})
    assert len(out["warnings"]) == 1


def test_stale_build_directories_are_cleaned(built):
    cache, _ = built
    stale = cache / "e2esus" / ".build-killed"
    stale.mkdir(parents=True)
    (stale / "half.c").write_text("int x;")
    old = time.time() - 7200
    os.utime(stale, (old, old))
    run(cache, model="simple_pendulum")
    assert not stale.exists()


def test_four_processes_build_the_same_model(tmp_path):
    cache = tmp_path / "cache"
    env = dict(os.environ, XDG_CACHE_HOME=str(cache))
    procs = [subprocess.Popen([sys.executable, "-c", SCRIPT, "triple_pendulum"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(4)]
    for p in procs:
        out, err = p.communicate(timeout=900)
        assert p.returncode == 0, err[-2000:]
        res = json.loads(out.strip().splitlines()[-1])
        assert res["err"] < 1e-12 and len(res["warnings"]) <= 1
    assert not list((cache / "e2esus").glob(".build-*"))
    shutil.rmtree(cache)
