"""Benchmark of the 3-D quadruple suspension (models/aligo_quad_3d.toml).

Measures, in one run:

* loading and assembling the model;
* the cold build of the compiled evaluator of the suspension-point
  inputs (the ground drives are combinations of them: the points'
  translations and the rotations of the frames the top blades are clamped
  to) to all 24 outputs:
  seconds, peak memory of this process and of the compiler, size of the
  generated C and of the library; a fresh cache directory, so nothing is
  reused;
* the compiled sweep on 1e5 points (one and two threads) and the numpy
  reference on 200 points, per point, and their ratio;
* the accuracy of the compiled sweep against the numpy reference;
* the mode table 0.1-1000 Hz (``Model.modes``).

Usage::

    python benchmarks/quad3d.py [--points 100000] [--no-modes]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time

import numpy as np


def _maxrss_mb(who):
    return resource.getrusage(who).ru_maxrss / 1024.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--no-modes", action="store_true")
    args = ap.parse_args(argv)

    from e2esus.backends import compiled as C
    from e2esus.backends import lanes
    from e2esus.backends.codegen import generate_code
    from e2esus.backends.numpy_backend import NumpyEvaluator
    from e2esus.modelfile import load_model

    print(f"machine: {os.cpu_count()} cores, python {sys.version.split()[0]}")
    t0 = time.perf_counter()
    m = load_model("aligo_quad_3d")
    asm = m.assembly
    t_load = time.perf_counter() - t0
    num = asm.for_numerics()
    print(f"load + assemble: {t_load:.1f} s; T {asm.T.shape[0]} x {asm.T.shape[1]} (joint form), "
          f"numeric form {num.T.shape[0]} x {num.T.shape[1]} with {sum(1 for v in num.T if v != 0)} nonzeros "
          f"({'bordered' if asm.bordered is not None else 'conditioned'})")
    ins = [i for i in m.inputs if i.startswith("susp")]
    pv = m.parameter_vector()

    with tempfile.TemporaryDirectory() as cache:
        in_idx = C.select_channels(list(num.inputs), ins, "inputs", "bench")
        t0 = time.perf_counter()
        parts = C.build_point_function(num, inputs=in_idx, parts=True, fast=True)
        blk = parts.block(C.DEFAULT_BLOCK, lockstep=lanes.POINTS)
        code = generate_code([blk], [parts.lockstep] if parts.lockstep else [])
        t_gen = time.perf_counter() - t0
        print(f"generated C: {len(code) / 1e6:.2f} MB, {code.count(chr(10))} lines, point function "
              f"{parts.point.n_instructions()} instructions ({t_gen:.1f} s to generate)")
        t0 = time.perf_counter()
        ev = C.build_evaluator(num, inputs=ins, cache_dir=cache)
        t_build = time.perf_counter() - t0
        libs = [os.path.join(cache, f) for f in os.listdir(cache) if f.endswith(".so")]
        size = sum(os.path.getsize(p) for p in libs)
        print(f"cold build (generate + compile + load): {t_build:.1f} s; library {size / 1e6:.2f} MB; "
              f"peak memory: python {_maxrss_mb(resource.RUSAGE_SELF):.0f} MB, "
              f"compiler {_maxrss_mb(resource.RUSAGE_CHILDREN):.0f} MB")
        f = np.geomspace(0.1, 1000.0, args.points)
        ev(f[:64], pv)
        times = {}
        for threads in (1, 2):
            t0 = time.perf_counter()
            H = ev(f, pv, threads=threads)
            times[threads] = (time.perf_counter() - t0) / len(f)
        fn = f[:: max(1, len(f) // 200)]
        ref = NumpyEvaluator(num)
        ref(fn[:2], pv)
        t0 = time.perf_counter()
        Hn = ref(fn, pv)[:, :, [num.inputs.index(i) for i in ins]]
        t_np = (time.perf_counter() - t0) / len(fn)
        Hc = ev(fn, pv)
        scale = np.max(np.abs(Hn), axis=1, keepdims=True)
        # inputs that move nothing (a structure frame's yaw turns no blade) have no scale of their own
        moved = np.broadcast_to(scale > 0, Hn.shape)
        err = float(np.max(np.abs(Hc - Hn)[moved] / np.broadcast_to(scale, Hn.shape)[moved]))
        zero = int(np.sum(~np.any(np.abs(Hn) > 0, axis=(0, 1))))
        print(f"{len(ins)} suspension-point inputs ({zero} of them move nothing: frame rotations about axes "
              f"that turn no blade's static load)")
        print(f"sweep {Hn.shape[1]} outputs x {len(ins)} inputs, {len(f)} points: compiled {times[1] * 1e6:.2f} us/point "
              f"(2 threads: {times[2] * 1e6:.2f}), numpy {t_np * 1e6:.0f} us/point; ratio {t_np / times[1]:.0f}x "
              f"(2 threads {t_np / times[2]:.0f}x)")
        print(f"compiled vs numpy on {len(fn)} points: max |dH| / max_out |H| = {err:.2e}")
        del H

    if not args.no_modes:
        t0 = time.perf_counter()
        table = m.modes(0.1, 1000.0)
        t_modes = time.perf_counter() - t0
        n_modes = sum(md.multiplicity for md in table)
        rigid = sum(1 for md in table if md.family)
        print(f"mode table 0.1-1000 Hz: {len(table)} lines ({n_modes} modes with multiplicity, {rigid} rigid-body) "
              f"in {t_modes:.1f} s")


if __name__ == "__main__":
    main()
