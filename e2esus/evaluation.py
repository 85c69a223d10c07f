"""The route from a model to numbers: frequency and channel checks, the evaluator, the checked response.

:meth:`e2esus.model.Model.frequency_response` checks the frequencies
(:func:`check_frequencies`) and the channels (:func:`channel_indices`),
takes the parameter vector, keeps tabulated elements in their band
(:func:`check_bands`), evaluates the selection with the evaluator of its
backend (:func:`evaluator`: the numpy reference, or the compiled route of
:mod:`e2esus.backends.route`), and refuses a NaN response
(:func:`checked_response`).  Everything here reaches the model through its
public methods.
"""

from __future__ import annotations

import os

import numpy as np

from .errors import BackendError, ChannelError, FrequencyError, NumericalError

__all__ = ["BACKENDS", "FREQUENCY_RANGE_HZ", "check_frequencies", "check_backend", "worker_threads",
           "channel_indices", "check_bands", "evaluator", "checked_response", "frequency_response",
           "frequency_grid"]

#: the backends of :meth:`~e2esus.model.Model.frequency_response`
BACKENDS = ("compiled", "casadi", "numpy")

#: frequencies a response is computed at, Hz: below 1 uHz every suspension is at its static limit to far
#: better than double precision shows, above 1 GHz no mechanical model here applies (and s^2 overflows far
#: sooner than the hyperbolic functions would tell)
FREQUENCY_RANGE_HZ = (1e-6, 1e9)


def check_frequencies(f, source="<model>"):
    """Frequencies as a 1-D float array, or :class:`~e2esus.errors.FrequencyError`.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz: real, finite, within :data:`~e2esus.model.FREQUENCY_RANGE_HZ`.
    source : str
        Model file for the message.

    Returns
    -------
    ndarray
        ``float64``, one-dimensional.
    """
    if f is None or isinstance(f, (str, bytes)):
        raise FrequencyError(f"{source}: f: frequencies must be numbers (Hz), got {type(f).__name__}")
    try:
        raw = np.asarray(f)
        if np.iscomplexobj(raw):
            raise FrequencyError(f"{source}: f: frequencies must be real (Hz), got complex values")
        arr = raw.astype(float)
    except (TypeError, ValueError):
        raise FrequencyError(f"{source}: f: frequencies must be a one-dimensional array of numbers (Hz)") from None
    arr = np.atleast_1d(arr)
    if arr.ndim != 1:
        raise FrequencyError(f"{source}: f: frequencies must be one-dimensional, got shape {arr.shape}")
    if arr.size == 0:
        raise FrequencyError(f"{source}: f: no frequencies given")
    lo, hi = FREQUENCY_RANGE_HZ
    bad = ~np.isfinite(arr) | (arr < lo) | (arr > hi)
    if np.any(bad):
        v = float(arr[np.argmax(bad)])
        raise FrequencyError(f"{source}: f: every frequency must be finite and within {lo:g}-{hi:g} Hz, got {v!r}")
    return arr


def check_backend(backend):
    """Raise :class:`~e2esus.errors.BackendError` unless ``backend`` is one of :data:`BACKENDS`.

    Parameters
    ----------
    backend : str
        ``"compiled"``, ``"casadi"`` or ``"numpy"``.
    """
    if backend not in BACKENDS:
        raise BackendError(f"unknown backend {backend!r} (choose from {', '.join(BACKENDS)})")


def worker_threads(threads):
    """The worker threads of a sweep: ``threads``, at least 1 and at most the number of cores.

    Parameters
    ----------
    threads : int
        Requested threads.

    Returns
    -------
    int
    """
    return max(1, min(int(threads), os.cpu_count() or 1))


def channel_indices(names, kind, channels, source="<model>"):
    """Positions of channel names among ``channels``; ``None``: all of them.

    Parameters
    ----------
    names : str, list of str or None
        One name, a list of names, or ``None``.
    kind : {"input", "output"}
        For messages.
    channels : list of str
        The model's input or output channels.
    source : str
        Model file for the message.

    Returns
    -------
    list of int

    Raises
    ------
    ChannelError
        A name that is not a string or not a channel, or ``names`` that are not a list.
    """
    if names is None:
        return list(range(len(channels)))
    if isinstance(names, str):
        names = [names]
    if not isinstance(names, (list, tuple)):
        raise ChannelError(source, f"{kind}s", f"channels are names (str) or lists of names, got {names!r}")
    idx = []
    for n in names:
        if not isinstance(n, str):
            raise ChannelError(source, f"{kind}s", f"a channel is a name (str), got {n!r}")
        if n not in channels:
            raise ChannelError(source, f"{kind}s", f"unknown {kind} channel {n!r} (known: {', '.join(channels)})")
        idx.append(channels.index(n))
    return idx


def check_bands(assembly, f):
    """Keep a sweep inside the band of every tabulated element (their ``check_band`` raises otherwise).

    Parameters
    ----------
    assembly : Assembly
        The model's assembly (its tabulated ``functions``).
    f : ndarray
        Frequencies, Hz.
    """
    for fn in assembly.functions.values():      # tabulated elements: the sweep must stay in band
        if hasattr(fn, "check_band"):
            fn.check_band(f)


