"""The figures of the note LIGO-T990014 ("A formalism for simulating the SEI/SUS system", the E2E formalism e2esus implements), recomputed with the note's parameters.

:func:`build_figures` writes one PNG per figure and an ``index.html`` that
shows each with its caption.  Every figure is computed first (a
:class:`~e2esus.response.FrequencyResponse` from a model file of the
``models`` directory), then drawn with :mod:`e2esus.plot`.  Frequency grids
are log-spaced and refined around every resonance found by the mode finder,
so that narrow violin resonances and their neighbouring anti-resonances are
resolved.

Where the note's captions leave the content open (Figs. 6-10 only say
"transfer function for two stage pendulum"), the choice made is stated in
the caption written to the index.
"""

from __future__ import annotations

import html
import os
import pathlib
from dataclasses import dataclass
from importlib.resources import files

import numpy as np

from .analysis.grid import resonance_grid
from .errors import BackendError, ModelError

__all__ = ["FIGURES", "FigureSpec", "build_figures", "resonance_grid", "default_models_dir"]


def default_models_dir():
    """The directory of the models shipped with the package (``e2esus/models``)."""
    return pathlib.Path(str(files("e2esus") / "models"))


@dataclass
class FigureSpec:
    """One figure: note's figure number, caption, and the function drawing it from a ``_Context``."""

    number: str
    caption: str
    draw: object
    needs: tuple = ()


class _Context:
    def __init__(self, models_dir, backend="compiled", reporter=None):
        self.models_dir = pathlib.Path(models_dir)
        self.backend = backend
        self.reporter = reporter
        self._models, self._modes = {}, {}

    def has(self, name):
        return (self.models_dir / f"{name}.toml").exists()

    def model(self, name):
        if name not in self._models:
            from .modelfile import load_model

            path = self.models_dir / f"{name}.toml"
            if not path.exists():
                raise ModelError(str(path), "figures", "model file not found")
            self._models[name] = load_model(str(path))
        return self._models[name]

    def modes(self, name, fmin, fmax, params):
        key = (name, fmin, fmax, tuple(sorted(params.items())))
        if key not in self._modes:
            self._modes[key] = self.model(name).modes(fmin, fmax, params=params, shapes=False)
        return self._modes[key]

    def sweep(self, name, fmin, fmax, params, outputs=None, inputs=None, n=3000, f=None, xscale="log"):
        m = self.model(name)
        if f is None:
            modes = self.modes(name, fmin, fmax, params)
            f = resonance_grid(fmin, fmax, n, modes) if xscale == "log" else np.unique(
                np.concatenate([np.linspace(fmin, fmax, n), resonance_grid(fmin, fmax, 2, modes, n_local=400)]))
        try:
            return m.sweep(f, outputs=outputs, inputs=inputs, backend=self.backend, params=params)
        except BackendError:
            self.backend = "numpy"
            return m.sweep(f, outputs=outputs, inputs=inputs, backend="numpy", params=params)


def _pyplot():
    from .plot import pyplot as p

    return p()


