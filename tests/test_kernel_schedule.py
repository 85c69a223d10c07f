"""The kernel's schedule and run encoding: the same values, bit for bit, as the plain operation list.

Two independent interpreters written here (numpy, the kernel's arithmetic: products in four real
multiplications, no fused multiply-adds) run (a) the operations in their original order, (b) the
scheduled operations, (c) the encoded words; all three must agree exactly.  Random programs with
in-place operations, accumulations and slot reuse exercise the dependency rules; the shipped models'
programs check the compiled kernel against the unscheduled order.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from e2esus.backends import kernel_program as kp
from e2esus.backends.kernel_schedule import RUN_A, RUN_T, encode, schedule

RECIP, MUL, SUBMUL, NEGMUL, ADDMUL, COPY = range(6)


def _prod(V, a, b):
    ar, ai = V[a]
    br, bi = V[b]
    return ar * br - ai * bi, ar * bi + ai * br


def _apply(V, code, t, a, b):
    if code == RECIP:
        c, d = V[t]
        den = c * c + d * d
        t2 = 2.0 / den
        V[t] = ((0.5 * c) * t2, (-0.5 * d) * t2)
    elif code == COPY:
        V[t] = V[a]
    else:
        xr, xi = _prod(V, a, b)
        tr, ti = V[t]
        V[t] = {MUL: (xr, xi), SUBMUL: (tr - xr, ti - xi), NEGMUL: (-xr, -xi), ADDMUL: (tr + xr, ti + xi)}[code]


def run_ops(ops, V0):
    V = [tuple(v) for v in V0]
    with np.errstate(all="ignore"):
        for op in ops:
            _apply(V, *op)
    return V


def assert_same_bits(got, ref):
    """Equal to the last bit (signed zeros included); NaN where the other is NaN."""
    got, ref = np.array(got, dtype=float), np.array(ref, dtype=float)
    nan = np.isnan(ref)
    np.testing.assert_array_equal(np.isnan(got), nan)
    np.testing.assert_array_equal(got[~nan].view(np.int64), ref[~nan].view(np.int64))


def run_words(words, V0):
    """The encoding as the kernel runs it (header, pairs, padding; a run's shared value held from its start),
    written without the encoder's code."""
    V = [tuple(v) for v in V0]
    with np.errstate(all="ignore"):
        _run_words(words, V)
    return V


def _run_words(words, V):
    w = 0
    while w < len(words):
        code = int(words[w])
        if code in (RUN_A, RUN_T):
            sub, x, n = (int(v) for v in words[w + 1:w + 4])
            pairs = words[w + 4:w + 4 + 2 * n].reshape(-1, 2)
            # the kernel holds the run's shared value in registers: read once, at the run's start
            held = V[x]
            for p, q in pairs:
                W = list(V)
                if code == RUN_A:
                    W[x] = held
                    _apply(W, sub, int(p), x, int(q))
                    V[int(p)] = W[int(p)]
                else:                  # the factors come from memory, the sum from registers
                    xr, xi = _prod(V, int(p), int(q))
                    sign = -1.0 if sub == SUBMUL else 1.0
                    held = (held[0] + sign * xr, held[1] + sign * xi) if sub in (SUBMUL, ADDMUL) else held
            if code == RUN_T:
                V[x] = held
            w += 4 + 2 * n + (-(2 * n) % 4)
        else:
            _apply(V, code, *(int(v) for v in words[w + 1:w + 4]))
            w += 4


def _random_program(draw_ints, n_slots, n_ops):
    ops = []
    for k in range(n_ops):
        code = draw_ints[k % len(draw_ints)] % 6
        t, a, b = ((draw_ints[(3 * k + j) % len(draw_ints)] * (j + 7)) % n_slots for j in range(3))
        ops.append((code, t, a, b))
    return ops


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 10_000), min_size=8, max_size=200), st.integers(3, 12), st.integers(3, 120),
       st.integers(0, 2 ** 31 - 1))
