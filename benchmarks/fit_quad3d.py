"""The first fit of the 3-D quad from an empty cache: four channel pairs on four frequency sets (four
selections), four free masses, 1 % complex noise.

What it costs is the sensitivity build: the structure's entries and their derivatives (compiled once)
and one kernel program per selection.  Printed: the time to make the synthetic data (response build
included), the first fit, the fitted values against the truth and chi2/dof.

    OPENBLAS_NUM_THREADS=1 python benchmarks/fit_quad3d.py
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

TRUE = {"m_top": 22.3, "m_uim": 21.8, "m_pum": 39.9, "m_tm": 39.4}
PAIRS = [("tm.x", "top.x"), ("tm.pitch", "top.pitch"), ("top.z", "top.z"), ("tm.x", "susp_yp.x")]


def main():
    os.environ["XDG_CACHE_HOME"] = tempfile.mkdtemp(prefix="e2esus-fit-bench-")
    import e2esus
    from e2esus.analysis.fit import Measurements, fit

    t0 = time.perf_counter()
    m = e2esus.load_model("aligo_quad_3d")
    rng = np.random.default_rng(1)
    f_all, o_all, i_all, v_all, s_all = [], [], [], [], []
    for k, (o, i) in enumerate(PAIRS):
        f = np.geomspace(0.2, 6.0, 40) * (1 + 0.003 * k)       # four frequency sets: four selections
        H = m.frequency_response(f, [o], [i], params=TRUE)[:, 0, 0]
        sig = 0.01 * np.abs(H)
        f_all.append(f)
        o_all += [o] * f.size
        i_all += [i] * f.size
        v_all.append(H + sig * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)))
        s_all.append(sig)
    data = Measurements.from_arrays(np.concatenate(f_all), o_all, i_all, np.concatenate(v_all),
                                    sigma=np.concatenate(s_all), model=m)
    t1 = time.perf_counter()
    res = fit(m, data, list(TRUE))
    t2 = time.perf_counter()
    print(f"aligo_quad_3d, pairs {PAIRS}")
    print(f"synthetic data (response build included): {t1 - t0:.1f} s; first fit: {t2 - t1:.1f} s "
          f"({res.nfev} evaluations); chi2/dof {res.chi2:.1f}/{res.dof}")
    for k, v in res.values.items():
        print(f"  {k}: fitted {float(v):.4f}, true {TRUE[k]}")


if __name__ == "__main__":
    main()
