"""Lockstep C code (several points per call, instructions interleaved) against CasADi's own code.

The lockstep translation must reproduce CasADi's scalar code bit for bit, in
both variants: pairs of doubles (any x86-64) and the AVX2 variant chosen at
run time where the processor has it.
"""

import shutil
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import e2esus
from e2esus.backends import compiled as compiled_mod
from e2esus.backends import lanes, library_cache
from e2esus.backends.codegen import generate_code
from e2esus.backends.compiled import build_evaluator

sys.path.insert(0, str(Path(__file__).resolve().parent))
from chainmodels import chain_assembly, chain_values  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")]


def _same_bits(a, b):
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


@pytest.fixture(params=["dispatch", "pairs only"])
def variant(request, monkeypatch):
    if request.param == "pairs only":
        monkeypatch.setattr(lanes, "_WIDE", None)
    return request.param


def test_cella_chain_lockstep_is_bit_identical(variant, tmp_path):
    model = e2esus.load_model(str(ROOT / "models" / "cella_chain.toml"))
    asm, values = model.assembly, np.asarray(model.parameter_vector(), dtype=float)
    f = np.logspace(-1, np.log10(2000.0), 1000)
    scalar = build_evaluator(asm, "compiled", cache_dir=tmp_path, inputs=["top.x"], lockstep=False)
    fast = build_evaluator(asm, "compiled", cache_dir=tmp_path, inputs=["top.x"])
    assert fast.library != scalar.library
    assert "e2_lockstep_" in _source_of(asm, fast)
    assert _same_bits(fast(f, values), scalar(f, values))
    # a sweep whose length is not a multiple of the block
    assert _same_bits(fast(f[:77], values), scalar(f[:77], values))


def test_three_stage_chain_all_channels_bit_identical(variant, tmp_path):
    asm, _ = chain_assembly(3)
    values = chain_values(3, gamma_over_rho=5.0)
    f = np.logspace(-1, np.log10(2000.0), 400)
    scalar = build_evaluator(asm, "compiled", cache_dir=tmp_path, lockstep=False)
    fast = build_evaluator(asm, "compiled", cache_dir=tmp_path)
    assert _same_bits(fast(f, values), scalar(f, values))
    assert _same_bits(fast(f, values, threads=2, chunk=256), scalar(f, values))


def _source_of(asm, ev):
    # the cached library's source is not kept; regenerate it as build_evaluator does
    parts = compiled_mod.build_point_function(asm, inputs=list(ev.inputs), parts=True, fast=True)
    blk = parts.block(ev.block, lockstep=lanes.POINTS)
    return generate_code([blk], [parts.lockstep])


def test_every_translated_operation_matches_casadi_code(variant, tmp_path):
    x = ca.SX.sym("x")
    c = ca.SX.sym("c", 2)
    y = x * c[0] + c[1]
    outs = [ca.exp(y) - ca.expm1(x), ca.log(ca.fabs(y) + 1), ca.log1p(ca.fabs(x)), ca.sin(y) * ca.cos(x),
            ca.tan(x), ca.sqrt(ca.fabs(y)), ca.hypot(x, y), ca.atan2(y, x), ca.power(ca.fabs(y), x),
            ca.power(ca.fabs(y), 2.5), ca.fmin(x, y), ca.fmax(x, y), ca.fmod(y, 1.5), ca.floor(y), ca.ceil(y),
            ca.erf(y), ca.copysign(y, x), ca.if_else(x < y, x, y), ca.if_else(x <= c[1], 1.0, -0.0),
            (x == y) + (x != y), ca.logic_and(x > 0, y > 0) + ca.logic_or(x > 0, y < 0) + ca.logic_not(x),
            1 / y, -y / x, x * x, 2 * y, ca.atan(y), ca.asin(ca.fmin(1, ca.fabs(x))),
            ca.acos(ca.fmin(1, ca.fabs(y))), ca.sinh(x), ca.cosh(y), ca.tanh(y)]
    point = ca.Function("pt", [x, c], [ca.vertcat(*outs), ca.sin(x) + ca.cos(x)], ["f", "c"], ["H", "bad"])
    assert lanes.lockstep_function(point, "probe") is not None
    n = 3 * lanes.POINTS
    xs = np.array([0.3, -1.7, 0.0, -0.0, 2.5, np.nan, np.inf, -np.inf, 1e-300, -1e300, 7.25, -0.5,
                   1.0, -1.0, 0.75, 3.0, -3.5, 1e-9, 40.0, -40.0, 0.125, 2.0, -2.0, 0.6])[:n]
    cv = np.array([1.3, -0.4])
    built = {}
    for mode in ("casadi", "lockstep"):
        inner = point.map("pt_x8", "serial", lanes.POINTS, [1], [])
        fm = ca.MX.sym("f", 1, n)
        cm = ca.MX.sym("c", 2)
        outer = inner.map("pt_m", "serial", n // lanes.POINTS, [1], [])
        blk = ca.Function("e2esus_block", [fm, cm], list(outer(fm, cm)), ["f", "c"], ["H", "bad"])
        code = generate_code([blk], [("pt_x8", point, lanes.POINTS)] if mode == "lockstep" else [])
        assert ("e2_lockstep_" in code) == (mode == "lockstep")
        lib, _ = library_cache.compile_code(code, shutil.which("cc"), tmp_path)
        ext = ca.external("e2esus_block", str(lib))
        built[mode] = [np.asarray(v) for v in ext(xs.reshape(1, -1), cv)]
    for a, b in zip(built["casadi"], built["lockstep"]):
        assert _same_bits(a, b)
