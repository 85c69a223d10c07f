"""The standalone C evaluator, built with a C main of its own, against Python's numbers.

Every build uses ``-std=c99 -Wall -Wextra -Werror``: the generated code
compiles without a warning.  The C holds the model's entries, the kernel
program of the selection and a plain-C99 copy of the kernel, so at a full
parameter vector it gives the bits of the in-process kernel evaluator
(``KernelStructure.evaluator``), the points recomputed with Smith's pivots
included.  From the independent parameters it computes the derived
quantities and the statics itself: per parameter changed by 1 % its response
is compared with Python's at ``model.with_params(...)``.  The C is
generated from the assembly's numeric (conditioned) form whatever form is
passed; at 1 Hz it is checked against a 40-digit evaluation of the model's
matrices, and against the unrolled ``backend="compiled"`` evaluator (another
operation order: rounding).
"""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import e2esus
from e2esus.backends.compiled import build_evaluator
from e2esus.backends.kernel import KernelStructure
from e2esus.backends.standalone_c import write_standalone_c

sys.path.insert(0, str(Path(__file__).resolve().parent))
from chainmodels import chain_assembly, chain_values  # noqa: E402
from test_compiled import _to_np, check_against_numpy, mpmath_reference, normwise, numpy_reference  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")]
#: every build of the generated code: strict C99, no warning tolerated
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror"]
#: 0.1 Hz - 1 kHz, with 1 Hz itself
FREQS = np.union1d(np.logspace(-1, 3, 81), [1.0])
#: frequencies whose fast reciprocals leave the safe range (|z|^2 under- or overflows): recomputed safe
#: (and not finite even so)
EXTREME = np.array([0.0, 1e-300, 1e-200, 1e200, 1e300])

MAIN_C = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "NAME.h"

/* stdin: cases until the end, each "mode values... [n f...]":
     mode 0: H at the full parameter vector (UP_N_FULL values), mode 1: at the independent parameters
     (UP_N_PARAMS values), mode 2: the full vector from the independent parameters;
   stdout per case: "status S", then Re Im per entry (modes 0, 1) or the vector (mode 2), as %a */
int main(void) {
  int mode;
  while (scanf("%d", &mode) == 1) {
    const long np = mode == 0 ? UP_N_FULL : UP_N_PARAMS;
    const long m = (long)UP_N_OUTPUTS * UP_N_INPUTS;
    long n = 0, i, k;
    int st;
    double *p = malloc(sizeof(double) * (np + 1)), *f, *re, *im;
    for (i = 0; i < np; ++i) if (scanf("%lf", &p[i]) != 1) return 3;
    if (mode == 2) {
      double *full = malloc(sizeof(double) * (UP_N_FULL + 1));
      st = NAME_parameter_vector(p, full);
      printf("status %d\n", st);
      if (!st) for (i = 0; i < UP_N_FULL; ++i) printf("%a\n", full[i]);
      free(full); free(p);
      continue;
    }
    if (scanf("%ld", &n) != 1) return 3;
    f = malloc(sizeof(double) * (n + 1));
    re = malloc(sizeof(double) * (n * m + 1));
    im = malloc(sizeof(double) * (n * m + 1));
    for (i = 0; i < n; ++i) if (scanf("%lf", &f[i]) != 1) return 3;
    st = mode == 0 ? NAME_sweep_full(n, f, p, re, im) : NAME_sweep(n, f, p, re, im);
    printf("status %d\n", st);
    if (!st) {
      for (i = 0; i < n * m; ++i) printf("%a %a\n", re[i], im[i]);
      /* the single-point entry agrees with the sweep, bit for bit */
      if (n > 0) {
        double r1[UP_N_OUTPUTS * UP_N_INPUTS], i1[UP_N_OUTPUTS * UP_N_INPUTS];
        if ((mode == 0 ? NAME_eval_full(f[n - 1], p, r1, i1) : NAME_eval(f[n - 1], p, r1, i1))) return 4;
        for (k = 0; k < m; ++k)
          if (memcmp(&r1[k], &re[(n - 1) * m + k], sizeof(double))
              || memcmp(&i1[k], &im[(n - 1) * m + k], sizeof(double)))
            return 5;
      }
    }
    free(p); free(f); free(re); free(im);
  }
  fprintf(stderr, "%s %s %s %s\n", NAME_parameter_names[0], NAME_output_names[0], NAME_input_names[0],
          NAME_status_message(UP_ERR_SLACK));
  return 0;
}
"""


def _cc(*args):
    """Run ``cc`` with :data:`STRICT`; a warning fails the test with the compiler's message."""
    res = subprocess.run(["cc", *STRICT, *map(str, args)], capture_output=True, text=True)
    assert res.returncode == 0 and not res.stderr, res.stderr


