"""Progress display of the command line (rich), silent when not on a terminal.

A :class:`Reporter` shows a spinner with a status line (code generation and
compilation, mode searches) or a progress bar (long sweeps, figure batches)
on standard error.  It is silent with ``quiet=True`` or when standard output
or standard error is not a terminal, so pipes and log files see only the
command's results.
"""

from __future__ import annotations

import contextlib
import sys
import time

import numpy as np

__all__ = ["Reporter", "sweep_with_progress"]


def _rate_column(unit):
    """A rich progress column showing the task's speed in ``unit``/s."""
    from rich.progress import ProgressColumn
    from rich.text import Text

    class RateColumn(ProgressColumn):
        def render(self, task):
            speed = task.finished_speed or task.speed
            return Text("" if speed is None else f"{speed:,.0f} {unit}/s")

    return RateColumn()


def _isatty(stream):
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Reporter:
    """Status lines and progress bars on a terminal.

    Parameters
    ----------
    quiet : bool
        Never show anything.
    enabled : bool, optional
        Force the display on or off; default: on when both standard output
        and standard error are terminals.
    """

    def __init__(self, quiet=False, enabled=None):
        if enabled is None:
            enabled = _isatty(sys.stdout) and _isatty(sys.stderr)
        self.enabled = bool(enabled) and not quiet
        self._console = None

    @property
    def console(self):
        if self._console is None:
            from rich.console import Console

            self._console = Console(stderr=True)
        return self._console

    @contextlib.contextmanager
    def status(self, text):
        """Context manager showing a spinner and ``text`` while the block runs."""
        if not self.enabled:
            yield
            return
        with self.console.status(text):
            yield

    @contextlib.contextmanager
    def bar(self, description, total, unit=None):
        """Context manager yielding ``advance(n=1)`` for a progress bar of ``total`` steps.

        With ``unit`` (e.g. ``"samples"``) the bar also shows the rate, ``unit``/s.
        """
        if not self.enabled:
            yield lambda n=1: None
            return
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn()]
        if unit:
            columns.append(_rate_column(unit))
        with Progress(*columns, TimeRemainingColumn(), console=self.console, transient=True) as prog:
            task = prog.add_task(description, total=total)
            yield lambda n=1: prog.advance(task, n)

    def note(self, text):
        """Print one line to standard error (terminal only)."""
        if self.enabled:
            self.console.print(text)


def sweep_with_progress(model, f, reporter=None, outputs=None, inputs=None, backend="compiled", params=None,
                        threads=1, chunk=2000, min_seconds=1.0):
    """:meth:`Model.sweep` with a status line while the evaluator is built and a bar for long sweeps.

    The first frequency is evaluated alone (this builds, generates and
    compiles the evaluator under a status line); the rest is evaluated in
    chunks, with a progress bar when the estimated time exceeds
    ``min_seconds``.

    Parameters
    ----------
    model : Model
    f : array_like
        Frequencies, Hz.
    reporter : Reporter, optional
        Display; default silent.
    outputs, inputs, backend, params, threads
        As for :meth:`Model.sweep`.
    chunk : int
        Frequencies per chunk.
    min_seconds : float
        Show a bar only when the sweep is expected to take longer (s).

    Returns
    -------
    FrequencyResponse
    """
    reporter = reporter or Reporter(enabled=False)
    f = np.atleast_1d(np.asarray(f, dtype=float))
    kw = dict(outputs=outputs, inputs=inputs, backend=backend, params=params, threads=threads)
    t_build = time.perf_counter()
    with reporter.status(f"building the {backend} evaluator of {model.name} (compiled once, then cached)"):
        first = model.sweep(f[:1], **kw)
    t_build = time.perf_counter() - t_build
    if t_build > 1.0:
        reporter.note(f"built the {backend} evaluator of {model.name} in {t_build:.1f} s")
    if f.size == 1:
        return first
    t0 = time.perf_counter()
    probe = f[1:min(f.size, 1 + max(chunk // 10, 1))]
    parts = [first.H, model.frequency_response(probe, **kw)]
    per_point = (time.perf_counter() - t0) / max(probe.size, 1)
    rest = f[1 + probe.size:]
    if rest.size:
        pieces = [rest[i:i + chunk] for i in range(0, rest.size, chunk)]
        if per_point * rest.size > min_seconds:
            with reporter.bar(f"sweep {model.name}", rest.size) as advance:
                for p in pieces:
                    parts.append(model.frequency_response(p, **kw))
                    advance(p.size)
        else:
            parts.extend(model.frequency_response(p, **kw) for p in pieces)
    first.f = f
    first.H = np.concatenate(parts, axis=0)
    return first
