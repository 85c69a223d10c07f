"""The README's Python example runs as printed, from a directory outside the checkout."""

import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def test_python_example_runs(tmp_path, monkeypatch):
    code = re.search(r"## Python\n\n```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(code, "README.md", "exec"), ns)
    assert (tmp_path / "bode.png").is_file()
    assert ns["h"].shape == (2000, 1, 2)
    assert ns["resp"].added is not None and ns["resp"].f.size > 2000
    # the closed form and the compiled response agree (an independent evaluation of the same physics)
    import sympy as sp

    expr = ns["model"].transfer_function("mass1.x", "top.x")
    fn = sp.lambdify(sp.Symbol("s"), expr, modules="numpy")
    f = np.array([0.3, 3.0, 30.0])
    assert np.allclose(fn(2j * np.pi * f), ns["model"].frequency_response(f)[:, 0, 0], rtol=1e-9, atol=0)