def _build(c_path, name, tmp_path, opt="-O2"):
    """The generated evaluator linked with :data:`MAIN_C`; returns the program."""
    main = tmp_path / f"main_{name}.c"
    main.write_text(MAIN_C.replace("NAME", name).replace("UP", name.upper()))
    exe = tmp_path / f"prog_{name}"
    _cc(opt, "-I", c_path.parent, main, c_path, "-o", exe, "-lm")
    return exe


def _hex(text):
    return float.fromhex(text.replace("-nan", "nan"))


class Program:
    """A generated evaluator linked with :data:`MAIN_C`: the executable and the entries of ``H`` per point."""

    def __init__(self, exe, n_entries):
        self.exe = exe
        self.n_entries = n_entries

    def run(self, cases):
        """Run ``cases`` ``[(mode, values, f or None)]``; returns ``([(status, data)], stderr words)``.

        ``data`` is the complex ``H`` (flat) of modes 0 and 1, the vector of mode 2 (``None`` on a nonzero
        status).
        """
        text = []
        for mode, values, f in cases:
            line = f"{mode} " + " ".join(repr(float(v)) for v in values)
            if mode != 2:
                line += f" {len(f)} " + " ".join(repr(float(x)) for x in f)
            text.append(line)
        res = subprocess.run([str(self.exe)], input="\n".join(text) + "\n", capture_output=True, text=True)
        assert res.returncode == 0, (res.returncode, res.stderr)
        words = res.stdout.split()
        out, k = [], 0
        for mode, _values, f in cases:
            assert words[k] == "status"
            status = int(words[k + 1])
            k += 2
            data = None
            if status == 0:
                if mode == 2:
                    n = (words.index("status", k) if "status" in words[k:] else len(words)) - k
                else:
                    n = 2 * len(f) * self.n_entries
                vals = np.array([_hex(w) for w in words[k:k + n]])
                k += n
                data = vals if mode == 2 else vals[0::2] + 1j * vals[1::2]
            out.append((status, data))
        return out, res.stderr.split()

    def sweep(self, values, f, full=True):
        """``H`` (flat) at the frequencies ``f``: at a full vector, or at the independent parameters."""
        [(status, H)], _ = self.run([(0 if full else 1, values, f)])
        assert status == 0
        return H


def _generate(source, tmp, name, outputs=None, inputs=None, defaults=True, opt="-O2"):
    """``(c_path, Program)``: the C of ``source`` (a model or an assembly) linked with :data:`MAIN_C`."""
    model = source if isinstance(source, e2esus.Model) else None
    dv = _independent(model) if model is not None and defaults else None
    c_path, _ = write_standalone_c(source, tmp / "gen", name, source=f"{name}.toml", outputs=outputs, inputs=inputs,
                                   defaults=dv)
    asm = (model.assembly if model is not None else source).for_numerics()
    n_out = len(outputs) if outputs is not None else len(asm.outputs)
    n_in = len(inputs) if inputs is not None else len(asm.inputs)
    return c_path, Program(_build(c_path, name, tmp, opt), n_out * n_in)


def _independent(model, params=None):
    """The model's independent parameter values (with ``params``), in the order of the C's ``params``."""
    vals = model.parameter_values_for(params)
    return [vals[k] for k in model.parameter_names]


