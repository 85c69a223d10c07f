"""Plots of computed responses (compute first, plot second).

Every function takes a :class:`~e2esus.response.FrequencyResponse`, never a
model: nothing here recomputes anything.  Each returns a small plot object
holding the figure, the axes and the lines, and accepts ``ax=`` to draw into
axes the user already has.  Without a display, matplotlib's Agg backend is
used.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

__all__ = ["BodePlot", "SignedPlot", "ErrorPlot", "StructurePlot", "bode_plot", "signed_plot", "error_plot",
           "structure_plot", "mark_modes", "save_figure"]


def _pyplot():
    import matplotlib

    if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@dataclass
class BodePlot:
    """Result of :func:`bode_plot`.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    axes : tuple of Axes
        ``(magnitude_axes, phase_axes)``.
    lines : dict
        ``{(output, input): (magnitude_line, phase_line)}``.
    """

    figure: object
    axes: tuple
    lines: dict = field(default_factory=dict)


def _unit_label(units):
    units = sorted(set(units))
    return units[0] if len(units) == 1 else ", ".join(units)


def bode_plot(resp, pairs=None, ax=None, title=None, label_fmt="{output} / {input}", xscale="log"):
    """Bode plot: log-log magnitude and phase (degrees) against frequency (Hz).

    Parameters
    ----------
    resp : FrequencyResponse
        The computed response.
    pairs : list of (str, str), optional
        ``(output, input)`` pairs to draw; default all.
    ax : (Axes, Axes), optional
        Magnitude and phase axes to draw into.
    title : str, optional
        Figure title (default: the model name).
    label_fmt : str
        Legend label format with ``{output}`` and ``{input}``.
    xscale : {"log", "linear"}
        Frequency axis scale (``"linear"`` for zooms on one resonance).

    Returns
    -------
    BodePlot
    """
    plt = _pyplot()
    if pairs is None:
        pairs = list(resp.pairs())
    if ax is None:
        fig, (axm, axp) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5),
                                       gridspec_kw={"height_ratios": [2, 1]}, constrained_layout=True)
    else:
        axm, axp = ax
        fig = axm.figure
    lines = {}
    units = []
    for out, inp in pairs:
        h = resp[out, inp]
        mag = np.abs(h)
        ok = mag > 0
        label = label_fmt.format(output=out, input=inp)
        (lm,) = axm.plot(resp.f[ok], mag[ok], label=label)
        ph = np.degrees(np.unwrap(np.angle(h)))
        (lp,) = axp.plot(resp.f, ph, color=lm.get_color(), label=label)
        lines[(out, inp)] = (lm, lp)
        units.append(resp.unit(out, inp))
    axm.set_yscale("log")
    axm.set_xscale(xscale)
    axp.set_xscale(xscale)
    axm.set_ylabel(f"magnitude [{_unit_label(units)}]")
    axp.set_ylabel("phase [deg]")
    axp.set_xlabel("frequency [Hz]")
    axm.grid(True, which="both", alpha=0.3)
    axp.grid(True, which="both", alpha=0.3)
    axm.set_xlim(resp.f.min(), resp.f.max())
    if len(pairs) <= 12:
        axm.legend(fontsize="small", ncol=1 if len(pairs) <= 6 else 2)
    axm.set_title(title if title is not None else resp.model)
    return BodePlot(figure=fig, axes=(axm, axp), lines=lines)


#: colour of the segments where a real response is negative (the seed's cyan)
NEGATIVE_COLOR = "#00b5e2"
_STYLES = ("-", "--", "-.", ":")


@dataclass
class SignedPlot:
    """Result of :func:`signed_plot`.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    axes : tuple of Axes
        ``(magnitude_axes,)`` or ``(magnitude_axes, phase_axes)``.
    lines : dict
        ``{(output, input): (positive_line, negative_line)}``; the positive
        line holds ``|Re H|`` where ``Re H > 0`` (NaN elsewhere), the
        negative line where ``Re H < 0``.
    sign_changes : dict
        ``{(output, input): frequencies (Hz)}`` of the sample intervals where
        the sign of ``Re H`` flips (geometric mid-points).
    """

    figure: object
    axes: tuple
    lines: dict = field(default_factory=dict)
    sign_changes: dict = field(default_factory=dict)


def _figure(ax, nrows, figsize, height_ratios=None):
    plt = _pyplot()
    if ax is None:
        kw = {"height_ratios": height_ratios} if height_ratios else {}
        fig, axes = plt.subplots(nrows, 1, sharex=True, figsize=figsize, gridspec_kw=kw, constrained_layout=True,
                                 squeeze=False)
        return fig, tuple(axes[:, 0])
    axes = tuple(ax) if isinstance(ax, (tuple, list)) else (ax,)
    if len(axes) != nrows:
        raise ValueError(f"expected {nrows} axes, got {len(axes)}")
    return axes[0].figure, axes


def signed_plot(resp, pairs=None, ax=None, title=None, phase=False, colors=None, negative_color=NEGATIVE_COLOR,
                label_fmt="{output} / {input}", xscale="log"):
    """Signed-magnitude view of a real (undamped) response.

    ``|Re H|`` on logarithmic axes; the segments where ``Re H < 0`` are drawn
    in a second colour (cyan, as in the seed's Figs. 11-18).  For an
    undamped model ``H(i omega)`` is real, so the sign carries the whole
    phase (0 or 180 degrees).

    Parameters
    ----------
    resp : FrequencyResponse
        The computed response (frequency in Hz).
    pairs : list of (str, str), optional
        ``(output, input)`` pairs; default all.
    ax : Axes or (Axes, Axes), optional
        Axes to draw into (two with ``phase=True``).
    title : str, optional
        Axes title (default: the model name).
    phase : bool
        Add a phase panel (degrees).
    colors : list of str, optional
        Colours of the positive segments, one per pair.
    negative_color : str
        Colour of the negative segments.
    label_fmt : str
        Legend label format with ``{output}`` and ``{input}``.
    xscale : {"log", "linear"}
        Frequency axis scale.

    Returns
    -------
    SignedPlot
    """
    if pairs is None:
        pairs = list(resp.pairs())
    fig, axes = _figure(ax, 2 if phase else 1, (8, 6.5) if phase else (8, 4.8), [2, 1] if phase else None)
    axm = axes[0]
    lines, changes, units = {}, {}, []
    for k, (out, inp) in enumerate(pairs):
        h = resp[out, inp]
        re = h.real
        mag = np.abs(re)
        pos = np.where(re > 0, mag, np.nan)
        neg = np.where(re < 0, mag, np.nan)
        color = colors[k] if colors else f"C{k}" if len(pairs) > 1 else "black"
        style = _STYLES[k % len(_STYLES)]
        label = label_fmt.format(output=out, input=inp)
        (lp,) = axm.plot(resp.f, pos, color=color, lw=1.2, ls=style, label=f"{label}, > 0")
        (ln,) = axm.plot(resp.f, neg, color=negative_color, lw=1.2, ls=style,
                         label=f"{label}, < 0" if len(pairs) > 1 else "negative (H < 0)")
        if len(pairs) == 1:
            lp.set_label("positive (H > 0)")
        flips = np.nonzero(np.sign(re[:-1]) * np.sign(re[1:]) < 0)[0]
        changes[(out, inp)] = np.sqrt(resp.f[flips] * resp.f[flips + 1])
        lines[(out, inp)] = (lp, ln)
        units.append(resp.unit(out, inp))
        if phase:
            # 0 or 180 degrees for a real response (rounding noise in Im H must not flip +-180)
            ph = np.mod(np.degrees(np.angle(h)) + 90.0, 360.0) - 90.0
            axes[1].plot(resp.f, ph, color=color, lw=1.0, ls=style)
    axm.set_yscale("log")
    axm.set_xscale(xscale)
    axm.set_ylabel(f"|H| [{_unit_label(units)}]")
    axm.grid(True, which="both", alpha=0.3)
    axm.set_xlim(resp.f.min(), resp.f.max())
    axm.legend(fontsize="small", ncol=1 if len(pairs) <= 3 else 2)
    axm.set_title(title if title is not None else resp.model)
    if phase:
        axp = axes[1]
        axp.set_ylabel("phase [deg]")
        axp.set_ylim(-100, 280)
        axp.set_yticks([-90, 0, 90, 180, 270])
        axp.grid(True, which="both", alpha=0.3)
    axes[-1].set_xlabel("frequency [Hz]")
    return SignedPlot(figure=fig, axes=axes, lines=lines, sign_changes=changes)


@dataclass
class ErrorPlot:
    """Result of :func:`error_plot`.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    axes : tuple of Axes
        ``(axes,)``.
    lines : dict
        ``{(output, input): line}`` of ``|Im H / Re H|``.
    """

    figure: object
    axes: tuple
    lines: dict = field(default_factory=dict)


def error_plot(resp, pairs=None, ax=None, title=None, label_fmt="{output} / {input}"):
    """``|Im H / Re H|`` against frequency, the numerical error of a response that should be real.

    For an undamped model (``gamma = 0``) every response is real on the
    imaginary axis; the ratio shows the rounding error actually incurred
    (the seed's Figs. 6-10).  Exact zeros (ratio 0) are left out of the log
    axis.

    Parameters
    ----------
    resp : FrequencyResponse
    pairs : list of (str, str), optional
    ax : Axes, optional
    title : str, optional
    label_fmt : str

    Returns
    -------
    ErrorPlot
    """
    if pairs is None:
        pairs = list(resp.pairs())
    fig, axes = _figure(ax, 1, (8, 3.6))
    a = axes[0]
    lines = {}
    for k, (out, inp) in enumerate(pairs):
        h = resp[out, inp]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.abs(h.imag / h.real)
        r = np.where(r > 0, r, np.nan)
        (ln,) = a.plot(resp.f, r, ls="none", marker=".", ms=1.5, color=f"C{k}",
                       label=label_fmt.format(output=out, input=inp))
        lines[(out, inp)] = ln
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xlim(resp.f.min(), resp.f.max())
    a.set_xlabel("frequency [Hz]")
    a.set_ylabel("|Im H / Re H|")
    a.grid(True, which="both", alpha=0.3)
    if len(pairs) > 1:
        a.legend(fontsize="small")
    a.set_title(title if title is not None else f"{resp.model}: imaginary part of a real response")
    return ErrorPlot(figure=fig, axes=axes, lines=lines)


@dataclass
class StructurePlot:
    """Result of :func:`structure_plot`.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    axes : tuple of Axes
        ``(axes,)``.
    mask : ndarray of bool
        Nonzero pattern of ``T``.
    owners : dict
        ``{(row, col): element names}`` contributing to each nonzero entry.
    image : AxesImage
    """

    figure: object
    axes: tuple
    mask: np.ndarray
    owners: dict = field(default_factory=dict)
    image: object = None


def _joint_elements(label):
    a, b = label.split("|")
    return a.rsplit(".", 1)[0], b.rsplit(".", 1)[0]


def _owner_key(common, element_kinds):
    kinds = []
    for name in common:
        kind = element_kinds.get(name, _kind_of(name)) if element_kinds is not None else _kind_of(name)
        if kind is not None and kind not in kinds:
            kinds.append(kind)
    return " + ".join(sorted(kinds)) if kinds else "other"


def _kind_of(name):
    return name.rstrip("0123456789_") or name


def structure_plot(T, blocks=None, ax=None, title="structure of T", unknowns=None, element_kinds=None):
    """Sparsity pattern of ``T`` with its blocks labelled by joint and element (the seed's Fig. 19).

    Parameters
    ----------
    T : Assembly or array_like or sympy.Matrix
        The assembled system (its ``T`` and ``blocks`` are used) or a matrix.
    blocks : list of (str, int, int), optional
        ``(joint label, first row, row count)``; taken from the Assembly when given one.
    ax : Axes, optional
    title : str
    unknowns : list of str, optional
        Reaction names (unused for a matrix without blocks except as tick labels).
    element_kinds : dict, optional
        Element name -> kind used for the colours (``None`` leaves an element
        out, e.g. a displacement source, whose accelerance is zero); default:
        the name without trailing digits.

    Returns
    -------
    StructurePlot
        Each nonzero entry is coloured by the element coupling its two
        reactions (the element shared by the two joints).
    """
    import matplotlib.colors as mcolors

    if hasattr(T, "T") and hasattr(T, "blocks"):
        asm = T
        blocks = asm.blocks if blocks is None else blocks
        unknowns = list(asm.unknowns) if unknowns is None else unknowns
        M = asm.T
    else:
        M = T
    if hasattr(M, "tolist") and not isinstance(M, np.ndarray):
        mask = np.array([[M[i, k] != 0 for k in range(M.cols)] for i in range(M.rows)], dtype=bool)
    else:
        A = np.asarray(M)
        mask = A != 0
    n = mask.shape[0]
    row_joint = [None] * n
    for j, (label, first, count) in enumerate(blocks or []):
        for r in range(first, first + count):
            row_joint[r] = label
    owners, names = {}, []
    for i, k in zip(*np.nonzero(mask)):
        if row_joint[i] and row_joint[k]:
            common = sorted(set(_joint_elements(row_joint[i])) & set(_joint_elements(row_joint[k])))
        else:
            common = []
        owners[(int(i), int(k))] = common
        key = _owner_key(common, element_kinds)
        if key not in names:
            names.append(key)
    kinds = {}
    for key in names:
        kinds[key] = len(kinds)
    img = np.full(mask.shape, np.nan)
    for (i, k), common in owners.items():
        img[i, k] = kinds[_owner_key(common, element_kinds)]
    cmap = mcolors.ListedColormap([f"C{j % 10}" for j in range(max(len(kinds), 1))])
    size = min(11.0, 3.0 + 0.32 * n)
    fig, axes = _figure(ax, 1, (size + 2.5, size))
    a = axes[0]
    im = a.imshow(img, cmap=cmap, vmin=-0.5, vmax=len(kinds) - 0.5, interpolation="nearest")
    a.set_xlim(-0.5, n - 0.5)
    a.set_ylim(n - 0.5, -0.5)
    ticks, labels = [], []
    for label, first, count in blocks or []:
        ticks.append(first + (count - 1) / 2)
        labels.append(label.replace("|", " | "))
        a.axhline(first - 0.5, color="0.8", lw=0.5)
        a.axvline(first - 0.5, color="0.8", lw=0.5)
    if ticks:
        fs = 8 if n <= 24 else 6
        a.set_yticks(ticks, labels, fontsize=fs)
        a.set_xticks(ticks, [str(j + 1) for j in range(len(ticks))], fontsize=fs)
        a.set_xlabel("joint (reaction columns, numbered as the rows)")
    elif unknowns:
        a.set_yticks(range(n), unknowns, fontsize=7)
    from matplotlib.patches import Patch

    handles = [Patch(color=f"C{v % 10}", label=k) for k, v in kinds.items()]
    a.legend(handles=handles, title="entry from", fontsize="small", loc="upper left",
             bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    a.set_title(f"{title}: {n} x {n}, {int(mask.sum())} nonzero ({100 * mask.mean():.0f} %)")
    return StructurePlot(figure=fig, axes=axes, mask=mask, owners=owners, image=im)


def mark_modes(ax, modes, color="0.5", label=False, fmin=None, fmax=None):
    """Draw a dotted vertical line at every mode frequency of a :class:`~e2esus.analysis.modes.ModeTable`.

    Returns the list of lines.
    """
    out = []
    for m in modes:
        if (fmin is not None and m.frequency < fmin) or (fmax is not None and m.frequency > fmax):
            continue
        out.append(ax.axvline(m.frequency, color=color, ls=":", lw=0.8, label=m.label if label else None))
    return out


def save_figure(fig, path, dpi=120):
    """Save a figure atomically (temporary name, then rename)."""
    from .response import atomic_write

    ext = os.path.splitext(path)[1].lstrip(".") or "png"
    atomic_write(path, lambda fh: fig.savefig(fh, format=ext, dpi=dpi), mode="wb")