def evaluator(assembly, backend, outputs=None, inputs=None, source="<model>"):
    """The evaluator of one backend and channel selection, built once and kept on the assembly.

    The CasADi backends serve every selection from one evaluator of the
    whole map per solve direction, generated (and compiled) once per
    model structure and kept on the assembly
    (:func:`~e2esus.backends.compiled.selection_evaluator`; the values
    are those of an evaluator of just the selection, bit for bit), or
    from the fixed kernel for large models (:mod:`e2esus.backends.route`);
    the numpy reference computes everything and is sliced.  Both evaluate
    the assembly's conditioned form (:meth:`Assembly.for_numerics
    <e2esus.assembly.Assembly.for_numerics>`), which has the same ``H``.

    Parameters
    ----------
    assembly : Assembly
        The model's assembly (:attr:`Model.assembly <e2esus.model.Model.assembly>`).
    backend : {"compiled", "casadi", "numpy"}
        See :meth:`~e2esus.model.Model.frequency_response`.
    outputs, inputs : sequence of int, optional
        The selection (indices into the assembly's outputs and inputs); not
        used by ``"numpy"``.
    source : str
        Model file for messages.

    Returns
    -------
    callable
        ``ev(f, p)`` of the whole map (numpy) or ``ev(f, p, threads=1)`` of the selection.
    """
    check_backend(backend)
    asm = assembly.for_numerics()
    if backend == "numpy":
        from .backends.numpy_backend import NumpyEvaluator
        return asm.cached("evaluator:numpy", lambda: NumpyEvaluator(asm))
    from .backends.route import selection_evaluator
    return asm.cached(("evaluator", backend, tuple(outputs), tuple(inputs)),
                      lambda: selection_evaluator(asm, backend=backend, source=source,
                                                  inputs=list(inputs), outputs=list(outputs)))


def checked_response(evaluate, f, outputs, inputs, source="<model>"):
    """``evaluate()`` with floating-point warnings off, or :class:`~e2esus.errors.NumericalError`.

    Parameters
    ----------
    evaluate : callable
        ``evaluate() -> H``, complex ``(len(f), n_out, n_in)``.
    f : ndarray
        Its frequencies, Hz (for the message).
    outputs, inputs : list of str
        Its channels (for the message).
    source : str
        Model file for the message.

    Returns
    -------
    ndarray
        ``H``; infinite entries (exactly on an undamped resonance) are returned.

    Raises
    ------
    NumericalError
        The evaluation overflows, or ``H`` has a NaN (parameter values that overflow).
    """
    try:
        with np.errstate(all="ignore"):
            H = evaluate()
    except (OverflowError, ZeroDivisionError, FloatingPointError) as exc:
        raise NumericalError(f"{source}: response: {exc} (the parameter values overflow)") from None
    bad = np.isnan(H)
    if np.any(bad):
        # NaN is never an answer (an infinite response exactly on an undamped resonance is)
        k, o, i = np.argwhere(bad)[0]
        raise NumericalError(
            f"{source}: response: not finite (NaN) at f = {float(f[k])!r} Hz "
            f"({outputs[o]} / {inputs[i]}): the parameter values overflow")
    return H


def frequency_response(model, f, outputs=None, inputs=None, backend="compiled", params=None, threads=1):
    """:meth:`Model.frequency_response <e2esus.model.Model.frequency_response>`: the route, step by step.

    Parameters
    ----------
    model : Model
        The model (its public methods only).
    f : array_like
        Frequencies in Hz.
    outputs, inputs : list of str, optional
        Channel subsets (default all).
    backend : {"compiled", "casadi", "numpy"}
        The evaluator (:func:`evaluator`).
    params : dict, optional
        Parameter overrides ``{name: value}`` (SI units).
    threads : int
        Worker threads of the compiled backends (:func:`worker_threads`).

    Returns
    -------
    ndarray
        Complex, ``(len(f), n_outputs, n_inputs)``.
    """
    f = check_frequencies(f, model.source)
    threads = worker_threads(threads)
    oi = channel_indices(outputs, "output", model.outputs, model.source)
    ii = channel_indices(inputs, "input", model.inputs, model.source)
    pvec = model.parameter_vector(params)
    check_bands(model.assembly, f)

    def evaluate():
        if backend == "numpy":
            return model.evaluator(backend)(f, pvec)[:, oi, :][:, :, ii]
        return model.evaluator(backend, oi, ii)(f, pvec, threads=threads)

    names_out, names_in = model.outputs, model.inputs
    return checked_response(evaluate, f, [names_out[i] for i in oi], [names_in[j] for j in ii], model.source)


def frequency_grid(model, f, grid, params=None):
    """The frequencies of a sweep: ``f`` checked, and with ``grid="resonances"`` points around each resonance.

    Parameters
    ----------
    model : Model
        The model.
    f : array_like
        Frequencies, Hz.
    grid : {"exact", "resonances"}
        ``"resonances"`` adds points found by the mode finder
        (:func:`e2esus.analysis.grid.refine_around_resonances`).
    params : dict, optional
        Parameter overrides ``{name: value}`` (SI units).

    Returns
    -------
    (ndarray, ndarray or None)
        The frequencies and which of them were added (``None`` for ``"exact"``).
    """
    f = check_frequencies(f, model.source)
    if grid == "exact":
        return f, None
    if grid != "resonances":
        raise ValueError(f"grid must be 'exact' or 'resonances', got {grid!r}")
    from .analysis.grid import refine_around_resonances

    f, added, _ = refine_around_resonances(model, f, params=params)
    return f, added