def test_standalone_c_matches_python(tmp_path):
    """An assembly (no model): its parameters are the C's; bit for bit the kernel evaluator's."""
    asm, _ = chain_assembly(3)
    num = asm.for_numerics()
    values = chain_values(3, gamma_over_rho=5.0)
    f = np.logspace(-1, np.log10(2000.0), 60)
    c_path, exe = _generate(asm, tmp_path, "chain3", outputs=["mass3.x", "mass1.x"])
    h_path = c_path.with_suffix(".h")
    assert c_path.exists() and h_path.exists()
    header = h_path.read_text()
    assert "row-major (output, input)" in header and "m1, m2, m3" in header and "Hz" in header
    assert "casadi" not in header.lower().split("generated by")[0]  # no runtime needed
    assert "default_params" not in header
    [(st, got), (st1, got1)], names = exe.run([(0, values, f), (1, values, f)])
    assert st == st1 == 0 and np.array_equal(got, got1)         # no derived quantities: the same vector
    got = got.reshape(f.size, 2, len(asm.inputs))
    assert names[:3] == ["m1", "mass3.x", "top.x"]
    kernel = KernelStructure(num, source="chain3").evaluator([2, 0])(f, values)
    assert np.array_equal(got, kernel)
    py = build_evaluator(num, "compiled", outputs=["mass3.x", "mass1.x"])(f, values)
    # the unrolled evaluator: another operation order (measured 1.1e-14, above the 1e-14 of the unrolled C)
    assert normwise(got, py).max() <= 1e-13
    ref = numpy_reference(asm, f, values)
    full = build_evaluator(num, "compiled")(f, values)
    check_against_numpy(full, ref, asm, f, values)       # the evaluator the C program was checked against
    assert normwise(full[:, [2, 0]], got).max() <= 1e-13


# -- the model files, generated as ``e2esus codegen`` does (from the model) ------------------
#: parameters that make each model undamped
UNDAMPED = {"double_pendulum": {"gamma_over_rho": 0.0},
            "aligo_quad": {"phi_steel": 0.0, "phi_silica": 0.0}}
#: normwise error at 1 Hz against 40 digits that the double-precision evaluation of the
#: conditioned form achieves (measured 2e-16 and 1.5e-14 for the unrolled evaluator, 8.5e-16 and 5.2e-15 here)
EXACT_AT_1HZ = {"double_pendulum": 1e-15, "aligo_quad": 1e-13}


@pytest.fixture(scope="module", params=sorted(UNDAMPED))
def generated(request, tmp_path_factory):
    """``(model, program)``: the model file's C evaluator, linked with :data:`MAIN_C`."""
    name = request.param
    model = e2esus.load_model(str(ROOT / "models" / f"{name}.toml"))
    tmp = tmp_path_factory.mktemp(name)
    _, exe = _generate(model, tmp, name)
    return model, exe


def _response(generated, f, params=None):
    model, exe = generated
    got = exe.sweep(_independent(model, params), f, full=False)
    return got.reshape(len(f), len(model.outputs), len(model.inputs))


def _kernel(model):
    return KernelStructure(model.assembly.for_numerics(), source=model.name).evaluator()


def test_agrees_with_the_in_process_evaluator(generated):
    """The kernel evaluator's bits, 0.1 Hz - 1 kHz; the unrolled one's to rounding; at 1 Hz as close to 40 digits."""
    model, _ = generated
    got = _response(generated, FREQS)
    assert np.array_equal(got, _kernel(model)(FREQS, model.parameter_vector()))
    py = model.frequency_response(FREQS, backend="compiled")
    assert normwise(got, py).max() <= 1e-14             # measured 1.2e-15 and 1.1e-15
    k = int(np.flatnonzero(FREQS == 1.0)[0])
    exact = _to_np(mpmath_reference(model.assembly, 1.0, model.parameter_vector(),
                                    list(range(len(model.inputs))), dps=40))
    assert normwise(got[k], exact) <= EXACT_AT_1HZ[model.name]
    assert normwise(py[k], exact) <= EXACT_AT_1HZ[model.name]


