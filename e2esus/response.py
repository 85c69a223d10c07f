"""Frequency-response data: compute first, plot second."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field

import numpy as np

from .atomic import atomic_write

__all__ = ["FrequencyResponse", "atomic_write"]




@dataclass
class FrequencyResponse:
    """A computed frequency response.

    Attributes
    ----------
    f : ndarray
        Frequencies, Hz, shape ``(n_f,)``.
    H : ndarray
        Complex response, shape ``(n_f, n_outputs, n_inputs)``.
    outputs, inputs : list of str
        Channel names.
    output_units, input_units : list of str
        ``"m"``, ``"rad"`` or ``"N"`` per channel.
    parameters : dict
        Parameter values used (SI units).
    model : str
        Model name.
    """

    f: np.ndarray
    H: np.ndarray
    outputs: list
    inputs: list
    output_units: list = field(default_factory=list)
    input_units: list = field(default_factory=list)
    parameters: dict = field(default_factory=dict)
    model: str = ""
    #: True for frequencies added to the user's grid around resonances (``None``: all the user's)
    added: np.ndarray | None = None

    def __getitem__(self, key):
        """``resp[output, input]`` -> complex array over frequency."""
        out, inp = key
        return self.H[:, self.outputs.index(out), self.inputs.index(inp)]

    def unit(self, output, input):
        """Unit string of one transfer function, e.g. ``"m/N"``."""
        ou = self.output_units[self.outputs.index(output)] if self.output_units else "m"
        iu = self.input_units[self.inputs.index(input)] if self.input_units else "m"
        return f"{ou}/{iu}"

    @property
    def magnitude(self):
        """``|H|``, same shape as :attr:`H`."""
        return np.abs(self.H)

    @property
    def phase_deg(self):
        """Phase in degrees, in (-180, 180], same shape as :attr:`H`."""
        return np.degrees(np.angle(self.H))

    def pairs(self):
        """Iterate over ``(output, input)`` channel pairs."""
        for o in self.outputs:
            for i in self.inputs:
                yield o, i

    def to_csv(self, path):
        """Write a long-format CSV.

        Columns: ``f_hz, output, input, unit, magnitude, phase_deg, real, imag, added``;
        one row per frequency and channel pair.  ``added`` is 1 on rows at
        frequencies added around resonances (:attr:`added`), 0 on the
        user's grid.
        """
        added = np.zeros(len(self.f), dtype=bool) if self.added is None else np.asarray(self.added, dtype=bool)

        def w(fh):
            wr = csv.writer(fh)
            wr.writerow(["f_hz", "output", "input", "unit", "magnitude", "phase_deg", "real", "imag", "added"])
            fs = [repr(x) for x in np.asarray(self.f, dtype=float).tolist()]
            flags = added.astype(int).tolist()
            for oi, o in enumerate(self.outputs):
                for ii, i in enumerate(self.inputs):
                    h = np.asarray(self.H[:, oi, ii], dtype=complex)
                    u = self.unit(o, i)
                    cols = [np.abs(h), np.degrees(np.angle(h)), h.real, h.imag]
                    mag, ph, re, im = ([repr(x) for x in c.tolist()] for c in cols)
                    wr.writerows([fk, o, i, u, a, b, c, d, ak] for fk, a, b, c, d, ak in zip(fs, mag, ph, re, im, flags))
        atomic_write(path, w, newline="")

    def to_npz(self, path):
        """Write ``f``, ``H``, ``outputs``, ``inputs`` and units to a ``.npz`` file."""
        def w(fh):
            added = np.zeros(len(self.f), dtype=bool) if self.added is None else np.asarray(self.added, dtype=bool)
            np.savez(fh, f=self.f, H=self.H, outputs=np.array(self.outputs), inputs=np.array(self.inputs),
                     output_units=np.array(self.output_units), input_units=np.array(self.input_units), added=added)
        atomic_write(path, w, mode="wb")
