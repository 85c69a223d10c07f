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

__all__ = ["BodePlot", "bode_plot", "save_figure"]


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


def bode_plot(resp, pairs=None, ax=None, title=None, label_fmt="{output} / {input}"):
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
        (lm,) = axm.loglog(resp.f[ok], mag[ok], label=label)
        ph = np.degrees(np.unwrap(np.angle(h)))
        (lp,) = axp.semilogx(resp.f, ph, color=lm.get_color(), label=label)
        lines[(out, inp)] = (lm, lp)
        units.append(resp.unit(out, inp))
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


def save_figure(fig, path, dpi=120):
    """Save a figure atomically (temporary name, then rename)."""
    from .response import atomic_write

    ext = os.path.splitext(path)[1].lstrip(".") or "png"
    atomic_write(path, lambda fh: fig.savefig(fh, format=ext, dpi=dpi), mode="wb")