def test_undamped_response_is_real_as_in_process(generated):
    """Undamped, ``H`` is real: the imaginary parts are those of the in-process evaluator (rounding), and
    the in-process kernel evaluator's bit for bit."""
    model, _ = generated
    params = UNDAMPED[model.name]
    got = _response(generated, FREQS, params)
    assert np.array_equal(got, _kernel(model)(FREQS, model.parameter_vector(params)))
    py = model.frequency_response(FREQS, backend="compiled", params=params)
    exact_zero = py.imag == 0
    assert exact_zero.any()
    assert np.all(got.imag[exact_zero] == 0)
    assert np.all(np.abs(got.imag) <= np.abs(py.imag) + np.finfo(float).eps * np.abs(py))


@pytest.mark.parametrize("defaults", [False, True])
def test_generated_c_compiles_without_warnings(tmp_path, defaults):
    """The translation unit alone, optimised and not: ``-std=c99 -Wall -Wextra -Werror`` is silent."""
    model = e2esus.load_model(str(ROOT / "models" / "double_pendulum.toml"))
    c_path, h_path = write_standalone_c(model, tmp_path, "dp", defaults=_independent(model) if defaults else None)
    assert ("dp_default_params" in h_path.read_text()) == defaults
    for opt in ("-O0", "-O2"):
        _cc(opt, "-c", c_path, "-o", tmp_path / f"dp{opt}.o")


def test_fast_math_is_refused(tmp_path):
    """``-ffast-math`` would reorder and contract the arithmetic: the file stops the build."""
    model = e2esus.load_model(str(ROOT / "models" / "simple_pendulum.toml"))
    c_path, _ = write_standalone_c(model, tmp_path, "sp")
    res = subprocess.run(["cc", *STRICT, "-ffast-math", "-c", str(c_path), "-o", str(tmp_path / "sp.o")],
                         capture_output=True, text=True)
    assert res.returncode != 0 and "-ffast-math" in res.stderr


def test_joint_and_numeric_forms_give_the_same_code(tmp_path):
    """``write_standalone_c`` generates from the numeric form whichever form it is given."""
    model = e2esus.load_model(str(ROOT / "models" / "double_pendulum.toml"))
    assert model.assembly.conditioned is not None
    joint, _ = write_standalone_c(model.assembly, tmp_path / "a", "dp")
    numeric, _ = write_standalone_c(model.assembly.for_numerics(), tmp_path / "b", "dp")
    assert joint.read_text() == numeric.read_text()


# -- independent parameters: the derived quantities and the statics in C ----------------------
#: a 1-D chain with derived quantities: the lengths, masses and wire radius follow from others
DERIVED_1D = """
[model]
name = "derived_chain"
connect = [["wire1.top", "top"], ["wire1.bottom", "mass1"], ["wire2.top", "mass1"], ["wire2.bottom", "mass2"]]
outputs = ["mass1.x", "mass2.x"]

[parameters]
total_length = 1.7      # m
split = 0.45            # of the length, upper wire
m_total = 1040.0        # kg
mass_ratio = 0.19       # m1 / m_total
wire_diameter = 3.5e-3  # m
wire_density = 8.0e3    # kg/m^3
gamma_over_rho = 0.5    # 1/s
g = 9.81                # m/s^2

[derived]
l1 = "total_length*split"
l2 = "total_length - l1"
m1 = "m_total*mass_ratio"
m2 = "m_total - m1"
wire_radius = "wire_diameter/2"

[[elements]]
name = "top"
type = "displacement"

[[elements]]
name = "wire1"
type = "wire"
length = "l1"
radius = "wire_radius"
density = "wire_density"
gamma_over_rho = "gamma_over_rho"

[[elements]]
name = "mass1"
type = "mass"
mass = "m1"
force = "force1"

[[elements]]
name = "wire2"
type = "wire"
length = "l2"
radius = "wire_radius"
density = "wire_density"
gamma_over_rho = "gamma_over_rho"

[[elements]]
name = "mass2"
type = "mass"
mass = "m2"
force = "force2"
"""

#: the response frequencies of the per-parameter comparisons (Hz)
STEP_FREQS = np.logspace(-1, 3, 23)
#: the largest relative normwise difference between the C and Python at ``with_params`` (measured: 0 for
#: cella_chain, whose vector the C copies, and for the derived chain, whose derived values agree bit for bit;
#: 6.5e-12 for the 3-D quad, whose tensions numpy's lstsq gives to 3e-12 and the C's refined KKT solve to
#: 3e-15 of a 50-digit solve)
STEP_TOL = 1e-10


