"""One structure, every selection: the point functions of the whole map ``H`` in one solve direction.

:func:`build_structure_parts` translates every output and input of an
assembly into one point function per solve direction
(:func:`solve_direction`).  Entry ``(i, j)`` of that map is the same
expression as in a selection's own function
(:func:`~e2esus.backends.point_function.build_point_function` solved in the
same direction), so a selection sliced from it has the same values bit for
bit; the points it would recompute with Smith's algorithm are found from
range flags kept per row, column and entry (:class:`StructureLayout`).  A
model whose whole map costs more than :data:`WHOLE_MAP_LIMIT` per point
(:func:`whole_map_cost`) gets a library per selection instead.
"""

from __future__ import annotations

import casadi as ca

from ..errors import BackendError
from .point_function import POINT_NAME, PointFunctions, lu_products
from .translate import Translator

__all__ = ["DIRECTIONS", "WHOLE_MAP_LIMIT", "solve_direction", "StructureLayout", "StructureParts",
           "build_structure_parts", "whole_map_cost"]

#: Solve directions of the elimination: ``C_R (T^{-1} A)`` and ``(T^{-T} C_R^T)^T A``.
DIRECTIONS = ("forward", "transposed")

#: Above this many complex multiply-adds per point (:func:`whole_map_cost`), a selection gets a library of its own
#: instead of a slice of the whole map: compiling every input and output of a large model costs more than
#: compiling each selection it is asked for.
WHOLE_MAP_LIMIT = 40_000


def solve_direction(n_out, n_in):
    """Direction in which a selection of ``n_out`` outputs and ``n_in`` inputs is solved.

    :func:`~e2esus.backends.point_function.build_point_function` solves for
    the smaller of the two sets: ``"transposed"`` (the output rows are the
    right-hand sides) when ``n_out < n_in``, else ``"forward"``.

    Parameters
    ----------
    n_out, n_in : int
        Outputs and inputs of the selection.

    Returns
    -------
    str
        One of :data:`DIRECTIONS`.
    """
    return "transposed" if int(n_out) < int(n_in) else "forward"


class StructureLayout:
    """What a structure library computes, beyond its code: shape and flag groups.

    Attributes
    ----------
    direction : str
        ``"forward"`` or ``"transposed"``.
    shape : (int, int)
        ``(n_out, n_in)`` of the whole map.
    groups : tuple of tuple
        Flag groups in the order of the output ``bad`` (empty without range
        flags): ``("T",)`` (translation of ``T``), ``("pivots",)`` (pivots of
        the elimination), ``("in", j)`` (column ``j`` of ``A``), ``("out", i)``
        (row ``i`` of ``C_R``) and ``("cx", i, j)`` (entry of ``C_X``).
    a_cols, cr_rows : frozenset of int
        Columns of ``A`` and rows of ``C_R`` with a structurally nonzero entry.
    """

    def __init__(self, direction, shape, groups, a_cols, cr_rows):
        self.direction = direction
        self.shape = tuple(int(x) for x in shape)
        self.groups = tuple(tuple(g) for g in groups)
        self.a_cols = frozenset(int(j) for j in a_cols)
        self.cr_rows = frozenset(int(i) for i in cr_rows)

    def group_indices(self, out_idx, in_idx):
        """Positions in ``bad`` of the flag groups a selection checks.

        They hold exactly the flags :func:`~e2esus.backends.point_function.build_point_function` sums into
        ``bad`` for the selection ``out_idx x in_idx``: those of ``T``, of the
        pivots if that function eliminates at all (some selected row of
        ``C_R`` and column of ``A`` are structurally nonzero), and those of
        the selected columns of ``A``, rows of ``C_R`` and entries of ``C_X``.
        """
        outs, ins = set(out_idx), set(in_idx)
        solves = bool(outs & self.cr_rows) and bool(ins & self.a_cols)
        keep = []
        for g, key in enumerate(self.groups):
            kind = key[0]
            if (kind == "T" or (kind == "pivots" and solves) or (kind == "in" and key[1] in ins)
                    or (kind == "out" and key[1] in outs)
                    or (kind == "cx" and key[1] in outs and key[2] in ins)):
                keep.append(g)
        return keep

    def to_json(self):
        """A JSON-able dict (see :meth:`from_json`)."""
        return {"direction": self.direction, "shape": list(self.shape), "groups": [list(g) for g in self.groups],
                "a_cols": sorted(self.a_cols), "cr_rows": sorted(self.cr_rows)}

    @classmethod
    def from_json(cls, data):
        """The layout :meth:`to_json` wrote."""
        return cls(data["direction"], data["shape"], data["groups"], data["a_cols"], data["cr_rows"])


