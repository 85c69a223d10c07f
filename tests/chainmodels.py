"""Small wire-and-mass chain assemblies used by the backend tests and benchmarks."""

from __future__ import annotations

import sympy as sp

from e2esus.assembly import Joint, assemble
from e2esus.elements.mass import PointMass
from e2esus.elements.sources import DisplacementSource
from e2esus.elements.wire import Wire

__all__ = ["CELLA_MASSES", "CELLA_DIAMETERS_MM", "chain_assembly", "chain_values"]

#: masses (kg), top to bottom, of the nine-stage chain
CELLA_MASSES = (142.0, 164.0, 135.0, 132.0, 128.0, 116.0, 163.0, 30.0, 30.0)
#: wire diameters (mm), top to bottom
CELLA_DIAMETERS_MM = (3.5, 3.5, 3.0, 3.0, 3.0, 2.0, 2.0, 1.0, 0.2)


def chain_assembly(n_stages=9, forces=True):
    """A chain of ``n_stages`` wire+mass stages hung from a displacement source.

    Every mass, length, wire density and the damping rate are parameter
    Symbols (positive), tensions are the weight hanging below each wire.

    Returns
    -------
    assembly : Assembly
    symbols : dict
        ``{"m": [...], "l": [...], "rho": [...], "g": g, "gr": gamma_over_rho}``.
    """
    m = sp.symbols(f"m1:{n_stages + 1}", positive=True)
    l = sp.symbols(f"l1:{n_stages + 1}", positive=True)
    rho = sp.symbols(f"rho1:{n_stages + 1}", positive=True)
    g = sp.Symbol("g", positive=True)
    gr = sp.Symbol("gamma_over_rho", nonnegative=True)
    els = [DisplacementSource("top")]
    js = []
    prev = ("top", "p")
    for k in range(n_stages):
        hanging = sum(m[k:]) + sum(rho[j] * l[j] for j in range(k + 1, n_stages))
        tension = g * hanging
        els += [Wire(f"wire{k + 1}", l[k], rho[k], gr, tension=tension),
                PointMass(f"mass{k + 1}", m[k], force=f"force{k + 1}" if forces else None)]
        js += [Joint((f"wire{k + 1}", "top"), prev), Joint((f"wire{k + 1}", "bottom"), (f"mass{k + 1}", "p"))]
        prev = (f"mass{k + 1}", "p")
    params = list(m) + list(l) + list(rho) + [g, gr]
    asm = assemble(els, js, parameters=params)
    return asm, {"m": m, "l": l, "rho": rho, "g": g, "gr": gr}


def chain_values(n_stages=9, gamma_over_rho=0.1, density=8.0e3, length=1.0):
    """Numeric parameter vector of :func:`chain_assembly` (SI units)."""
    import math

    ms = list(CELLA_MASSES[:n_stages])
    ds = list(CELLA_DIAMETERS_MM[:n_stages])
    ls = [length] * n_stages
    rhos = [density * math.pi * (d * 1e-3 / 2) ** 2 for d in ds]
    return ms + ls + rhos + [9.81, gamma_over_rho]