@pytest.fixture(scope="module", params=["cella_chain", "derived_chain", "aligo_quad_3d"])
def independent(request, tmp_path_factory):
    """``(model, kernel evaluator, program)``: every output and input of the model, from its independent parameters."""
    name = request.param
    tmp = tmp_path_factory.mktemp(name)
    if name == "derived_chain":
        path = tmp / "derived_chain.toml"
        path.write_text(DERIVED_1D)
        model = e2esus.load_model(str(path))
    else:
        model = e2esus.load_model(str(ROOT / "models" / f"{name}.toml"))
    _, exe = _generate(model, tmp, name)
    return model, _kernel(model), exe


def _vector_close(model, vec, pv, rtol=1e-10):
    """Whether the C's parameter vector ``vec`` is Python's ``pv`` within ``rtol`` of each quantity's scale.

    The scale of an entry is the largest magnitude among the entries of its kind (its name without the
    trailing digits: a body's restoring matrix ``top_D11 ... top_D33``): an entry that is zero exactly
    (``D12`` of a symmetric body) is rounding noise of that size in either, of either sign.
    """
    names = [re.sub(r"\d+$", "", str(p)) for p in model.assembly.parameters]
    scale = {}
    for n, v in zip(names, pv):
        scale[n] = max(scale.get(n, 0.0), abs(v))
    tol = rtol * np.array([scale[n] for n in names])
    return len(vec) == len(pv) and bool(np.all(np.abs(vec - pv) <= tol))


def _stepped(model, name):
    v = model.parameter_values_for()[name]
    return v * 1.01 if v != 0 else 1e-3      # a loss that is off by default is switched on


def test_bit_identical_to_the_kernel_at_the_full_vector(independent):
    """At the model's full vector, 0.1 Hz - 1 kHz and extreme frequencies (NaN there, as in process): the same
    bits; the vector the C computes from the independent parameters is Python's to rounding."""
    model, ev, exe = independent
    f = np.concatenate([FREQS, EXTREME])
    pv = model.parameter_vector()
    [(st, got), (st1, vec)], _ = exe.run([(0, pv, f), (2, _independent(model), None)])
    assert st == st1 == 0
    want = ev(f, pv)
    assert np.array_equal(got.reshape(want.shape).view(float), want.view(float), equal_nan=True)
    assert _vector_close(model, vec, pv)


#: masses that make the fast reciprocals of cella_chain leave the safe range at most frequencies
HEAVY = 1e155


def test_points_recomputed_safe_are_bit_identical(independent):
    """Points the fast reciprocals flag (finite only through Smith's pivots) are recomputed as in process."""
    model, ev, exe = independent
    if model.name != "cella_chain":
        pytest.skip("cella_chain's masses x 1e155 flag most points")
    f = np.logspace(-6, 9, 31)
    names = [str(p) for p in model.assembly.parameters]
    pv = np.array([v * HEAVY if n.startswith("m") else v for n, v in zip(names, model.parameter_vector())])
    want = ev(f, pv)
    cf, _ = ev.structure.prep(pv)
    fast, bad = np.empty((len(f), len(ev.program.out_slot), 2)), np.zeros(len(f), dtype=np.intc)
    ev._run(np.ascontiguousarray(f), cf, "fast", fast, bad)        # the fast pass alone, with its flags
    flagged = bad != 0
    assert flagged.sum() >= 10 and not np.isfinite(fast[flagged]).all() and np.isfinite(want).all()
    got = exe.sweep(pv, f)
    assert np.array_equal(got.reshape(want.shape), want)


