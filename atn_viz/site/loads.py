"""The beam between the columns as a structure (PyNiteFEA): influence lines of the column
reactions, and the reactions of a moving load history (docs/site.md, "Loads").

The beam is modelled straight along its arc length ``s`` (spans as the columns give them),
on pinned bearings at the columns, ``"continuous"`` over them or ``"simple"`` (each span
released at both ends). A point load inside a span enters the nodes as fixed-end forces,
cubic in its position, so each reaction's influence line is a cubic in each span: the
model is solved for unit loads at three points of every span and the cubic through them
and the span's ends is exact (a fourth point would be redundant). No simulator here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atn_viz.site.columns import ColumnSpec

Array = NDArray[np.float64]

#: where in each span the unit loads are put, as fractions of the span
PROBES = (0.25, 0.5, 0.75)
#: the beam's steel (PyNite wants a material; only E I matters to the reactions)
E_PA = 210e9
G_PA = 81e9


@dataclass(frozen=True)
class InfluenceLines:
    """Influence lines: ``coefficients[j, k]`` are the cubic's coefficients (in
    ``t = (s − start_k) / span_k``, highest power first) of column ``j``'s reaction to a
    unit downward load in span ``k``, shape (columns, spans, 4); ``moment_coefficients``
    the same for the beam's bending moment over column ``j`` (sagging positive, m per N)."""

    column_s_m: Array
    span_start_m: Array
    span_m: Array
    coefficients: Array
    closed_length_m: float | None
    moment_coefficients: Array | None = None

    def at(self, s_m: Array) -> Array:
        """Every column's reaction to a unit load at each of ``s_m``, shape (columns, n)."""
        return self._evaluate(self.coefficients, s_m)

    def moments_at(self, s_m: Array) -> Array:
        """The beam's bending moment over every column for a unit load at each of ``s_m``
        (N·m per N), shape (columns, n)."""
        assert self.moment_coefficients is not None
        return self._evaluate(self.moment_coefficients, s_m)

    def _evaluate(self, coefficients: Array, s_m: Array) -> Array:
        s = np.asarray(s_m, dtype=float)
        if self.closed_length_m is not None:
            s = self.span_start_m[0] + np.mod(s - self.span_start_m[0], self.closed_length_m)
        k = np.clip(np.searchsorted(self.span_start_m, s, "right") - 1, 0, len(self.span_m) - 1)
        t = (s - self.span_start_m[k]) / self.span_m[k]
        outside = (t < -1e-9) | (t > 1.0 + 1e-9)
        c = coefficients[:, k, :]  # (columns, n, 4)
        out = ((c[..., 0] * t + c[..., 1]) * t + c[..., 2]) * t + c[..., 3]
        out[:, outside] = 0.0
        return out


#: how the beam is solved: PyNiteFEA's frame model, or the three-moment equation
SOLVERS = ("pynite", "three_moment")


