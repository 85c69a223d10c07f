"""Mode shapes and labels of the mode finder: the element stamps at fixed parameters, each element's kinetic
energy in a mode (from its port forces), the dominant element's label, collective and family labels, and the
null vectors of ``T`` a mode's shape is read from (:mod:`e2esus.analysis.modes`)."""

from __future__ import annotations

import numpy as np
import sympy as sp

__all__ = ["COLLECTIVE_SHARE", "Shapes", "dof_word", "family_of", "label_mode", "null_vectors",
           "numeric_null_vectors", "port_forces"]

#: elements holding at least this fraction of the dominant element's energy, with the same kind and order
#: of mode, make a mode "collective" (its label lists them all)
COLLECTIVE_SHARE = 0.25

#: directions of an eigenspace whose total kinetic energy is below this fraction of the largest are dependent to
#: rounding (:func:`eigenspace_energies`)
RANK_FLOOR = 1e-12

#: the most a row or column of ``T`` is raised against the largest when it is equilibrated (:func:`null_vectors`)
EQUILIBRATION_FLOOR = 1e-6


def dof_word(dof):
    """The word of a degree of freedom in labels (``"x"`` -> ``"pendulum/x"``, ``"roll"`` ...), else ``dof``."""
    from ..elements.base import DOF_WORDS

    return DOF_WORDS.get(dof, dof)


def port_forces(asm, R):
    """Forces (N, N m) acting on every ``(element, port)`` from the joint reactions ``R`` of an assembly ``asm``.

    Returns
    -------
    dict
        ``(element, port)`` -> complex vector over the port's components.
    """
    out = {}
    for label, first, count in asm.blocks:
        a, b = label.split("|")
        ea, pa = a.rsplit(".", 1)
        eb, pb = b.rsplit(".", 1)
        r = R[first:first + count]
        out[(ea, pa)] = out.get((ea, pa), 0) + r
        out[(eb, pb)] = out.get((eb, pb), 0) - r
    return out


class Shapes:
    """Per-element kinetic energy of a mode shape (parameters fixed), from each element's own hook.

    Parameters
    ----------
    model : Model
    pvec : ndarray
        Parameter vector (SI units).
    stamps : callable
        ``stamps(name)`` -> the element's ``Y(s)`` as a numpy function of ``s`` at ``pvec``; an element's
        hook calls it only if it needs the stamp (most know their own energy in closed form), so it is
        built only then.
    """

    def __init__(self, model, pvec, stamps):
        self.model = model
        sub = {k: sp.Float(float(v)) for k, v in zip(model.assembly.parameters, pvec)}
        self._energy = {el.name: el.mode_energy(sub, _Lazy(stamps, el.name)) for el in model.elements}

    def energies(self, s, R, y):
        """Kinetic energies (common arbitrary scale) per element, and per-element details.

        ``y``: output channel -> complex amplitude of the mode.  An element
        that serves other elements' ports (a blade) gets their forces after
        its own ports' (the rows of its stamp).
        """
        forces = port_forces(self.model.assembly, R)
        energy, info = {}, {}
        by_name = {el.name: el for el in self.model.elements}
        for el in self.model.elements:
            ports = [(el.name, p, len(el.dofs)) for p in el.ports]
            ports += [(e, p, len(by_name[e].dofs)) for e, p in el.served_ports() if e in by_name]
            F = np.concatenate([np.atleast_1d(forces.get((e, p), np.zeros(nd)))
                                for e, p, nd in ports] or [np.zeros(0)]).astype(complex)
            energy[el.name], info[el.name] = self._energy[el.name](s, F, y)
        return energy, info


class _Lazy:
    """A stamp function built on its first call."""

    def __init__(self, build, name):
        self._build, self._name, self._fn = build, name, None

    def __call__(self, s):
        if self._fn is None:
            self._fn = self._build(self._name)
        return self._fn(s)