def test_schedule_and_encoding_keep_every_value(ints, n_slots, n_ops, seed):
    ops = _random_program(ints, n_slots, n_ops)
    rng = np.random.default_rng(seed)
    V0 = [tuple(v) for v in rng.normal(size=(n_slots, 2))]
    ref = run_ops(ops, V0)
    sched = schedule(ops)
    assert sorted(sched) == sorted(ops)
    assert_same_bits(run_ops(sched, V0), ref)
    assert_same_bits(run_words(encode(sched), V0), ref)


def test_runs_share_operands_on_an_elimination():
    # a dense symmetric 12 x 12 elimination with 3 right-hand sides: most products join runs
    n = 12
    T = {}
    slots = [0]

    def new_slot():
        slots[0] += 1
        return slots[0] - 1
    for i in range(n):
        for j in range(i, n):
            T[(i, j)] = T[(j, i)] = new_slot()
    B = {(i, c): new_slot() for i in range(n) for c in range(3)}
    ops = []
    el = kp.eliminate(T, n, B, 3, ops, new_slot, symmetric=True)
    words = encode(schedule(ops))
    n_single = 0
    w = 0
    in_runs = 0
    while w < len(words):
        if words[w] in (RUN_A, RUN_T):
            in_runs += int(words[w + 3])
            w += 4 + 2 * int(words[w + 3]) + (-(2 * int(words[w + 3])) % 4)
        else:
            n_single += 1
            w += 4
    assert in_runs + n_single == len(ops)
    assert in_runs > 0.8 * len(ops)
    rng = np.random.default_rng(3)
    V0 = [tuple(v) for v in rng.normal(size=(slots[0], 2))]
    for (i, j), s in T.items():      # a diagonally dominant matrix: a well-defined elimination
        if i == j:
            V0[s] = (V0[s][0] + 4 * n, V0[s][1])
    ref = run_ops(ops, V0)
    got = run_words(words, V0)
    xs = sorted(el.X.values())
    assert np.all(np.isfinite(np.array([ref[s] for s in xs])))
    assert_same_bits([got[s] for s in xs], [ref[s] for s in xs])


@pytest.mark.parametrize("name", ["cella_chain", "double_pendulum_3d"])
def test_kernel_values_do_not_depend_on_the_schedule(name, monkeypatch, tmp_path):
    import e2esus
    from e2esus.backends import kernel as K

    m = e2esus.load_model(f"models/{name}.toml")
    num = m.assembly.for_numerics()
    ks = K.KernelStructure(num, source=name, cache_dir=tmp_path)
    pv = np.asarray(m.parameter_vector(), dtype=float)
    f = np.logspace(-1, 3, 257)
    ev = ks.evaluator()
    scheduled = ev(f, pv)
    monkeypatch.setattr(kp, "schedule", lambda ops: list(ops))
    plain = ks.evaluator()
    assert plain.program.n_ops == ev.program.n_ops
    assert not np.array_equal(plain.program.ops, ev.program.ops)     # the schedule did reorder
    np.testing.assert_array_equal(plain(f, pv), scheduled)


@pytest.mark.parametrize("ops", [
    [(SUBMUL, 0, 1, 2), (SUBMUL, 0, 0, 3), (SUBMUL, 0, 4, 5)],     # an accumulation reading its own target
    [(SUBMUL, 3, 1, 2), (SUBMUL, 1, 1, 4), (SUBMUL, 5, 1, 6)],     # a run's shared factor overwritten
    [(MUL, 3, 1, 2), (MUL, 1, 2, 1), (MUL, 5, 6, 1), (MUL, 6, 1, 1)],
])
def test_runs_never_hold_a_stale_value(ops):
    V0 = [(1.0 + 0.1 * k, 0.3 - 0.05 * k) for k in range(7)]
    ref = run_ops(ops, V0)
    assert_same_bits(run_words(encode(ops), V0), ref)
    assert_same_bits(run_words(encode(schedule(ops)), V0), ref)