def influence_lines(
    column_s_m: Array,
    spec: ColumnSpec,
    closed_length_m: float | None,
    loaded_spans: NDArray[np.intp] | None = None,
    solver: str = "pynite",
) -> InfluenceLines:
    """The reactions' influence lines for columns at ``column_s_m`` (ascending); a closed
    guideway's last span runs back to the first column. Only ``loaded_spans`` (indices;
    default all) get probes: the lines are zero in the others.

    ``solver``: ``"pynite"`` solves the beam as a PyNiteFEA frame model (pinned bearings;
    for ``beam = "simple"`` every member released in bending at both ends), one load
    combination per probe; ``"three_moment"`` solves Clapeyron's three-moment equation for
    the support moments (exact for a continuous beam of uniform E I on rigid supports; a
    simple beam's support moments are zero). The two agree to rounding
    (tests/test_loads.py).
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver {solver!r}: expected one of {SOLVERS}")
    cs = np.asarray(column_s_m, dtype=float)
    ends = np.append(cs, cs[0] + closed_length_m) if closed_length_m is not None else cs
    spans = np.diff(ends)
    loaded = (
        np.arange(len(spans)) if loaded_spans is None else np.asarray(loaded_spans, dtype=np.intp)
    )
    probe = _pynite_probes if solver == "pynite" else _three_moment_probes
    reactions, moments = probe(ends, spans, loaded, spec.beam == "simple", spec.stiffness_Nm2)
    if closed_length_m is not None:  # the last node is the first column again
        reactions[0] += reactions[-1]
        reactions = reactions[:-1]
        moments = moments[:-1]  # the beam's ends (its joint at the first column): M = 0
    n_cols = reactions.shape[0]
    coefficients = np.zeros((n_cols, len(spans), 4))
    moment_coefficients = np.zeros((n_cols, len(spans), 4))
    t = np.array([0.0, *PROBES, 1.0])
    V = np.vander(t, 4)
    pinv = np.linalg.pinv(V)  # the least-squares cubic through the five values
    for k in loaded:
        left, right = k, (k + 1) % n_cols if closed_length_m is not None else k + 1
        values = np.zeros((n_cols, len(t)))
        values[:, 1:-1] = reactions[:, k]
        values[left, 0] = 1.0
        values[right, -1] = 1.0
        coefficients[:, k] = values @ pinv.T
        values = np.zeros((n_cols, len(t)))  # a load over a bearing bends nothing
        values[:, 1:-1] = moments[:, k]
        moment_coefficients[:, k] = values @ pinv.T
    return InfluenceLines(cs, ends[:-1], spans, coefficients, closed_length_m, moment_coefficients)


def _pynite_probes(
    ends: Array, spans: Array, loaded: NDArray[np.intp], simple: bool, stiffness_Nm2: float
) -> tuple[Array, Array]:
    """Reactions at every node, by PyNiteFEA, and the beam's bending moment there (sagging
    positive) from them by statics, ``M(x_i) = Σ_{x_j < x_i} R_j (x_i − x_j) − (x_i − a)⁺``
    for the unit load at ``a``; each shape (nodes, spans, probes), for a unit downward load
    at each probe of each loaded span."""
    from Pynite import FEModel3D

    model = FEModel3D()
    model.add_material("steel", E_PA, G_PA, 0.3, 7850.0)
    inertia = stiffness_Nm2 / E_PA
    model.add_section("beam", 0.05, inertia, inertia, 2.0 * inertia)
    for i, s in enumerate(ends):
        model.add_node(f"N{i}", float(s), 0.0, 0.0)
        # pinned bearings; the first also holds the beam along and about its axis; with
        # every member released at its ends (simple spans) a node's bending rotations
        # carry nothing and are held so the stiffness stays regular
        model.def_support(f"N{i}", i == 0, True, True, i == 0, simple, simple)
    for k in range(len(spans)):
        model.add_member(f"M{k}", f"N{k}", f"N{k + 1}", "steel", "beam")
        if simple:
            model.def_releases(f"M{k}", Ryi=True, Rzi=True, Ryj=True, Rzj=True)
    for k in loaded:
        for p, frac in enumerate(PROBES):
            case = f"S{k}P{p}"
            model.add_member_pt_load(f"M{k}", "FY", -1.0, float(frac * spans[k]), case=case)
            model.add_load_combo(case, {case: 1.0})
    model.analyze_linear(check_statics=False, check_stability=False)
    reactions = np.zeros((len(ends), len(spans), len(PROBES)))
    for i in range(len(ends)):
        rxn = model.nodes[f"N{i}"].RxnFY
        for k in loaded:
            for p in range(len(PROBES)):
                reactions[i, k, p] = rxn[f"S{k}P{p}"]
    moments = np.zeros_like(reactions)
    if not simple:  # over each node, from the FE reactions left of it (statics)
        lever = np.maximum(ends[:, None] - ends[None, :], 0.0)  # (node, node left of it)
        for k in loaded:
            for p, frac in enumerate(PROBES):
                at = ends[k] + frac * spans[k]
                moments[:, k, p] = lever @ reactions[:, k, p] - np.maximum(ends - at, 0.0)
    return reactions, moments


def _three_moment_probes(
    ends: Array, spans: Array, loaded: NDArray[np.intp], simple: bool, stiffness_Nm2: float
) -> tuple[Array, Array]:
    """The same reactions by the three-moment equation: at each interior support ``i``,
    ``M_{i−1} L_{i−1} + 2 M_i (L_{i−1} + L_i) + M_{i+1} L_i = −P a (L² − a²)/L`` for a
    load ``P`` at ``a`` from the left end of the span left of ``i``, or
    ``−P b (L² − b²)/L`` with ``b`` from the right end of the span right of it; end
    moments 0 (an open beam). A closed beam's first and last nodes are one support.
    Reactions: the simple spans' ``P b/L``, ``P a/L`` plus ``(M_r − M_l)/L`` at a span's left
    end and ``(M_l − M_r)/L`` at its right (``E I`` cancels: rigid supports)."""
    del stiffness_Nm2
    n = len(ends)
    reactions = np.zeros((n, len(spans), len(PROBES)))
    moments = np.zeros_like(reactions)
    m = len(spans)
    A = np.zeros((n, n))
    for i in range(1, n - 1):
        A[i, i - 1] = spans[i - 1]
        A[i, i] = 2.0 * (spans[i - 1] + spans[i])
        A[i, i + 1] = spans[i]
    A[0, 0] = A[-1, -1] = 1.0  # the beam's ends: M = 0 (a loop's beam has its joint there)
    A_inv = None if simple else np.linalg.inv(A)
    for k in loaded:
        L = spans[k]
        for p, frac in enumerate(PROBES):
            a, b = frac * L, (1.0 - frac) * L
            M = np.zeros(n)
            if A_inv is not None:
                rhs = np.zeros(n)
                if k + 1 <= n - 2:  # the support right of the span: the load is in its left span
                    rhs[k + 1] = -a * (L * L - a * a) / L
                if k >= 1:  # the support left of the span: the load is in its right span
                    rhs[k] = -b * (L * L - b * b) / L
                M = A_inv @ rhs
            R = np.zeros(n)
            R[k] += b / L
            R[k + 1] += a / L
            for j in range(m):
                shear = (M[j + 1] - M[j]) / spans[j]
                R[j] += shear
                R[j + 1] -= shear
            reactions[:, k, p] = R
            moments[:, k, p] = M
    return reactions, moments


def simple_span_reactions(x_m: Array, span_m: float) -> tuple[Array, Array]:
    """A simple span's influence lines for a unit load at ``x_m`` from its left end: the
    left reaction ``1 − x/ℓ`` and the right ``x/ℓ`` (the check of the PyNite model)."""
    x = np.asarray(x_m, dtype=float)
    return 1.0 - x / span_m, x / span_m


@dataclass(frozen=True)
class ColumnLoads:
    """The largest reactions at one column as the vehicle passes (N, N·m)."""

    station_m: float
    max_vertical_N: float
    max_lateral_N: float
    max_moment_Nm: float
    dynamic_factor: float | None
    #: the beam's largest bending moment over the column (hogging, a continuous beam; 0
    #: for simple spans), N·m
    max_beam_moment_Nm: float = 0.0

    def as_dict(self) -> dict[str, float | None]:
        return {
            "station_m": self.station_m,
            "max_vertical_N": self.max_vertical_N,
            "max_lateral_N": self.max_lateral_N,
            "max_moment_Nm": self.max_moment_Nm,
            "dynamic_factor": self.dynamic_factor,
            "max_beam_moment_Nm": self.max_beam_moment_Nm,
        }


def column_loads(
    lines: InfluenceLines,
    s_m: Array,
    vertical_N: Array,
    lateral_N: Array,
    static_vertical_N: Array,
    stations_m: Array,
    heights_m: Array,
) -> tuple[list[ColumnLoads], Array, Array]:
    """Each column's largest vertical and lateral reaction, base moment, dynamic factor and
    the beam's largest bending moment over it, for loads at ``s_m`` (each shape (n,)); also
    the reaction histories, (columns, n) each.

    The base moment is the lateral reaction times the column's height (the bearing at the
    beam's underside); the dynamic factor the largest vertical reaction over the reaction
    of ``static_vertical_N`` (the vehicle standing still) at the same place, ``None`` where
    the vehicle never loads the column.
    """
    il = lines.at(s_m)
    bending = (
        np.abs(lines.moments_at(s_m) * vertical_N[None, :]).max(axis=1)
        if lines.moment_coefficients is not None and len(s_m)
        else np.zeros(il.shape[0])
    )
    vertical = il * vertical_N[None, :]
    lateral = il * lateral_N[None, :]
    static = il * static_vertical_N[None, :]
    out = []
    for j in range(il.shape[0]):
        i = int(np.argmax(np.abs(vertical[j])))
        v = float(np.abs(vertical[j, i]))
        h = float(np.max(np.abs(lateral[j])))
        st = float(np.abs(static[j, i]))
        factor = v / st if st > 1e-9 * max(1.0, float(np.max(np.abs(static_vertical_N)))) else None
        out.append(
            ColumnLoads(
                float(stations_m[j]), v, h, h * float(heights_m[j]), factor, float(bending[j])
            )
        )
    return out, vertical, lateral