def eigenspace_energies(shapes, s, Rs, ys, outputs, first=None):
    r"""Each element's share of the kinetic energy of a degenerate mode's eigenspace, independent of its basis.

    The kinetic energies are Hermitian forms of the shape, ``E_e(R) = R^H M_e R``; their matrices over the
    ``k`` vectors follow from the energies of the vectors and of their sums (polarisation:
    ``a^H M b = (E(a + b) - E(a) - E(b)) / 2 - i (E(a + i b) - E(a) - E(b)) / 2``).  The share of element
    ``e`` is ``tr(M^{-1} M_e) / k`` with ``M = sum_e M_e``: the mean over any basis orthonormal in the
    total kinetic energy, so the same for every basis of the eigenspace (for identical wires related by a
    symmetry of the model, equal shares).  Vectors that are dependent to rounding (``M``'s eigenvalues
    below :data:`RANK_FLOOR` of its largest: the vectors of lines of a near-degenerate group found at
    different points) add nothing: the trace is taken over the ``r`` directions ``M`` resolves,
    ``tr((V^H M V)^{-1} V^H M_e V) / r``, again the same for every basis of what the vectors span.

    Returns
    -------
    dict
        Element -> share (the shares sum to one).
    """
    k = len(Rs)

    def E(R, y):
        return shapes.energies(s, R, dict(zip(outputs, y)))[0]

    diag = [first if first is not None and i == 0 else E(Rs[i], ys[i]) for i in range(k)]
    names = sorted(set().union(*diag))
    mats = {n: np.zeros((k, k), dtype=complex) for n in names}
    for i in range(k):
        for n in names:
            mats[n][i, i] = diag[i].get(n, 0.0)
        for j in range(i + 1, k):
            ep = E(Rs[i] + Rs[j], ys[i] + ys[j])
            ei = E(Rs[i] + 1j * Rs[j], ys[i] + 1j * ys[j])
            for n in names:
                base = diag[i].get(n, 0.0) + diag[j].get(n, 0.0)
                v = 0.5 * (ep.get(n, 0.0) - base) - 0.5j * (ei.get(n, 0.0) - base)
                mats[n][i, j], mats[n][j, i] = v, np.conj(v)
    total = sum(mats.values())
    total = 0.5 * (total + total.conj().T)
    w, V = np.linalg.eigh(total)
    keep = w > RANK_FLOOR * max(w.max(), 0.0)
    if not np.any(keep):
        return {n: 0.0 for n in names}
    # whitened directions: an orthonormal basis of the resolved span in the total kinetic energy
    W = V[:, keep] / np.sqrt(w[keep])
    r = int(keep.sum())
    return {n: max(0.0, float(np.trace(W.conj().T @ mats[n] @ W).real) / r) for n in names}


def label_mode(model, mode_s, Rs, shapes, asm, CR, ys=None):
    """Label of a mode from its shape vectors ``Rs`` (reactions; several for a degenerate mode).

    A degenerate mode is labelled by its whole eigenspace, whatever basis the null space has
    (:func:`eigenspace_energies`).
    ``ys``: the output amplitudes of every vector, if not ``CR @ R``.
    """
    if ys is None:
        ys = [CR @ Rk for Rk in Rs]
    R, y = Rs[0], ys[0]
    if len(Rs) > 1:
        # the shape and the dominant component from one vector of the eigenspace that does not depend on its
        # basis: the one that moves the first output the eigenspace moves at all the most
        Y = np.array(ys).T
        big = np.flatnonzero(np.max(np.abs(Y), axis=1) > 1e-6 * np.max(np.abs(Y))) if Y.size else []
        if len(big):
            c = np.conj(Y[big[0]])
            c /= np.linalg.norm(c)
            R, y = sum(ck * Rk for ck, Rk in zip(c, Rs)), Y @ c
    ymax = np.max(np.abs(y)) if y.size else 0.0
    shape = {}
    if ymax > 0:
        k = int(np.argmax(np.abs(y)))
        shape = {o: complex(v) for o, v in zip(asm.outputs, y / y[k])}
    energy, info = shapes.energies(mode_s, R, dict(zip(asm.outputs, y)))
    if len(Rs) > 1:
        energy = eigenspace_energies(shapes, mode_s, Rs, ys, asm.outputs)
    total = sum(energy.values()) or 1.0
    frac = {k: v / total for k, v in energy.items() if v > 0}
    dom = max(frac, key=frac.get) if frac else model.elements[0].name
    by_name = {e.name: e for e in model.elements}
    text, dof, n = by_name[dom].mode_label(info.get(dom, {}), shape)
    # a collective mode: other elements of the same kind and order hold a comparable share of the energy
    partners = [dom]
    for name, share in sorted(frac.items(), key=lambda t: -t[1]):
        if name == dom or share < COLLECTIVE_SHARE * frac[dom]:
            continue
        _, d2, n2 = by_name[name].mode_label(info.get(name, {}), shape)
        if (d2, n2) == (dof, n):
            partners.append(name)
    if len(partners) > 1 and n is not None:
        # (a body mode keeps its dominant body: the shares of the others are in Mode.energy)
        what = f"{dof} {n}" if n is not None else dof_word(dof)
        text = f"{what}, collective: {', '.join(sorted(partners))}"
    family = family_of(getattr(model, "mode_families", None), info, dom)
    if family:
        text = f"{family}: {text}"
    return text, dom, dof, n, shape, frac, family


def family_of(families, info, dominant):
    """The declared family whose degrees of freedom hold most of the energy the elements break down by component.

    ``info`` holds every element's :meth:`~e2esus.elements.base.Element.mode_energy`
    detail; a ``"parts"`` dict (component -> energy, as a rigid body gives)
    is summed over the elements.  A mode dominated by an element without
    such a breakdown (a violin mode) has no family.
    """
    if not families or not isinstance(info.get(dominant, {}).get("parts"), dict):
        return ""
    total = {}
    for detail in info.values():
        parts = detail.get("parts") if isinstance(detail, dict) else None
        if isinstance(parts, dict):
            for dof, e in parts.items():
                total[dof] = total.get(dof, 0.0) + float(e)
    score = {name: sum(total.get(d, 0.0) for d in dofs) for name, dofs in families.items()}
    best = max(score, key=score.get)
    return best if score[best] > 0 else ""