def _clip_y(ax, lo_floor=1e-300, decades=14):
    """Keep a log axis to at most ``decades`` decades below its top."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(max(lo, hi / 10**decades, lo_floor), hi)


def _annotate_params(ax, text):
    ax.text(0.01, 0.02, text, transform=ax.transAxes, fontsize=8, va="bottom", ha="left",
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})


def _stacked_bobs(r, bobs, title, decades, suptitle, height):
    """One signed plot of ``top.x -> mass<bob>.x`` per bob, stacked; ``title`` formats ``{bob}``."""
    from .plot import signed_plot

    plt = _pyplot()
    fig, axes = plt.subplots(len(bobs), 1, sharex=True, figsize=(8, height), constrained_layout=True)
    for a, bob in zip(axes, bobs):
        signed_plot(r, pairs=[(f"mass{bob}.x", "top.x")], ax=a, title=title.format(bob=bob))
        _clip_y(a, decades=decades)
        a.set_xlabel("")
    axes[-1].set_xlabel("frequency [Hz]")
    fig.suptitle(suptitle)
    return fig


# -- simple pendulum (note II A) ------------------------------------------------
def _fig2(ctx):
    from .plot import bode_plot

    r = ctx.sweep("simple_pendulum", 0.1, 1000.0, {"gamma_over_rho": 1.0}, ["mass1.x"], ["top.x"])
    p = bode_plot(r, title="Fig. 2: simple pendulum, X_s -> X_b, gamma/rho = 1.0 1/s",
                  label_fmt="{output} / {input}")
    for ax in p.magnitude_axes:
        _clip_y(ax)
    _annotate_params(p.axes[0], "m = 223 kg, l = 1 m, r = 2 mm, wire density 8000 kg/m^3")
    return p.figure


def _fig3(ctx):
    from .plot import bode_plot

    r = ctx.sweep("simple_pendulum", 0.1, 1000.0, {"gamma_over_rho": 0.01}, ["mass1.x"], ["force1.x"])
    p = bode_plot(r, title="Fig. 3: simple pendulum, F -> X_b, gamma/rho = 0.01 1/s")
    _annotate_params(p.axes[0], "m = 223 kg, l = 1 m, r = 2 mm, wire density 8000 kg/m^3")
    return p.figure


def _fig4(ctx):
    from .plot import bode_plot

    params = {"gamma_over_rho": 0.01}
    modes = ctx.modes("simple_pendulum", 10.0, 100.0, params)
    f1 = modes[0].frequency
    r = ctx.sweep("simple_pendulum", f1 - 0.02, f1 + 0.02, params, ["mass1.x"], ["force1.x"], n=1500,
                  xscale="linear")
    p = bode_plot(r, title=f"Fig. 4: F -> X_b near the first violin mode ({f1:.4f} Hz), gamma/rho = 0.01 1/s",
                  xscale="linear")
    for a in p.axes:
        a.ticklabel_format(axis="x", useOffset=False, style="plain")
    m = ctx.model("simple_pendulum")
    sub = {m.symbols[k]: v for k, v in m.parameter_values.items()}
    ff = float(m.element("wire1").violin_frequency(1).xreplace(sub))
    for a in p.axes:
        a.axvline(ff, color="0.5", ls=":", lw=0.8)
    p.axes[0].text(ff, p.axes[0].get_ylim()[1], " a/(2l)", color="0.4", fontsize=8, va="top")
    return p.figure


# -- double pendulum (note II B) -------------------------------------------------
def _dp_bode(ctx, bob, number):
    from .plot import bode_plot

    r = ctx.sweep("double_pendulum", 0.1, 1000.0, {"gamma_over_rho": 1.0}, [f"mass{bob}.x"], ["top.x"])
    p = bode_plot(r, title=f"Fig. {number}: two-stage pendulum, bob {bob}, x_s -> x_{bob}, gamma/rho = 1.0 1/s")
    for ax in p.magnitude_axes:
        _clip_y(ax)
    _annotate_params(p.axes[0], "m1 = 142 kg, m2 = 898 kg, l1 = l2 = 1 m, r = 1.75 mm")
    return p.figure


def _fig8(ctx):
    r = ctx.sweep("double_pendulum", 0.1, 1000.0, {"gamma_over_rho": 0.0}, ["mass1.x", "mass2.x"], ["top.x"])
    return _stacked_bobs(r, (1, 2), "bob {bob}: x_s -> x_{bob}", 30,
                         "Fig. 8: two-stage pendulum, gamma = 0 (cyan where H < 0)", height=7)


def _dp_error(ctx, bob, number):
    from .plot import error_plot, signed_plot

    plt = _pyplot()
    r = ctx.sweep("double_pendulum", 0.1, 1000.0, {"gamma_over_rho": 0.0}, [f"mass{bob}.x"], ["top.x"])
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5), gridspec_kw={"height_ratios": [2, 1]},
                                 constrained_layout=True)
    p = signed_plot(r, ax=a1, title=f"Fig. {number}: stage {bob} of a two-stage chain, gamma = 0")
    _clip_y(a1)
    e = error_plot(r, ax=a2, title=f"|Im H / Re H| ({ctx.backend} backend): H should be real")
    _clip_y(a2, decades=12)
    if not any(np.isfinite(ln.get_ydata()).any() for ln in e.lines.values()):
        a2.text(0.5, 0.5, "Im H = 0 exactly at every frequency", transform=a2.transAxes, ha="center")
        a2.set_yscale("linear")
    a1.set_xlabel("")
    del p
    return fig


# -- nine-stage chain (note II B) --------------------------------------------------
_CHAIN_BAND = (0.1, 1000.0)


def _chain_resp(ctx):
    return ctx.sweep("cella_chain", *_CHAIN_BAND, {"gamma_over_rho": 0.0}, None, ["top.x"], n=4000)


def _chain_bob(ctx, bob, number):
    from .plot import signed_plot

    r = _chain_resp(ctx)
    p = signed_plot(r, pairs=[(f"mass{bob}.x", "top.x")], phase=True,
                    title=f"Fig. {number}: nine-stage chain, bob {bob}, top.x -> mass{bob}.x, gamma = 0")
    _clip_y(p.axes[0], decades=80)
    return p.figure


def _fig17(ctx):
    return _stacked_bobs(_chain_resp(ctx), (7, 8, 9), "bob {bob}: top.x -> mass{bob}.x", 80,
                         "Fig. 17: nine-stage chain, bobs 7, 8 and 9, gamma = 0", height=9)


def _fig18(ctx):
    from .plot import signed_plot

    params = {"gamma_over_rho": 0.0}
    f = resonance_grid(100.0, 700.0, 3000, ctx.modes("cella_chain", 100.0, 700.0, params))
    r = ctx.sweep("cella_chain", 100.0, 700.0, params, ["mass9.x"], ["top.x"], f=f)
    p = signed_plot(r, phase=True, title="Fig. 18: last stage (bob 9), zoom on 100-700 Hz, gamma = 0")
    _clip_y(p.axes[0], decades=80)
    return p.figure


def _fig19(ctx):
    from .plot import structure_plot

    m = ctx.model("cella_chain")
    kinds = {e.name: (None if e.kind == "displacement" else e.kind) for e in m.elements}
    p = structure_plot(m.assembly, title="Fig. 19: structure of T, nine-stage chain", element_kinds=kinds)
    return p.figure


# -- LOS mirror (appendix D) ----------------------------------------------------------
def _los_drive(ctx, number, outputs, weights, title, band=(0.1, 1000.0)):
    from .plot import bode_plot
    from .response import FrequencyResponse

    m = ctx.model("los_mirror")
    ins = list(weights)
    modes = ctx.modes("los_mirror", *band, {})
    f = resonance_grid(*band, 3000, modes)
    r = ctx.sweep("los_mirror", *band, {}, outputs, ins, f=f)
    w = np.array([weights[i] for i in ins], dtype=float)
    H = np.einsum("fpm,m->fp", r.H, w)[:, :, None]
    name = " ".join(f"{'+' if v > 0 else '-'}{abs(v):g} {k}" for k, v in weights.items()).lstrip("+")
    resp = FrequencyResponse(f=r.f, H=H, outputs=r.outputs, inputs=[name], output_units=r.output_units,
                             input_units=["m"], parameters=r.parameters, model=m.name)
    p = bode_plot(resp, title=f"Fig. {number}: {title}")
    for ax in p.magnitude_axes:
        _clip_y(ax)
    return p.figure


def _los(number, outputs, weights, title):
    return lambda ctx: _los_drive(ctx, number, outputs, weights, title)


_X = {"susp1.x": 1.0, "susp2.x": 1.0}

#: the figures of the note that :func:`build_figures` draws, in order: number, caption (what the note says
#: about the figure, with the choices made where it leaves them open) and the drawing function
#:
#: :meta hide-value:
FIGURES = [
    FigureSpec("2", "The modulus (and phase) of the X_s(s) to X_b(s) transfer function for gamma/rho = 1.0 "
               "(simple pendulum: m = 223 kg, l = 1 m, wire radius 2 mm, density 8000 kg/m^3).", _fig2),
    FigureSpec("3", "The modulus (and phase) of the F(s) to X_b(s) transfer function for gamma/rho = 0.01: "
               "the violin resonances appear as closely spaced pole-zero pairs and are highly suppressed.", _fig3),
    FigureSpec("4", "The modulus of the F(s) to X_b(s) transfer function around the first violin mode for "
               "gamma/rho = 0.01 (linear frequency axis; dotted: the wire's fixed-fixed frequency a/(2l), "
               "which is the anti-resonance).", _fig4),
    FigureSpec("6", "Transfer function for a two-stage pendulum: bob 1, x_s -> x_1, gamma/rho = 1.0 "
               "(m1 = 142 kg, m2 = 898 kg, l1 = l2 = 1 m, wire radius 1.75 mm, density 8000 kg/m^3).",
               lambda c: _dp_bode(c, 1, "6")),
    FigureSpec("7", "Transfer function for a two-stage pendulum: bob 2, x_s -> x_2, gamma/rho = 1.0.",
               lambda c: _dp_bode(c, 2, "7")),
    FigureSpec("8", "Transfer functions for a two-stage pendulum, both bobs, gamma = 0: the response is real; "
               "|H| is drawn in colour where H > 0 and in cyan where H < 0.", _fig8),
    FigureSpec("9", "Transfer function for the first stage of a two-stage chain, gamma = 0 (signed view), and "
               "the ratio |Im H / Re H|, which is zero in exact arithmetic: the error incurred in practice.",
               lambda c: _dp_error(c, 1, "9")),
    FigureSpec("10", "Transfer function for the second stage of a two-stage chain, gamma = 0 (signed view), and "
               "|Im H / Re H|.", lambda c: _dp_error(c, 2, "10")),
    *[FigureSpec(str(10 + k), f"Nine-stage chain (note's table, steel wires), bob {k}: top.x -> mass{k}.x, "
                 "gamma = 0. The transfer function is negative in the segments shown in cyan.",
                 (lambda k: (lambda c: _chain_bob(c, k, str(10 + k))))(k)) for k in range(1, 7)],
    FigureSpec("17", "Nine-stage chain, bobs 7, 8 and 9 (gamma = 0, cyan where negative).", _fig17),
    FigureSpec("18", "Zoomed-in view of the last stage transfer function (bob 9, 100-700 Hz, gamma = 0): "
               "violin modes of all nine wires; wire 9's first violin mode is near 542 Hz.", _fig18),
    FigureSpec("19", "The structure of T for the nine-stage chain. Rows and columns are the reactions of the joints, "
               "labelled by the two ports they join (the first is the suspension point's reaction G of eq. 16, "
               "kept as an unknown here); each nonzero entry is coloured by the kind of element it comes from "
               "(a diagonal entry of a wire-mass joint holds both the wire's and the mass's accelerance). "
               "Most of the matrix is zero: T is tridiagonal for a chain.", _fig19),
    FigureSpec("23", "X motion of the mirror centre of mass when the suspension points are moved in phase and with "
               "equal amplitudes in X: T_CM(1,1) + T_CM(1,4). The Y and Z responses vanish.",
               _los("23", ["mirror.x"], _X, "mirror X, common X drive of both suspension points"), ("los_mirror",)),
    FigureSpec("24", "Pitch motion T_rot(2,1) + T_rot(2,4) for the same suspension-point displacements as Fig. 23.",
               _los("24", ["mirror.pitch"], _X, "mirror pitch, common X drive"), ("los_mirror",)),
    FigureSpec("25", "Yaw and roll motion for the same drive as Fig. 23 (ideally zero: no coupling to roll and yaw). "
               "Here both vanish to rounding: yaw is at the 1e-14 rad/m rounding level (noise, also in the phase) "
               "and roll is exactly zero, so it has no points on the log axis.",
               _los("25", ["mirror.yaw", "mirror.roll"], _X, "mirror yaw and roll, common X drive"),
               ("los_mirror",)),
    FigureSpec("26", "X, pitch and yaw of the mirror when the suspension points move in X out of phase with relative "
               "amplitude 1:2: T(.,1) - 2 T(.,4). Note the change of the low-frequency level.",
               _los("26", ["mirror.x", "mirror.pitch", "mirror.yaw"], {"susp1.x": 1.0, "susp2.x": -2.0},
                    "X drive 1 : -2"), ("los_mirror",)),
    FigureSpec("27", "Z motion of the centre of mass, suspension points moved in phase with equal amplitude in Z: "
               "T_CM(3,3) + T_CM(3,6).",
               _los("27", ["mirror.z"], {"susp1.z": 1.0, "susp2.z": 1.0}, "mirror Z, common Z drive"),
               ("los_mirror",)),
    FigureSpec("28", "Y motion of the centre of mass, suspension points moved out of phase with equal amplitudes in Z: "
               "T_CM(2,3) - T_CM(2,6).",
               _los("28", ["mirror.y"], {"susp1.z": 1.0, "susp2.z": -1.0}, "mirror Y, differential Z drive"),
               ("los_mirror",)),
    FigureSpec("29", "Roll for the same motion of the suspension points as Fig. 28: T_rot(1,3) - T_rot(1,6).",
               _los("29", ["mirror.roll"], {"susp1.z": 1.0, "susp2.z": -1.0}, "mirror roll, differential Z drive"),
               ("los_mirror",)),
    FigureSpec("30", "Z motion of the centre of mass, suspension points moved out of phase with equal amplitudes in Y: "
               "T_CM(3,2) - T_CM(3,5). All other motions are zero.",
               _los("30", ["mirror.z"], {"susp1.y": 1.0, "susp2.y": -1.0}, "mirror Z, differential Y drive"),
               ("los_mirror",)),
]


def build_figures(out, only=None, models_dir=None, backend="compiled", reporter=None, dpi=110):
    """Draw the note's figures (LIGO-T990014) into ``out`` and write ``out/index.html``.

    Parameters
    ----------
    out : str or Path
        Output directory (created).
    only : list of str, optional
        Figure numbers to draw (default all).
    models_dir : str or Path, optional
        Directory of the model files (default :func:`default_models_dir`).
    backend : str
        Numeric backend of the sweeps (``"compiled"`` falls back to ``"numpy"``).
    reporter : Reporter, optional
        Progress display.
    dpi : int
        PNG resolution.

    Returns
    -------
    list of (str, str or None, str)
        ``(number, png path or None if skipped, caption or reason)``.
    """
    from .plot import save_figure
    from .progress import Reporter
    from .response import atomic_write

    reporter = reporter or Reporter(enabled=False)
    out = pathlib.Path(out)
    if out.exists() and not out.is_dir():
        raise ModelError(str(out), "--out", "exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    ctx = _Context(models_dir or default_models_dir(), backend=backend, reporter=reporter)
    specs = FIGURES
    if only:
        known = {s.number for s in FIGURES}
        bad = [n for n in only if str(n) not in known]
        if bad:
            raise ModelError("figures", "--only", f"unknown figure(s) {', '.join(map(str, bad))} "
                             f"(known: {', '.join(s.number for s in FIGURES)})")
        specs = [s for s in FIGURES if s.number in {str(n) for n in only}]
    plt = _pyplot()
    done = []
    with reporter.bar("figures", len(specs)) as advance:
        for spec in specs:
            missing = [n for n in spec.needs if not ctx.has(n)]
            if missing:
                done.append((spec.number, None, f"skipped: model {', '.join(missing)} not found"))
                advance()
                continue
            fig = spec.draw(ctx)
            path = out / f"fig{int(spec.number):02d}.png"
            save_figure(fig, str(path), dpi=dpi)
            plt.close(fig)
            done.append((spec.number, str(path), spec.caption))
            advance()
    captions = {s.number: s.caption for s in FIGURES}
    rows = []
    for number, path, text in done:
        if path is None:
            rows.append(f"<section><h2>Fig. {html.escape(number)}</h2><p><em>{html.escape(text)}</em></p>"
                        f"<p>{html.escape(captions[number])}</p></section>")
        else:
            rows.append(f'<figure id="fig{number}"><img src="{os.path.basename(path)}" alt="Fig. {number}" '
                        f'width="880"><figcaption><b>Fig. {html.escape(number)}.</b> {html.escape(text)}'
                        "</figcaption></figure>")
    page = ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>e2esus: figures of LIGO-T990014</title>"
            "<style>body{font-family:sans-serif;max-width:920px;margin:auto}figure{margin:2em 0}"
            "figcaption{margin-top:.5em}</style></head><body>\n<h1>The figures of LIGO-T990014, recomputed</h1>\n"
            + "\n".join(rows) + "\n</body></html>\n")
    atomic_write(out / "index.html", lambda fh: fh.write(page))
    return done
