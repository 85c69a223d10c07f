r"""Assembler: Steps 3 and 4 of the formalism.

Every joint connects two ports ``a`` and ``b`` (of the same number of
components).  Its reaction ``R_j`` is the force that ``b`` exerts on ``a``:
``+R_j`` acts on ``a`` and ``-R_j`` on ``b`` (action and reaction).  With the
global signed incidence matrix ``P`` (port components x reactions), the
block-diagonal element accelerances ``Y`` and input maps ``B``, the port
forces are ``F = P R`` and the port accelerations ``a = Y P R + B X``.
Equating the accelerations of the two ports of every joint,
``P^T a = 0``, gives the note's eq. (33),

.. math::  T\,R = A\,X,\qquad T = P^T Y P,\qquad A = -P^T B .

``T`` is symmetric whenever the element accelerances are (reciprocity), and
sparse: the row of a joint only involves the reactions acting on the two
elements it joins.  Outputs are linear in ``R`` and ``X``: a port
displacement is ``(Y P R + B X)/s^2`` (its acceleration over ``s^2``, zero
initial conditions), and elements may add outputs of their own (angles).
Hence

.. math::  y = C_R R + C_X X,\qquad H(s) = C_R T^{-1} A + C_X .

Nothing here knows what an element is made of: the loop below only reads
each element's :class:`~e2esus.elements.base.Stamp`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .errors import ChannelError, ModelError

__all__ = ["Assembly", "Joint", "assemble", "check_ports", "S"]

#: The Laplace variable (rad/s) used by every element and matrix.
S = sp.Symbol("s")


@dataclass(frozen=True)
class Joint:
    """A connection of port ``a`` to port ``b``; ``a`` and ``b`` are ``(element, port)`` names."""

    a: tuple
    b: tuple

    @property
    def label(self) -> str:
        return f"{self.a[0]}.{self.a[1]}|{self.b[0]}.{self.b[1]}"


@dataclass
class Assembly:
    """The assembled system ``T R = A X``, ``y = C_R R + C_X X``.

    Attributes
    ----------
    T : sympy.Matrix
        ``(n, n)`` matrix of the acceleration balances, m s^-2 N^-1.
    A : sympy.Matrix
        ``(n, m)`` drive matrix (acceleration per unit input).
    C_R : sympy.Matrix
        ``(p, n)`` output map from the reactions (output unit per N).
    C_X : sympy.Matrix
        ``(p, m)`` direct output map from the inputs.
    s : sympy.Symbol
        Laplace variable, rad/s.
    parameters : tuple of sympy.Symbol
        The parameter vector's order for numeric backends.
    unknowns, inputs, outputs : tuple of str
        Names of the reactions (rows/columns of ``T``), input channels
        (columns of ``A``) and output channels (rows of ``C_R``).
    blocks : list of (str, int, int)
        ``(joint label, first row, row count)`` of every joint, for plots of
        the structure of ``T``.
    output_units : tuple of str
        Unit of every output channel (``"m"`` or ``"rad"``).
    input_units : tuple of str
        Unit of every input channel (``"m"`` or ``"N"``).
    """

    T: sp.Matrix
    A: sp.Matrix
    C_R: sp.Matrix
    C_X: sp.Matrix
    s: sp.Symbol
    parameters: tuple
    unknowns: tuple
    inputs: tuple
    outputs: tuple
    blocks: list = field(default_factory=list)
    output_units: tuple = ()
    input_units: tuple = ()
    #: numeric implementations ``{name: callable(s) -> complex array}`` of the
    #: undefined sympy functions some elements use (tabulated data)
    functions: dict = field(default_factory=dict)
    #: the same system in better-conditioned coordinates for numeric backends
    #: (see :func:`_conditioned`), or ``None``
    conditioned: "Assembly | None" = None
    #: the numeric form bordered with the coordinates of low-rank elements (see :func:`_bordered`), or ``None``
    bordered: "Assembly | None" = None
    #: of a numeric form: ``{joint reaction: [(unknown, coefficient), ...]}``, the joint reactions as
    #: combinations of this form's first ``n`` unknowns (reactions not listed are unknowns themselves)
    joint_map: dict = field(default_factory=dict, repr=False, compare=False)
    #: every element's :class:`~e2esus.elements.base.Stamp` in :attr:`s`, by element name
    stamps: dict = field(default_factory=dict, repr=False, compare=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def cached(self, key, build):
        """``build()`` once per ``key``, kept on this assembly (evaluators, numeric stamps, ...).

        Everything derived from the assembled matrices (compiled evaluators,
        the mode finder's numeric stamps) lives here, so it is shared by
        every :class:`~e2esus.model.Model` built on this assembly (e.g. by
        ``with_params``) and dropped with it.
        """
        try:
            return self._cache[key]
        except KeyError:
            value = self._cache[key] = build()
            return value

    def for_numerics(self) -> "Assembly":
        """The form numeric backends should evaluate: :attr:`bordered`, else :attr:`conditioned`, if there is one.

        All forms have the same ``H(s)``; the conditioned one keeps the
        physics of nearly rigid light elements (a wire's end-to-end
        difference) in entries of their own, the bordered one (built on the
        conditioned one) keeps rigid bodies on many points sparse.
        """
        if self.bordered is not None:
            return self.bordered
        return self.conditioned if self.conditioned is not None else self

    def is_symmetric(self) -> bool:
        """True if ``T`` equals its transpose entry by entry (the same expressions; kept on the assembly).

        Reciprocal models are symmetric; the compiled elimination then
        computes each pair of updates once.
        """
        def check():
            T = self.T
            return all(T[i, j] == T[j, i] for i in range(T.rows) for j in range(i + 1, T.cols)
                       if T[i, j] != 0 or T[j, i] != 0)

        return self.cached("symmetric", check)

    @property
    def free_symbols(self) -> set:
        """All free symbols of ``T``, ``A``, ``C_R`` and ``C_X`` (each distinct sub-expression visited once:
        :func:`e2esus.dag.free_symbols`; kept on the assembly)."""
        from . import dag

        return set(self.cached("free-symbols", lambda: dag.free_symbols([*self.T, *self.A, *self.C_R, *self.C_X])))

    def check_symbols(self, source="<model>"):
        """Raise :class:`ModelError` naming any symbol that is neither ``s`` nor a parameter.

        The numeric backends call this before translating ``T``, ``A``,
        ``C_R`` and ``C_X``.

        Parameters
        ----------
        source : str
            Model file name for the error message.

        Raises
        ------
        ModelError
            Some free symbol of the matrices is neither :attr:`s` (rad/s)
            nor one of :attr:`parameters`; all of them are named.
        """
        allowed = set(self.parameters) | {self.s}
        extra = sorted(str(x) for x in self.free_symbols - allowed)
        if extra:
            raise ModelError(source, "parameters", f"undeclared symbol(s) {', '.join(extra)} in the assembled matrices")

    def subs(self, values: dict) -> "Assembly":
        """Return a copy with parameter values substituted (``{Symbol: number}``)."""
        sub = {k: (v if isinstance(v, sp.Basic) else sp.Float(float(v))) for k, v in values.items()}
        return Assembly(
            T=self.T.xreplace(sub), A=self.A.xreplace(sub), C_R=self.C_R.xreplace(sub),
            C_X=self.C_X.xreplace(sub), s=self.s,
            parameters=tuple(p for p in self.parameters if p not in sub),
            unknowns=self.unknowns, inputs=self.inputs, outputs=self.outputs,
            blocks=self.blocks, output_units=self.output_units, input_units=self.input_units,
            functions=self.functions,
            conditioned=None if self.conditioned is None else self.conditioned.subs(values),
            bordered=None if self.bordered is None else self.bordered.subs(values),
            stamps=self.stamps,
        )


def check_ports(elements, joints, source="<model>"):
    """Check that every joint joins two existing, compatible ports and that every port is joined.

    Raises
    ------
    ModelError
        Naming the joint (``connect``) or the unconnected port
        (``elements.NAME.PORT``).
    """
    by_name = {el.name: el for el in elements}
    used, pairs = set(), {}
    for k, j in enumerate(joints):
        for end in (j.a, j.b):
            if end[0] not in by_name:
                raise ModelError(source, "connect", f"unknown element {end[0]!r} in joint {j.label}")
            if end[1] not in by_name[end[0]].ports:
                raise ModelError(source, "connect",
                                 f"element {end[0]!r} has no port {end[1]!r} (ports: {', '.join(by_name[end[0]].ports)})")
        ea, eb = by_name[j.a[0]], by_name[j.b[0]]
        da, db = ea.port_dofs(j.a[1]), eb.port_dofs(j.b[1])
        if da != db:
            raise ModelError(source, "connect", f"joint {j.label} joins ports with components {da} and {db}")
        if j.a == j.b:
            raise ModelError(source, "connect", f"joint {j.label} joins a port to itself")
        if j.a[0] == j.b[0]:
            raise ModelError(source, f"connect[{k}]", f"joint {j.label} joins element {j.a[0]!r} to itself")
        pair = frozenset((j.a, j.b))
        if pair in pairs:
            raise ModelError(source, f"connect[{k}]", f"joint {j.label} is the same as joint {pairs[pair]} "
                             "(each pair of ports is joined once)")
        pairs[pair] = k
        used.add(j.a)
        used.add(j.b)
    for el in elements:
        for p in el.ports:
            if (el.name, p) not in used:
                raise ModelError(source, f"elements.{el.name}.{p}", "port is not connected to anything")
    for el in elements:
        for port in el.coincident_ports():
            _check_coincident(el, port, joints, by_name, source)


def _check_coincident(el, port, joints, by_name, source):
    """A port ``el`` serves (:meth:`~e2esus.elements.base.Element.coincident_ports`) is joined once, to a port at
    its own rest position (where both are known numbers)."""
    mine = [j for j in joints if port in (j.a, j.b)]
    name = f"{port[0]}.{port[1]}"
    if len(mine) != 1:
        raise ModelError(source, f"elements.{el.name}", f"the port {name} it serves is in {len(mine)} joints "
                         f"({', '.join(j.label for j in mine) or 'none'}): it must be joined once, by this element alone")
    j = mine[0]
    other = j.a if j.b == port else j.b
    pos = [by_name[e].port_position(p) for e, p in (port, other)]
    if any(v is None for v in pos):
        return
    if not all(sp.sympify(c).is_number for v in pos for c in v):
        return          # expressions of the parameters: the same point whenever they are the same expression
    num = [[complex(sp.sympify(c)) for c in v] for v in pos]
    size = 1 + max(abs(c) for v in num for c in v)
    if any(abs(x - y) > 1e-9 * size for x, y in zip(*num)):
        show = [[float(c.real) for c in v] for v in num]
        raise ModelError(source, f"elements.{el.name}", f"joins {name} at {show[0]} to {other[0]}.{other[1]} at "
                         f"{show[1]} (m, GRF): its two ends must be at one rest point")


def _carry(elements, joints, stamps, port_rows, row_of, served, by_name, s, source):
    """Give every carrier the compliant joints clamped to it (:meth:`~e2esus.elements.base.Element.carry`).

    A compliant joint's carrier is the element its served ports are joined
    to (a blade's body, or the structure point it hangs from).  The
    carrier's stamp then covers the served ports' rows as well
    (:attr:`~e2esus.elements.base.Stamp.served`): the rotation of the body
    turns the compliance's axis (``docs/blade.md``).  Stamps and rows are
    replaced in ``stamps`` and ``port_rows``.
    """
    from .elements.base import CarriedCompliance

    partners = {}
    for j in joints:
        partners.setdefault(j.a, []).append(j.b)
        partners.setdefault(j.b, []).append(j.a)
    carried = {}
    for el in elements:
        if el.name not in served:
            continue
        jc = stamps[el.name].joint_compliance
        Gc = jc.Gc
        if Gc is None or jc.V is None or Gc.is_zero_matrix:
            continue
        own = set(jc.ports)
        carriers = {q[0] for port in jc.ports for q in partners.get(port, ()) if q not in own}
        if len(carriers) != 1:
            raise ModelError(source, f"elements.{el.name}",
                             f"its served ports are joined to {', '.join(sorted(carriers)) or 'nothing'}: a compliant "
                             "joint is clamped to one body")
        carrier = carriers.pop()
        carried.setdefault(carrier, []).append(CarriedCompliance(el.name, tuple(jc.ports), jc.V, jc.K, Gc))
    for name, items in carried.items():
        el = by_name[name]
        st = el.carry(s, stamps[name], items)
        if st is stamps[name]:
            continue
        rows = port_rows[name] + [row_of[(e, p, d)] for e, p in st.served for d in by_name[e].port_dofs(p)]
        if st.Y.shape != (len(rows), len(rows)) or st.B.shape[0] != len(rows):
            raise ModelError(source, f"elements.{name}", f"stamp carrying {', '.join(c.element for c in items)} has "
                             f"shape {st.Y.shape}, expected {(len(rows),) * 2}")
        stamps[name], port_rows[name] = st, rows


def _add(d, key, value):
    """Collect the term ``value`` of entry ``key`` (summed once, by :func:`_summed`)."""
    if value == 0:
        return
    d.setdefault(key, []).append(value)


def _signed(c, value, products):
    """``c * value`` for a constant coefficient ``c`` (an incidence sign, or a sum of them).

    ``products``: the products already formed (``{(c, value): c * value}``; the forms of one assembly
    scale the same stamp entries by the same few constants).
    """
    if c == 1:
        return value
    hit = products.get((c, value))
    if hit is None:
        hit = products[(c, value)] = c * value
    return hit


def _summed(d):
    """The entries collected by :func:`_add`, each the sum of its terms (one ``Add`` per entry)."""
    return {k: v[0] if len(v) == 1 else sp.Add(*v) for k, v in d.items()}


def _conditioned(elements, s, P, port_rows, n, build):
    r"""The assembled system in modal coordinates of the elements that offer them.

    At low frequency a light wire is almost a rigid body: its two end
    accelerances ``s^2 C_same`` and ``s^2 C_cross`` both tend to
    ``1/(rho l)`` and agree to a relative ``(s'l)^2/2`` (1e-7 at 0.1 Hz for
    1 m of steel), while the pendulum physics lives in their difference.
    Stored as separate entries of ``T``, each rounded to double, that
    difference keeps only about nine digits.

    An element may therefore offer a *conditioned stamp* ``(Q_e, Z)``:
    a constant ``Q_e`` and ``Z = Q_e^T Y Q_e`` with every entry in a closed
    form of its own.  For a wire ``Q_e = [[1, 1], [0, -1]]`` (new unknowns:
    the sum of its end forces and minus its bottom force) and
    ``Z = s^2 [[C_same, C_odd], [C_odd, 2 C_odd]]`` with
    ``C_odd = C_same - C_cross = tanh(s'l/2)/(T s')`` computed directly.  If
    each of the element's port components is joined through exactly one
    reaction (sign ``sigma``) that no other such element claims, the change
    of unknowns ``R = Q R'`` with ``Q = diag(sigma) Q_e`` on those reactions
    turns its contribution ``Q^T P^T Y P Q`` into exactly ``Z``; all other
    contributions are transformed by the constant ``Q``.  The congruence
    leaves ``H = C_R Q (Q^T T Q)^{-1} Q^T A + C_X`` unchanged, and the small
    difference is now an entry computed to full precision (the elimination
    never has to form it from two nearly equal numbers).  ``Q_e`` is chosen
    so that ``T`` stays nearly as sparse: for a chain it becomes
    pentadiagonal-like (68 instead of 52 nonzeros for nine stages).

    Returns ``((T, A, C_R, C_X) as dicts, rename)`` or ``None`` when no
    element qualifies.
    """
    claimed, modal, qmap = set(), {}, {}
    for el in elements:
        ms = el.conditioned_stamp(s)
        if ms is None:
            continue
        Qe, Z = ms
        rows = port_rows[el.name]
        links = [P.get(r, ()) for r in rows]
        if any(len(lk) != 1 for lk in links):
            continue
        us = [lk[0][0] for lk in links]
        sg = [lk[0][1] for lk in links]
        if len(set(us)) != len(us) or claimed & set(us):
            continue
        claimed |= set(us)
        modal[el.name] = (us, Z)
        for i, ui in enumerate(us):
            qmap[ui] = [(us[j], sg[i] * Qe[i, j]) for j in range(len(us)) if Qe[i, j] != 0]
    if not modal:
        return None
    inc = {}
    for r, links in P.items():
        combo = {}
        for u, sgn in links:
            for v, c in qmap.get(u, [(u, 1)]):
                combo[v] = combo.get(v, 0) + sgn * c
        inc[r] = [(v, c) for v, c in combo.items() if c != 0]

    def rename(unknowns):
        out = list(unknowns)
        for name, (us, _) in modal.items():
            for k, u in enumerate(us):
                out[u] = f"{name}.mode{k}"
        return out

    return build(inc, modal), rename, (inc, modal), qmap


def _bordered(elements, stamps, n, build, incidence, plain):
    r"""The numeric system bordered with the coordinates of low-rank elements, if that is cheaper.

    A rigid body held at ``n`` points contributes a dense ``3n x 3n`` block
    ``E^T Y E`` to ``T``, and every joint on it is coupled to every other:
    the elimination fills in like a dense matrix of all of them.  Its stamp
    factors as ``Y = G M^{-1} G^T`` (rank six).  Keeping its generalised
    accelerations ``q = M^{-1} (G^T F + B_q u)`` as unknowns gives the
    equivalent bordered system

    .. math::

        \begin{pmatrix} T_0 & E^T G\\ G^T E & -M \end{pmatrix}
        \begin{pmatrix} R\\ q \end{pmatrix}
        = \begin{pmatrix} A_0\\ -B_q \end{pmatrix} X ,

    whose Schur complement on ``R`` is ``T`` again (so ``H`` is unchanged),
    and which is sparse: a wire's reactions couple only to the coordinates
    of the two bodies at its ends.  Eliminating the reactions first leaves
    a matrix over the body coordinates with the band of the chain of bodies
    (24 x 24 for a quadruple pendulum), so the work grows linearly with the
    number of wires and bodies instead of with the cube of the number of
    joints.  The element's own outputs are read from ``q``
    (:attr:`~e2esus.elements.base.LowRank.outputs`: a CM displacement is
    ``a_cm / s^2``), the others keep their rows over ``R``.

    A compliant joint in factored form (a blade:
    :attr:`~e2esus.elements.base.JointCompliance.V`, ``K``) is bordered the
    same way with its loads ``lam = s^2 K^{-1} V^T f``: rows
    ``V^T E R - K lam / s^2 = 0`` instead of ``E^T (s^2 C) E``, which would
    couple every pair of the wires it holds.

    The form is used when the minimum-degree elimination
    (:func:`~e2esus.ordering.pivot_order`) of the bordered pattern costs
    fewer multiply-adds than that of ``T``; otherwise ``None``.

    Parameters
    ----------
    incidence : dict or (dict, dict)
        The incidence of the unbordered numeric form: ``P`` itself, or
        ``(inc, modal)`` of the conditioned form.
    plain : dict
        The entries of that form's ``T`` (its pattern is what the bordered one is weighed against).
    """
    from .ordering import elimination_cost

    def rank(st):
        if st.low_rank is not None:
            return st.low_rank.M.rows, st.low_rank.names
        jc = st.joint_compliance
        if jc is not None and jc.V is not None and jc.C is not None:
            return jc.V.cols, tuple(f"load{k}" for k in range(jc.V.cols)) if jc.V.cols > 1 else ("load",)
        return None

    cands = [el for el in elements if rank(stamps[el.name]) is not None]
    if not cands:
        return None
    inc, modal = (incidence, None) if not isinstance(incidence, tuple) else incidence
    bordered, names, q = {}, [], n
    for el in cands:
        r, labels = rank(stamps[el.name])
        bordered[el.name] = q
        labels = labels or tuple(f"q{k}" for k in range(r))
        names.extend(f"{el.name}.{lbl}" for lbl in labels)
        q += r
    border = build(inc, modal, bordered)
    cost_plain = elimination_cost(set(plain), n)
    cost_border = elimination_cost(set(border[0]), q)
    if cost_border is None or (cost_plain is not None and cost_border >= cost_plain):
        return None
    return border, names


def assemble(elements, joints, parameters, outputs=None, source="<model>", s=S) -> Assembly:
    """Stamp every element and assemble ``T``, ``A``, ``C_R``, ``C_X``.

    Parameters
    ----------
    elements : sequence of Element
        The elements; names must be unique.
    joints : sequence of Joint
        Connections between ports.
    parameters : sequence of sympy.Symbol
        The model's parameter Symbols (order of the numeric parameter vector).
    outputs : sequence of str, optional
        Output channels to build; default: every element's port outputs
        followed by its extra outputs.
    source : str
        Model file name for error messages.
    s : sympy.Symbol
        Laplace variable (rad/s).

    Returns
    -------
    Assembly
    """
    by_name = {}
    for el in elements:
        if el.name in by_name:
            raise ModelError(source, f"elements.{el.name}", "duplicate element name")
        by_name[el.name] = el
    if not elements:
        raise ModelError(source, "elements", "the model has no elements")

    # -- global port-component rows ------------------------------------
    row_of = {}      # (element, port, dof) -> global row
    n_rows = 0
    for el in elements:
        for p in el.ports:
            for d in el.port_dofs(p):
                row_of[(el.name, p, d)] = n_rows
                n_rows += 1

    # -- reactions (unknowns) and signed incidence P -------------------
    check_ports(elements, joints, source)
    unknowns, blocks = [], []
    P = {}           # row -> list of (unknown, sign)
    for j in joints:
        ea = by_name[j.a[0]]
        first = len(unknowns)
        dofs = ea.port_dofs(j.a[1])
        for d in dofs:
            u = len(unknowns)
            unknowns.append(f"R[{j.label}].{d}")
            P.setdefault(row_of[(j.a[0], j.a[1], d)], []).append((u, 1))
            P.setdefault(row_of[(j.b[0], j.b[1], d)], []).append((u, -1))
        blocks.append((j.label, first, len(dofs)))

    # -- inputs ----------------------------------------------------------
    inputs, input_units, owner = [], [], {}
    for el in elements:
        names, units = el.inputs(), el.input_units()
        if len(units) != len(names):
            raise ModelError(source, f"elements.{el.name}", f"{len(names)} inputs but {len(units)} input units")
        for name, unit in zip(names, units):
            if name in owner:
                raise ModelError(source, f"elements.{el.name}", f"input channel {name!r} is also defined by {owner[name]!r}")
            owner[name] = el.name
            inputs.append(name)
            input_units.append(unit)
    col_of = {name: k for k, name in enumerate(inputs)}

    n, m = len(unknowns), len(inputs)
    stamps, port_rows = {}, {}
    for el in elements:
        st = el.stamp(s)
        rows = [row_of[(el.name, p, d)] for p in el.ports for d in el.port_dofs(p)]
        for e, p in st.served:       # rows of other elements' ports its stamp covers (a blade with mass)
            if e not in by_name or p not in by_name[e].ports:
                raise ModelError(source, f"elements.{el.name}", f"serves the port {e}.{p}, which does not exist")
            rows.extend(row_of[(e, p, d)] for d in by_name[e].port_dofs(p))
        if st.Y.shape != (len(rows), len(rows)):
            raise ModelError(source, f"elements.{el.name}", f"stamp has shape {st.Y.shape}, expected {(len(rows),) * 2}")
        cols = [col_of[c] for c in el.inputs()]
        if st.B.shape != (len(rows), len(cols)):
            raise ModelError(source, f"elements.{el.name}", f"input map has shape {st.B.shape}, expected {(len(rows), len(cols))}")
        stamps[el.name], port_rows[el.name] = st, rows
        if st.low_rank is not None:
            lr = st.low_rank
            r = lr.M.rows
            if lr.G.shape != (len(rows), r) or lr.M.shape != (r, r) or lr.Bq.shape != (r, len(cols)):
                raise ModelError(source, f"elements.{el.name}",
                                 f"factored stamp has shapes G {lr.G.shape}, M {lr.M.shape}, Bq {lr.Bq.shape} "
                                 f"for {len(rows)} port components and {len(cols)} inputs")
    served = {}      # element -> served port-component rows
    for el in elements:
        jc = stamps[el.name].joint_compliance
        if jc is None:
            continue
        srows = []
        for e, p in jc.ports:
            if e not in by_name or p not in by_name[e].ports:
                raise ModelError(source, f"elements.{el.name}", f"serves the port {e}.{p}, which does not exist")
            srows.extend(row_of[(e, p, d)] for d in by_name[e].port_dofs(p))
        if jc.C is not None and jc.C.shape != (len(srows), len(srows)):
            raise ModelError(source, f"elements.{el.name}",
                             f"joint compliance has shape {jc.C.shape}, expected {(len(srows),) * 2}")
        served[el.name] = srows
    _carry(elements, joints, stamps, port_rows, row_of, served, by_name, s, source)

    # -- outputs -----------------------------------------------------------
    available = {}
    for el in elements:
        st, rows = stamps[el.name], port_rows[el.name]
        local = {(p, d): i for i, (p, d) in enumerate((p, d) for p in el.ports for d in el.port_dofs(p))}
        cols = [col_of[c] for c in el.inputs()]
        for ch, (p, d) in el.port_outputs().items():
            available[ch] = ("port", el, local[(p, d)], rows, cols, "m")
        for eo in st.extra_outputs:
            available[f"{el.name}.{eo.name}"] = ("extra", el, eo, rows, cols, eo.unit or "m")
    if outputs is None:
        outputs = list(available)
    else:
        for o in outputs:
            if o not in available:
                raise ChannelError(source, "outputs", f"unknown output channel {o!r} (known: {', '.join(available)})")
    p_out = len(outputs)
    products = {}

    def build(inc, modal=None, bordered=None):
        """Stamp every element through the incidence ``inc`` (row -> [(unknown, coefficient)]).

        Elements in ``modal`` ({name: (unknowns, Z)}) contribute ``Z`` on
        their own unknowns instead of ``E^T Y E``; elements in ``bordered``
        ({name: first unknown of its coordinates}) contribute their factored
        stamp (:class:`~e2esus.elements.base.LowRank`) on unknowns of their own.
        """
        modal = modal or {}
        bordered = bordered or {}
        T, A, CR, CX = {}, {}, {}, {}
        for el in elements:
            st, rows = stamps[el.name], port_rows[el.name]
            cols = [col_of[c] for c in el.inputs()]
            stamped = el.name in served and st.joint_compliance.C is not None
            if stamped and el.name in bordered:
                # a factored compliant joint: its r loads lam = s^2 K^-1 V^T f as unknowns of their own
                q0, jc = bordered[el.name], st.joint_compliance
                srows, V = served[el.name], jc.V
                for a in range(V.cols):
                    for b in range(V.cols):
                        _add(T, (q0 + a, q0 + b), -jc.K[a, b] / s**2)
                for i, ri in enumerate(srows):
                    for ui, si in inc.get(ri, ()):
                        for a in range(V.cols):
                            if V[i, a] != 0:
                                _add(T, (ui, q0 + a), _signed(si, V[i, a], products))
                                _add(T, (q0 + a, ui), _signed(si, V[i, a], products))
            elif stamped:
                # a compliant joint: like an accelerance s^2 C at the served ports
                srows, C = served[el.name], st.joint_compliance.C
                for i, ri in enumerate(srows):
                    for k, rk in enumerate(srows):
                        if C[i, k] == 0:
                            continue
                        for ui, si in inc.get(ri, ()):
                            for uk, sk in inc.get(rk, ()):
                                _add(T, (ui, uk), _signed(si * sk, s**2 * C[i, k], products))
            if el.name in bordered and st.low_rank is not None:
                q0, lr = bordered[el.name], st.low_rank
                r = lr.M.rows
                for a in range(r):
                    for b in range(r):
                        _add(T, (q0 + a, q0 + b), -lr.M[a, b])
                    for c, col in enumerate(cols):
                        _add(A, (q0 + a, col), -lr.Bq[a, c])
                for i, ri in enumerate(rows):
                    for ui, si in inc.get(ri, ()):
                        for a in range(r):
                            if lr.G[i, a] != 0:
                                _add(T, (ui, q0 + a), _signed(si, lr.G[i, a], products))
                                _add(T, (q0 + a, ui), _signed(si, lr.G[i, a], products))
                continue
            if el.name in modal:
                us, Z = modal[el.name]
                for a, ua in enumerate(us):
                    for b, ub in enumerate(us):
                        _add(T, (ua, ub), Z[a, b])
            for i, ri in enumerate(rows):
                for ui, si in inc.get(ri, ()):
                    if el.name not in modal:
                        for k, rk in enumerate(rows):
                            yv = st.Y[i, k]
                            if yv == 0:
                                continue
                            for uk, sk in inc.get(rk, ()):
                                _add(T, (ui, uk), _signed(si * sk, yv, products))
                    for c, col in enumerate(cols):
                        _add(A, (ui, col), _signed(-si, st.B[i, c], products))
        for oi, o in enumerate(outputs):
            kind, el, what, rows, cols, _unit = available[o]
            st = stamps[el.name]
            if el.name in bordered and st.low_rank is not None and o in st.low_rank.outputs:
                q0, row = bordered[el.name], st.low_rank.outputs[o]
                for a in range(row.cols):
                    _add(CR, (oi, q0 + a), row[0, a])
                continue
            if kind == "port":
                frow = st.Y[what, :] / s**2
                irow = st.B[what, :] / s**2
            else:
                frow, irow = what.force_row, what.input_row
            for k, rk in enumerate(rows):
                if frow[k] == 0:
                    continue
                for uk, sk in inc.get(rk, ()):
                    _add(CR, (oi, uk), _signed(sk, frow[k], products))
            for c, col in enumerate(cols):
                _add(CX, (oi, col), irow[c])
        return _summed(T), _summed(A), _summed(CR), _summed(CX)

    T, A, CR, CX = build(P)
    numeric = _conditioned(elements, s, P, port_rows, n, build)
    bordered = _bordered(elements, stamps, n, build, P if numeric is None else numeric[2],
                         T if numeric is None else numeric[0][0])

    def _mat(d, shape):
        M = sp.zeros(*shape)
        for (i, k), v in d.items():
            M[i, k] = v
        return M

    extra = dict(s=s, parameters=tuple(parameters), inputs=tuple(inputs), outputs=tuple(outputs),
                 output_units=tuple(available[o][5] for o in outputs), input_units=tuple(input_units),
                 functions={k: v for el in elements for k, v in el.numeric_functions().items()},
                 stamps=dict(stamps))
    cond = None
    if numeric is not None:
        (Tn, An, CRn, CXn), names, _inc, qmap = numeric
        cond = Assembly(T=_mat(Tn, (n, n)), A=_mat(An, (n, m)), C_R=_mat(CRn, (p_out, n)), C_X=_mat(CXn, (p_out, m)),
                        unknowns=tuple(names(unknowns)), blocks=blocks, **extra)
        cond.joint_map = qmap
    border = None
    if bordered is not None:
        (Tb, Ab, CRb, CXb), extra_unknowns = bordered
        nb = n + len(extra_unknowns)
        base = cond.unknowns if cond is not None else tuple(unknowns)
        border = Assembly(T=_mat(Tb, (nb, nb)), A=_mat(Ab, (nb, m)), C_R=_mat(CRb, (p_out, nb)),
                          C_X=_mat(CXb, (p_out, m)), unknowns=tuple(base) + tuple(extra_unknowns),
                          blocks=blocks, **extra)
        border.joint_map = cond.joint_map if cond is not None else {}
    return Assembly(
        T=_mat(T, (n, n)), A=_mat(A, (n, m)), C_R=_mat(CR, (p_out, n)), C_X=_mat(CX, (p_out, m)),
        unknowns=tuple(unknowns), blocks=blocks, conditioned=cond, bordered=border, **extra,
    )