def joint_map(prob):
    """The real matrix ``Q`` (joint reactions x numeric-form unknowns) of the numeric form's change of
    unknowns (:attr:`~e2esus.assembly.Assembly.joint_map`), at the problem's parameters; kept on it."""
    num = prob.asm.for_numerics()
    n = len(prob.asm.unknowns)
    key = ("joint-map", tuple(float(x) for x in prob.pvec))
    Q = getattr(prob, "_joint_q", {}).get(key)
    if Q is None:
        sub = {k: sp.Float(float(v)) for k, v in zip(prob.asm.parameters, prob.pvec)}
        Q = np.zeros((n, len(num.unknowns)))
        for u in range(n):
            for w, c in num.joint_map.get(u, [(u, 1)]):
                Q[u, w] += float(sp.sympify(c).xreplace(sub))
        prob._joint_q = {key: Q}
    return Q


def numeric_null_vectors(prob, s, mult):
    """Mode shapes from the null space of the numeric (bordered) form at ``s``: joint reactions and outputs.

    The bordered form keeps a body's coordinates as unknowns, so its null
    vector is accurate where the joint form's (reactions differing by
    lever arms of millimetres) mixes in a neighbouring mode; the joint
    reactions follow from the conditioned form's change of unknowns
    (:func:`joint_map`).
    """
    M = prob.numeric_matrices(np.array([s]))
    Q = joint_map(prob)
    Rs, ys = [], []
    T = M["T"][0]
    vs = null_vectors(T, mult)
    if mult > 1:
        # block inverse iteration sharpens the SVD's null space as it does a single vector (below): the
        # equilibrated matrix's smallest singular directions can hold a direction the equilibration raised
        # (the damped quad's 987.836 Hz pair of w4 violin modes took the top mass's actuator force, labelled
        # "vertical/z (top)"), which T^-1 does not amplify as it does the modes
        try:
            V = np.array(vs).T
            for _ in range(2):
                V = np.linalg.qr(np.linalg.solve(T, V))[0]
            if np.all(np.isfinite(V)):
                vs = [V[:, j] for j in range(mult)]
        except np.linalg.LinAlgError:
            pass
    for v in vs:
        if mult == 1:
            # inverse iteration on the (nearly) singular T sharpens the SVD's null vector
            try:
                for _ in range(2):
                    x = np.linalg.solve(T, v)
                    v = x / np.linalg.norm(x)
            except np.linalg.LinAlgError:
                pass
        Rs.append(Q @ v)
        ys.append(M["C_R"][0] @ v)
    return Rs, ys


def null_vectors(T, mult):
    """The ``mult`` right singular vectors of the (nearly) singular square ``T`` with the smallest singular values.

    ``T`` is equilibrated first, ``R T C`` with ``R`` scaling every row's largest entry to one and then ``C``
    every column's (as LAPACK's ``geequ``): next to a pole of a wire's entries its rows and columns differ
    in scale by the pole's ``1/(s - p)``, and the smallest singular vector of the unscaled matrix is the
    rounding's where that scale, not the mode, sets it.  (A scaling from the rows alone, ``D T D``, makes a
    column whose row is large but whose own entries are not vanishingly small: a direction the scaled matrix
    maps to almost nothing that is no mode.)  No row or column is raised by more than
    ``1 / EQUILIBRATION_FLOOR`` against the largest: at a root of an uncoupled ``T`` the mode's own row
    vanishes to rounding, and raising it to one would make the rounding the matrix.  The vectors
    returned are ``C v`` for the null vectors ``v`` of the scaled matrix: null vectors of ``T`` itself.
    """
    T = np.asarray(T)

    def inverse_max(a, axis):
        big = np.max(np.abs(a), axis=axis) if a.size else np.zeros(0)
        top = np.max(big[np.isfinite(big)], initial=0.0)
        # no row or column is raised by more than 1/EQUILIBRATION_FLOOR against the largest: at a root the
        # mode's own row of an uncoupled T vanishes (to rounding), and raising it to one would make the
        # rounding the matrix
        big = np.maximum(big, EQUILIBRATION_FLOOR * top)
        return np.where(np.isfinite(big) & (big > 0), 1.0 / np.where(big > 0, big, 1.0), 1.0)

    r = inverse_max(T, 1)
    A = r[:, None] * T
    c = inverse_max(A, 0)
    vh = np.linalg.svd(A * c[None, :])[2]
    out = []
    for j in range(mult):
        v = c * vh[-1 - j].conj()
        out.append(v / np.linalg.norm(v))
    return out
