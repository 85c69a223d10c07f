"""The fuzz properties of ``tests/test_fuzz.py`` with a larger example budget; prints a summary.

Usage::

    python benchmarks/fuzz.py [--examples N] [--seed S]

Each property is run with ``N`` examples (default 2000) from a random seed; the summary gives the number
of cases, how many ended in a clean ``e2esus.errors`` exception and how many succeeded with finite
numbers, and the failures (there should be none).
"""

import argparse
import collections
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from hypothesis import HealthCheck, given, settings  # noqa: E402

import test_fuzz  # noqa: E402
from e2esus.errors import E2esusError  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--examples", type=int, default=2000)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    outcome = collections.Counter()
    failures = []

    def run(doc):
        try:
            model = test_fuzz.build_from_dict(doc, source=test_fuzz.SOURCE)
            _ = model.assembly
            model.element_data()
            H = model.frequency_response(test_fuzz.F, backend="numpy")
        except E2esusError as exc:
            msg = str(exc)
            ok = "\n" not in msg and len(msg) <= 300
            outcome["clean error" if ok else "bad message"] += 1
            if not ok:
                failures.append(("message", msg[:200]))
            return
        except Exception as exc:      # the property: nothing else may escape; record and go on
            outcome["crash"] += 1
            failures.append((type(exc).__name__, str(exc)[:200]))
            return
        finite = bool(test_fuzz.np.all(test_fuzz.np.isfinite(H)))
        outcome["finite result" if finite else "non-finite result"] += 1
        if not finite:
            failures.append(("nan", "non-finite response"))

    t0 = time.perf_counter()
    prop = settings(max_examples=args.examples, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck))(given(test_fuzz.mutated_models())(run))
    prop._hypothesis_internal_use_seed = args.seed
    prop()
    dt = time.perf_counter() - t0
    total = sum(outcome.values())
    print(f"model-file mutations: {total} cases in {dt:.0f} s, seed {args.seed}")
    for k, v in sorted(outcome.items()):
        print(f"  {k:18s} {v}")
    for kind, msg in failures[:20]:
        print(f"  FAIL {kind}: {msg}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