def test_each_independent_parameter_changed_by_one_percent(independent):
    """Every independent parameter in turn +1 %: the C's derived quantities, tensions and restoring matrices
    follow, and its response is Python's at ``model.with_params`` (the in-process kernel at its vector)."""
    model, ev, exe = independent
    names = model.parameter_names
    cases, refs = [], []
    for k in names:
        params = {k: _stepped(model, k)}
        stepped = model.with_params(**params)
        pv = stepped.parameter_vector()
        cases += [(1, _independent(model, params), STEP_FREQS), (2, _independent(model, params), None)]
        refs.append((pv, ev(STEP_FREQS, pv)))
    out, _ = exe.run(cases)
    worst = 0.0
    for k, (pv, want), (st, got), (st1, vec) in zip(names, refs, out[0::2], out[1::2]):
        assert st == st1 == 0, k
        assert _vector_close(model, vec, pv), k
        err = normwise(got.reshape(want.shape), want).max()
        worst = max(worst, err)
        assert err <= STEP_TOL, (k, err)
    # the change reached the response (the tensions follow a mass: not a stale copy of the nominal vector)
    nominal = ev(STEP_FREQS, model.parameter_vector())
    assert any(normwise(want, nominal).max() > 1e-6 for _, want in refs)
    print(f"{model.name}: worst relative normwise difference {worst:.2e}")


def test_statics_follow_a_mass(independent):
    """Changing one mass in the C changes the tensions it computes (3-D quad) and so the response."""
    model, ev, exe = independent
    if model.name != "aligo_quad_3d":
        pytest.skip("the 3-D quad has statics")
    params = {"m_tm": model.parameter_values_for()["m_tm"] * 1.01}
    [(st, vec)], _ = exe.run([(2, _independent(model, params), None)])
    names = [str(s) for s in model.assembly.parameters]
    nominal = model.parameter_vector()
    k = names.index("w4_xp_yp_tension")
    assert st == 0 and vec[k] > nominal[k] * 1.009


def test_an_impossible_parameter_set_is_a_status(independent):
    """A derived quantity that is not finite, or a wire that would push, is a nonzero status, not numbers."""
    model, ev, exe = independent
    if model.name == "cella_chain":
        pytest.skip("nothing computed from its parameters")
    cases = [(2, _independent(model), None)]
    vals = model.parameter_values_for()
    if model.name == "derived_chain":
        bad = {"wire_diameter": float("inf")}                       # its radius is not finite
        expect = [0, -1]
    else:
        bad = {"l1": 0.1}                         # shorter than its horizontal offset: sqrt of a negative
        cases.append((2, [bad.get(k, vals[k]) for k in model.parameter_names], None))
        bad = {"m_tm": -vals["m_tm"]}             # the test mass pulls up: its fibres would have to push
        expect = [0, -1, -4]
    cases.append((2, [bad.get(k, vals[k]) for k in model.parameter_names], None))
    out, words = exe.run(cases)
    assert [st for st, _ in out] == expect
    assert " ".join(words).endswith("a wire would have to push (or is slack) at these parameter values")


# -- command line ----------------------------------------------------------------------------
def test_codegen_command_line(tmp_path, capsys):
    from e2esus.cli import main as cli_main

    out = tmp_path / "cg"
    status = cli_main(["codegen", str(ROOT / "models" / "cella_chain.toml"), "--out", str(out),
                       "--input", "top.x", "--name", "cella"])
    assert status == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(out / "cella.c"), str(out / "cella.h")]
    model = e2esus.load_model(str(ROOT / "models" / "cella_chain.toml"))
    f = np.array([0.1, 0.45, 1.0, 3.0, 120.0, 1999.0])
    exe = Program(_build(out / "cella.c", "cella", tmp_path), len(model.outputs))
    got = exe.sweep(_independent(model), f, full=False)
    py = model.frequency_response(f, inputs=["top.x"], backend="compiled")
    assert normwise(got.reshape(py.shape), py).max() <= 1e-14
    ref = model.frequency_response(f, inputs=["top.x"], backend="numpy")
    assert normwise(got.reshape(ref.shape), ref).max() <= 1e-9  # no point close to a pole here
    header = (out / "cella.h").read_text()
    assert "cella_default_params" in header and "cella_sweep_full" in header


def test_codegen_bad_model_exits_2(tmp_path, capsys):
    from e2esus.cli import main as cli_main

    bad = tmp_path / "bad.toml"
    bad.write_text("[model]\nname = 'x'\n")
    assert cli_main(["codegen", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and len(err.strip().splitlines()) == 1
