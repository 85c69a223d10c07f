"""An independent lumped model: point masses on massless springs of stiffness T/l.

Written without any of e2esus's machinery, as the reference for the
pendulum modes of chains.
"""

import numpy as np


def chain_modes(masses, lengths, g=9.81):
    """Pendulum-mode frequencies (Hz) of a chain of bobs on massless wires, top to bottom."""
    m = np.asarray(masses, float)
    L = np.asarray(lengths, float)
    tension = g * np.cumsum(m[::-1])[::-1]          # weight below each wire
    k = tension / L                                  # lateral stiffness of wire i
    n = len(m)
    K = np.zeros((n, n))
    for i in range(n):
        K[i, i] += k[i]                              # wire i: between bob i-1 (or ground) and bob i
        if i > 0:
            K[i - 1, i - 1] += k[i]
            K[i - 1, i] -= k[i]
            K[i, i - 1] -= k[i]
    Minv_half = np.diag(1 / np.sqrt(m))
    w2 = np.linalg.eigvalsh(Minv_half @ K @ Minv_half)
    return np.sqrt(w2) / (2 * np.pi)