class StructureParts(PointFunctions):
    """:class:`PointFunctions` of every output and input in one solve direction.

    ``point(f, c) -> H[, bad]`` computes all ``n_out x n_in`` entries as
    :func:`~e2esus.backends.point_function.build_point_function` computes a selection solved in the same
    direction: entry ``(i, j)`` is the same expression, hence the same value
    bit for bit, whichever rows and columns a selection keeps.  With range
    flags, ``bad`` has one entry per flag group of ``layout``, the
    number of that group's flags raised at the point.

    Attributes
    ----------
    layout : StructureLayout
        Direction, shape and flag groups.
    """

    def __init__(self, prep, point, layout):
        super().__init__(prep, point, layout.shape)
        self.layout = layout


def _reciprocal_users(made, groups, f, c):
    """Which of the reciprocals ``made`` the expressions of each group use.

    Parameters
    ----------
    made : list of CSX
        Reciprocals (their ``re`` and ``im`` nodes are looked for).
    groups : list of list of casadi.SX
        Scalar expressions of each group.
    f, c : casadi.SX
        The symbols the expressions depend on.

    Returns
    -------
    list of int
        Per group, a bit set (bit ``m`` for ``made[m]``).
    """
    seeds = []
    for z in made:
        seeds += [z.re, z.im]
    outs = [ca.densify(ca.SX(x)) for x in seeds] + [ca.densify(ca.vertcat(*g)) if g else ca.SX(0, 1)
                                                   for g in groups]
    fn = ca.Function("e2esus_users", [f, c], outs)
    n_seed = len(seeds)
    n_instr = fn.n_instructions()
    ops = [fn.instruction_id(k) for k in range(n_instr)]
    ins = [fn.instruction_input(k) for k in range(n_instr)]
    res = [fn.instruction_output(k) for k in range(n_instr)]
    # pass 1: the instruction computing each seed (the last one writing the
    # work variable that the seed's output instruction reads)
    writer, seed_of = {}, {}
    for k in range(n_instr):
        if ops[k] == ca.OP_OUTPUT:
            if res[k][0] < n_seed and ins[k][0] in writer:
                w = writer[ins[k][0]]
                seed_of[w] = seed_of.get(w, 0) | (1 << (res[k][0] // 2))
        else:
            for w in res[k]:
                writer[w] = k
    # pass 2: propagate the bits in evaluation order
    bits = {}
    used = [0] * len(groups)
    for k in range(n_instr):
        op = ops[k]
        if op == ca.OP_OUTPUT:
            if res[k][0] >= n_seed:
                used[res[k][0] - n_seed] |= bits.get(ins[k][0], 0)
            continue
        acc = seed_of.get(k, 0)
        if op not in (ca.OP_INPUT, ca.OP_CONST):
            for w in ins[k]:
                if w >= 0:
                    acc |= bits.get(w, 0)
        for w in res[k]:
            bits[w] = acc
    return used


def build_structure_parts(assembly, direction, *, source="<model>", fast=False, name=POINT_NAME):
    """The point functions of every output and input, in one solve direction.

    Parameters
    ----------
    assembly : Assembly
        Assembled model.
    direction : {"forward", "transposed"}
        See :func:`solve_direction`.
    source : str
        Model file name for error messages.
    fast : bool
        As for :func:`~e2esus.backends.point_function.build_point_function`; the range flags are summed per
        group (:class:`StructureLayout`).  A flag belongs to every group whose
        expressions use its reciprocal, and to the group whose translation
        made it.
    name : str
        Function name.

    Returns
    -------
    StructureParts
        ``point(f [Hz], c) -> H[2*n_out*n_in][, bad[n_groups]]``, ``H`` with Re
        and Im interleaved, row-major (output, input).
    """
    if direction not in DIRECTIONS:
        raise BackendError(f"unknown solve direction {direction!r} (use {' or '.join(DIRECTIONS)})")
    assembly.check_symbols(source)
    n = assembly.T.rows
    pout, k = len(assembly.outputs), len(assembly.inputs)
    f = ca.SX.sym("f")
    p = ca.SX.sym("p", len(assembly.parameters))
    flags = [] if fast else None
    tr = Translator(assembly.s, assembly.parameters, f, p, source, hoist=True, flags=flags,
                    tables=getattr(assembly, "functions", None))
    made, made_flags, created = [], [], {}
    current = [None]      # the group being translated
    if fast:
        # every range flag of a translation comes from Translator.reciprocal:
        # keep each reciprocal with its flags and the group that made it
        plain = tr.reciprocal

        def reciprocal(value):
            before = len(flags)
            out = plain(value)
            if len(flags) > before:
                created.setdefault(current[0], []).append(len(made))
                made.append(out)
                made_flags.append(flags[before:])
            return out

        tr.reciprocal = reciprocal

    def entries(M, group_of):
        out = {}
        for i in range(M.rows):
            for j in range(M.cols):
                e = M[i, j]
                if e != 0:
                    current[0] = group_of(i, j)
                    out[(i, j)] = tr(e)
        return out

    T = entries(assembly.T, lambda i, j: ("T",))
    A = entries(assembly.A, lambda i, j: ("in", j))
    CR = entries(assembly.C_R, lambda i, j: ("out", i))
    CX = entries(assembly.C_X, lambda i, j: ("cx", i, j))
    if fast and sum(len(fl) for fl in made_flags) != len(flags):
        raise BackendError("a range flag of the translation did not come from Translator.reciprocal")
    c = ca.vertcat(*tr.hoisted_symbols) if tr.hoisted_symbols else ca.SX(0, 1)
    prep_out = ca.vertcat(*tr.hoisted_values) if tr.hoisted_values else ca.SX(0, 1)
    prep = ca.Function(f"{name}_prep", [p], [ca.cse(ca.densify(prep_out))], ["p"], ["c"])

    H = {key: v for key, v in CX.items()}
    pivots = [] if fast else None
    if n and CR and A:
        lu_products(T, n, A, k, CR, pout, H, direction == "transposed", pivots, False)

    zero = ca.SX(0.0)
    flat = []
    for i in range(pout):
        for b in range(k):
            v = H.get((i, b))
            flat += [v.re, v.im] if v is not None else [zero, zero]
    outs = [ca.densify(ca.vertcat(*flat)) if flat else ca.SX(0, 1)]
    names = ["H"]
    groups = []
    if fast:
        keys = [("T",)] + [("in", j) for j in range(k)] + [("out", i) for i in range(pout)]
        keys += [("cx", i, j) for (i, j) in CX]
        members = {("T",): [x for v in T.values() for x in (v.re, v.im)]}
        for (_, j), v in A.items():
            members.setdefault(("in", j), []).extend((v.re, v.im))
        for (i, _), v in CR.items():
            members.setdefault(("out", i), []).extend((v.re, v.im))
        for key, v in CX.items():
            members[("cx",) + key] = [v.re, v.im]
        used = (_reciprocal_users(made, [members.get(key, []) for key in keys], f, c) if made
                else [0] * len(keys))
        bad = {}
        for key, bitset in zip(keys, used):
            for m in created.get(key, ()):
                bitset |= 1 << m
            fl = [x for m in range(len(made)) if bitset >> m & 1 for x in made_flags[m]]
            if fl or key == ("T",):
                bad[key] = fl
        bad[("pivots",)] = pivots
        groups = [key for key in [("T",), ("pivots",)] + keys[1:] if key in bad]
        sums = []
        for key in groups:
            acc = ca.SX(0.0)
            for x in bad[key]:
                acc = acc + x
            sums.append(acc)
        outs.append(ca.densify(ca.vertcat(*sums)))
        names.append("bad")
    point = ca.Function(name, [f, c], ca.cse(outs), ["f", "c"], names)
    layout = StructureLayout(direction, (pout, k), groups, {j for (_, j) in A}, {i for (i, _) in CR})
    return StructureParts(prep, point, layout)


def whole_map_cost(assembly):
    """Complex multiply-adds per point of the whole map ``H`` of an assembly's numeric form.

    The elimination of ``T`` (:func:`~e2esus.ordering.solve_cost`) with the
    smaller of the input and output sets as right-hand sides, plus the
    products with the other set.  Kept on the assembly.

    Parameters
    ----------
    assembly : Assembly
        Assembled model (its numeric form is costed).

    Returns
    -------
    int
    """
    from ..ordering import solve_cost

    def build():
        asm = assembly.for_numerics()
        n = asm.T.rows
        pattern = {(i, j) for i in range(n) for j in range(n) if asm.T[i, j] != 0}
        k, p = len(asm.inputs), len(asm.outputs)
        cost = solve_cost(pattern, n, min(k, p))
        return (cost or n**3) + k * p * max(1, n // 4)

    return assembly.cached("compiled:whole-map-cost", build)

