"""What the interchange formats carry: one alignment's plan, profile and bank, in SI units.

:class:`AlignmentData` sits between a guideway and IFC 4.3 or LandXML 1.2
(docs/interchange.md): readers fill it, :func:`document_of` turns it into a guideway
document (the TOML layout, so every check of the guideway file applies), and
:func:`alignment_of` takes it from a guideway, saying in notes what the target formats
cannot say exactly and by how much.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.geometry.bank import BankProfile
from atn_viz.geometry.guideway import AnalyticLayout, Guideway, analytic_layout
from atn_viz.geometry.horizontal import Segment
from atn_viz.geometry.transitions import shape_jet
from atn_viz.geometry.vertical import Vertex, VerticalProfile, smooth_as_parabolic

#: samples per piece when a note measures a deviation
_NOTE_SAMPLES = 401
#: bank ramps whose deviation is measured in one evaluation (a block's arrays ~0.4 MB each)
_GAP_BLOCK = 128
#: elements that do not join closer than this are refused (docs/interchange.md)
JOIN_GAP_M = 1e-3
JOIN_KINK_RAD = 1e-3
#: what the formats' chains may differ from atn-viz's geometry: elevation (a smooth vertical
#: curve as parabolic ones) and bank angle (a bank ramp as linear cant ramps); docs/interchange.md
CHAIN_Z_M = 1e-5
CHAIN_BANK_RAD = math.radians(1e-4)
#: parabolic chains are laid out to this share of the elevation limit, leaving room for
#: another evaluator's own error (IfcOpenShell's); a cant chain's deviation is the formats'
#: own arithmetic (asin of a linear cant), measured, so it is laid out to the limit itself
CHAIN_SHARE = 0.5


#: the prefix of a design limit's property in the IFC property set and LandXML feature
CRITERIA_PREFIX = "criteria."


@dataclass
class AlignmentData:
    """One alignment as the interchange formats see it (lengths in m, angles in rad).

    ``vertices`` are the vertical tangent polygon with explicit curve kinds
    (``"parabolic"``, ``"circular"``); its first and last are the profile's ends.
    ``bank`` rows are ``(horizontal distance, bank angle, ramp shape into the row)``.
    """

    name: str
    start_xy_m: tuple[float, float]
    heading_rad: float
    segments: list[Segment]
    vertices: list[Vertex] = field(default_factory=list)
    bank: list[tuple[float, float, str]] = field(default_factory=list)
    start_station_m: float = 0.0
    #: atn-viz's own keys (closed, frame, criteria), kept in its own IFC property set and
    #: LandXML feature (criteria as one property per limit, named ``criteria.KEY``)
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def length_m(self) -> float:
        return float(sum(s.length_m for s in self.segments))


def document_of(data: AlignmentData) -> dict[str, Any]:
    """The guideway document (docs/guideways.md, segments layout) of an alignment."""
    doc: dict[str, Any] = {"name": data.name}
    doc.update({k: v for k, v in data.extras.items() if k in ("closed", "frame")})
    if data.start_station_m:
        doc["start_station_m"] = data.start_station_m
    z0 = data.vertices[0].elevation_m if data.vertices else 0.0
    doc["start"] = {
        "position_m": [data.start_xy_m[0], data.start_xy_m[1], z0],
        "heading_deg": math.degrees(data.heading_rad),
    }
    doc["segments"] = [_segment_row(s) for s in data.segments]
    st = data.start_station_m
    if len(data.vertices) > 1:
        rows = []
        for v in data.vertices[1:]:
            row: dict[str, Any] = {"station_m": st + v.station_m, "elevation_m": v.elevation_m}
            if v.curve_m > 0:
                row["curve_m"] = v.curve_m
                if v.kind:
                    row["kind"] = v.kind
            rows.append(row)
        doc["pvi"] = rows
    if data.bank:
        doc["bank"] = [
            {"station_m": st + u, "bank_deg": math.degrees(phi), **({"shape": sh} if i else {})}
            for i, (u, phi, sh) in enumerate(data.bank)
        ]
    if "criteria" in data.extras:
        doc["criteria"] = dict(data.extras["criteria"])
    return doc


def _segment_row(s: Segment) -> dict[str, Any]:
    if s.kind == "straight":
        return {"kind": "straight", "length_m": s.length_m}
    if s.kind == "arc":
        k = s.start_curvature_1pm
        turn = "left" if k > 0 else "right"
        return {"kind": "arc", "length_m": s.length_m, "radius_m": 1.0 / abs(k), "turn": turn}
    return {
        "kind": s.kind,
        "length_m": s.length_m,
        "start_curvature_1pm": s.start_curvature_1pm,
        "end_curvature_1pm": s.end_curvature_1pm,
    }


def alignment_of(
    guideway: Guideway, for_interchange: bool = True
) -> tuple[AlignmentData, list[str]]:
    """The alignment of an analytic guideway, and one note per thing written inexactly.

    For IFC and LandXML (``for_interchange``), which have no smooth vertical curve and ramp
    the cant ``d sin φ`` rather than the bank angle, each smooth vertical curve becomes a
    chain of parabolic curves and each bank ramp that one cant ramp of its shape cannot
    follow becomes a chain of linear cant ramps, within :data:`CHAIN_Z_M` and
    :data:`CHAIN_BANK_RAD` of atn-viz's geometry (docs/interchange.md). Each note gives the
    largest deviation caused, measured. Otherwise the guideway's own vertices and bank rows.
    """
    layout = analytic_layout(guideway, "IFC and LandXML carry straights, arcs and transitions")
    h, profile, bank = layout.horizontal, layout.profile, layout.bank
    notes: list[str] = []
    if for_interchange:
        vertices = _parabolic_vertices(profile, notes)
        rows = _cant_rows(bank, notes)
    else:
        vertices = list(profile.vertices)
        rows = [
            (float(u), float(phi), shape)
            for u, phi, shape in zip(bank.stations, bank.bank, bank.shapes, strict=True)
        ]
    if guideway.closed:
        notes.append("closed = true: the formats describe open alignments; it ends where it starts")
    data = AlignmentData(
        guideway.name,
        (float(h.x0[0]), float(h.y0[0])),
        float(h.theta0[0]),
        list(h.segments),
        vertices,
        rows,
        guideway.start_station_m,
        {"closed": guideway.closed, "frame": guideway.frame, "criteria": _criteria_of(guideway)},
    )
    return data, notes


def _criteria_of(guideway: Guideway) -> dict[str, float]:
    """The design limits the guideway's file sets (written in atn-viz's own property set or
    feature, so that they survive a round trip)."""
    c = guideway.criteria
    return {} if c is None else {k: float(v) for k, v in vars(c).items() if v is not None}


def _parabolic_vertices(profile: VerticalProfile, notes: list[str]) -> list[Vertex]:
    """The profile's vertices with explicit kinds, each smooth curve a parabolic chain
    (:func:`~atn_viz.geometry.vertical.smooth_as_parabolic`); a note per chain."""
    given = profile.vertices
    out: list[Vertex] = []
    chains: list[tuple[Vertex, int]] = []
    for i, v in enumerate(given):
        kind = v.kind or profile.kind
        if 0 < i < len(given) - 1 and v.curve_m > 0 and kind == "smooth":
            a, b = given[i - 1], given[i + 1]
            g1 = (v.elevation_m - a.elevation_m) / (v.station_m - a.station_m)
            g2 = (b.elevation_m - v.elevation_m) / (b.station_m - v.station_m)
            chain = smooth_as_parabolic(
                v, g1, g2, CHAIN_SHARE * CHAIN_Z_M, min_length_m=limits.MIN_LENGTH_M
            )
            if g1 != g2:  # a curve between equal grades is a straight either way
                chains.append((v, len(chain)))
            out += chain
        else:
            out.append(replace(v, kind=kind if v.curve_m > 0 else v.kind))
    if chains:
        written = VerticalProfile(out, "parabolic")
        for v, count in chains:
            u = np.linspace(
                v.station_m - 0.5 * v.curve_m,
                v.station_m + 0.5 * v.curve_m,
                max(_NOTE_SAMPLES, 64 * count + 1),
            )
            gap = float(
                np.max(np.abs(profile.evaluate(u, order=0)[0] - written.evaluate(u, order=0)[0]))
            )
            notes.append(
                f"{v.name or 'a PVI'} at {v.station_m:.6g} m: smooth vertical curve written as "
                f"{count} parabolic ones (elevation and grade continuous); z differs by up to "
                f"{gap:.3g} m"
            )
    return out


def _cant_rows(bank: BankProfile, notes: list[str]) -> list[tuple[float, float, str]]:
    """Bank rows for the formats' cant, and a note on how far it is from the bank.

    A cant ramp of a shape runs ``sin φ`` along it, atn-viz's bank ramp runs ``φ``. A ramp
    that one cant ramp of its own shape follows within :data:`CHAIN_BANK_RAD` keeps its
    row; any other becomes a chain of linear cant ramps, exact at its joints
    (:func:`_linear_cant_chain`): the smooth cant shapes all have zero slope at both ends,
    so only linear ones can join where a ramp is still rising.
    """
    target = CHAIN_BANK_RAD
    rows: list[tuple[float, float, str]] = []
    worst, single, chained, pieces = 0.0, 0, 0, 0
    ramps = np.flatnonzero(bank.bank[1:] != bank.bank[:-1]) + 1  # rows that ramp into them
    gaps = dict(zip(ramps.tolist(), _one_ramp_gaps_rad(bank, ramps).tolist(), strict=True))
    for i in range(len(bank.stations)):
        u, phi, shape = float(bank.stations[i]), float(bank.bank[i]), bank.shapes[i]
        if i == 0 or phi == rows[-1][1]:
            rows.append((u, phi, shape))
            continue
        a, gap = rows[-1][0], gaps[i]
        if gap <= target:
            rows.append((u, phi, shape))
            single += gap > 0.0
        else:
            joints, gap = _linear_cant_chain(bank, a, u, target)
            inner = bank.evaluate(joints[1:-1], order=0).d[0]
            rows += [
                (float(x), float(p), "linear") for x, p in zip(joints[1:-1], inner, strict=True)
            ]
            rows.append((u, phi, "linear"))
            chained += 1
            pieces += len(joints) - 1
        worst = max(worst, gap)
    how = []
    if chained:
        how.append(f"{chained} ramp(s) as {pieces} linear cant ramps, exact at their joints")
    if single:
        how.append(f"{single} ramp(s) as one cant ramp of their shape")
    if how:
        notes.append(
            f"bank written as cant (rail-height difference d·sin φ): {'; '.join(how)}; bank "
            f"differs by up to {math.degrees(worst):.3g}°"
        )
    return rows


def _one_ramp_gaps_rad(bank: BankProfile, rows: np.ndarray) -> np.ndarray:
    """Largest ``|asin(sin φa + (sin φb − sin φa) g) − φ|`` over each bank ramp into one of
    ``rows`` (from the row before it), at :data:`_NOTE_SAMPLES` stations a ramp.

    The ramps are evaluated together, :data:`_GAP_BLOCK` at a time (one shape evaluation a
    block, not one a ramp: the 25 km line's 21,746 ramps 3.2 s -> 0.3 s); each value is what
    the same elementwise operations give for the ramp alone. Inside a ramp ``φ`` is
    :meth:`BankProfile.evaluate`'s ``φa + (φb − φa) g(x)`` with the same ``x`` and ``g``
    (the bank's own evaluation at the ends only, where it takes the row's value: its station
    lookup for every sample was 0.4 s of the 25 km line's).
    """
    out = np.empty(len(rows))
    names = np.array(bank.shapes, dtype=object)
    for k in range(0, len(rows), _GAP_BLOCK):
        i = rows[k : k + _GAP_BLOCK]
        a, b = bank.stations[i - 1], bank.stations[i]
        u = np.linspace(a, b, _NOTE_SAMPLES, axis=1)
        x = np.clip((u - a[:, None]) / (b - a)[:, None], 0.0, 1.0)
        g = np.empty_like(x)
        shapes = names[i]
        for shape in set(shapes.tolist()):
            sel = np.flatnonzero(shapes == shape)
            g[sel] = shape_jet(shape, x[sel], 0)[0]
        pa, pb = bank.bank[i - 1][:, None], bank.bank[i][:, None]
        phi = pa + (pb - pa) * g
        ends = bank.evaluate(np.concatenate([u[:, 0], u[:, -1]]), order=0).d[0]
        phi[:, 0], phi[:, -1] = ends[: len(i)], ends[len(i) :]
        sa = np.array([math.sin(x) for x in phi[:, 0].tolist()])[:, None]
        sb = np.array([math.sin(x) for x in phi[:, -1].tolist()])[:, None]
        out[k : k + len(i)] = np.max(np.abs(np.arcsin(sa + (sb - sa) * g) - phi), axis=1)
    return out


def _linear_cant_chain(
    bank: BankProfile, a: float, b: float, target_rad: float
) -> tuple[np.ndarray, float]:
    """Joints of linear cant ramps that follow the bank ramp ``[a, b]`` within
    ``target_rad``, and the largest deviation, measured.

    Linear interpolation of ``c = sin φ`` over a piece ``h`` errs by ``h² |c''| / 8`` in
    cant, that ``/ cos φ`` in angle: the joints equidistribute ``√(|c''| / cos φ)`` so that
    every piece errs alike, and are added until the measured deviation is within
    ``target_rad`` (at most one per :data:`~atn_viz.limits.MIN_LENGTH_M`).
    """
    u = np.linspace(a, b, 1025)
    phi, d1, d2, _ = bank.evaluate(u).d
    w = np.sqrt(np.abs(np.cos(phi) * d2 - np.sin(phi) * d1 * d1) / np.cos(phi))
    w += 1e-3 * float(np.max(w))
    W = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(u))])
    n = max(1, math.ceil(W[-1] / math.sqrt(8.0 * target_rad)))
    most = max(1, int((b - a) / limits.MIN_LENGTH_M))
    while True:
        joints = np.interp(np.linspace(0.0, W[-1], n + 1), W, u)
        joints[0], joints[-1] = a, b
        gap = _chain_gap_rad(bank, joints)
        if gap <= target_rad or n >= most:
            return joints, gap
        n = min(most, n + max(1, n // 32))


def _chain_gap_rad(bank: BankProfile, joints: np.ndarray) -> float:
    """Largest deviation from ``φ`` of linear ramps between its values at the joints, read
    either way: linear in cant (``asin`` of a linear ``sin φ``, the formats' definition)
    or linear in angle (how atn-viz reads a linear cant ramp back)."""
    t = np.linspace(0.0, 1.0, 17)
    u = (joints[:-1, None] + np.diff(joints)[:, None] * t[None, :]).ravel()
    at_joints = bank.evaluate(joints, order=0).d[0]
    phi = bank.evaluate(u, order=0).d[0]
    in_cant = np.arcsin(np.interp(u, joints, np.sin(at_joints)))
    in_angle = np.interp(u, joints, at_joints)
    return float(max(np.max(np.abs(in_cant - phi)), np.max(np.abs(in_angle - phi))))


def centreline_gap_m(a: Guideway, b: Guideway, samples_per_m: float = 2.0) -> float:
    """Largest distance between two guideways' centrelines at equal horizontal distance."""
    la, lb = a.layout, b.layout
    L = min(la.horizontal_length_m, lb.horizontal_length_m)
    n = max(2, int(L * samples_per_m) + 1)
    u = np.linspace(0.0, L, n)
    pa = _points_at_u(a, u)
    pb = _points_at_u(b, u)
    return float(np.max(np.linalg.norm(pa - pb, axis=1)))


def _points_at_u(g: Guideway, u: np.ndarray) -> np.ndarray:
    layout = g.layout
    assert isinstance(layout, AnalyticLayout)
    hp = layout.horizontal.evaluate(u)
    z = layout.profile.evaluate(u, order=0)[0]
    return np.stack([hp.x_m, hp.y_m, z], axis=1)


def check_joins(
    name: str, data: AlignmentData, stated: list[tuple[float, float, float]], source: str, what: str
) -> None:
    """Each element's own start (x, y, heading) must meet where the chain before it ends."""
    from atn_viz.geometry.horizontal import HorizontalAlignment

    h = HorizontalAlignment(data.start_xy_m, data.heading_rad, data.segments)
    for i, (x, y, th) in enumerate(stated):
        if i == 0 or i >= len(data.segments):
            continue
        gap = math.hypot(x - h.x0[i], y - h.y0[i])
        kink = abs((th - h.theta0[i] + math.pi) % (2 * math.pi) - math.pi)
        if gap > JOIN_GAP_M or kink > JOIN_KINK_RAD:
            raise InputError(
                f"does not join the element before it: gap {gap:.4g} m, kink "
                f"{math.degrees(kink):.4g}° (at most {JOIN_GAP_M * 1000:g} mm and "
                f"{math.degrees(JOIN_KINK_RAD):.3g}°)",
                source,
                f"{name}: {what} {i + 1}",
            )
