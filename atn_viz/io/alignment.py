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

from atn_viz.errors import InputError
from atn_viz.geometry.bank import BankProfile
from atn_viz.geometry.guideway import AnalyticLayout, Guideway, analytic_layout
from atn_viz.geometry.horizontal import Segment
from atn_viz.geometry.vertical import Vertex, VerticalProfile

#: samples per piece when a note measures a deviation
_NOTE_SAMPLES = 401
#: elements that do not join closer than this are refused (docs/interchange.md)
JOIN_GAP_M = 1e-3
JOIN_KINK_RAD = 1e-3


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


def alignment_of(guideway: Guideway, cant_as_sine: bool = True) -> tuple[AlignmentData, list[str]]:
    """The alignment of an analytic guideway, and one note per thing written inexactly.

    Smooth vertical curves become parabolic ones of the same length (the formats have no
    smooth kind); bank becomes cant, ``d sin φ``, whose ramp follows the shape in cant
    rather than in angle (``cant_as_sine``). Each note gives the largest deviation caused.
    """
    layout = analytic_layout(guideway, "IFC and LandXML carry straights, arcs and transitions")
    h, profile, bank = layout.horizontal, layout.profile, layout.bank
    notes: list[str] = []
    vertices = [
        replace(
            v, kind="parabolic" if (v.kind or profile.kind) == "smooth" else v.kind or profile.kind
        )
        for v in profile.vertices
    ]
    smooth = [
        v for v in profile.vertices[1:-1] if v.curve_m > 0 and (v.kind or profile.kind) == "smooth"
    ]
    if smooth:
        written = VerticalProfile(vertices, "parabolic")
        for v in smooth:
            gap = _profile_gap(profile, written, v)
            if gap > 0.0:  # a curve between equal grades is a straight either way
                notes.append(
                    f"{v.name or 'a PVI'} at {v.station_m:.6g} m: smooth vertical curve written "
                    f"as a parabolic one of the same length; z differs by up to {gap:.3g} m"
                )
    rows = [
        (float(u), float(phi), shape)
        for u, phi, shape in zip(bank.stations, bank.bank, bank.shapes, strict=True)
    ]
    if cant_as_sine:
        worst = _cant_gap_rad(bank)
        if worst > 1e-12:
            notes.append(
                "bank written as cant (rail-height difference d·sin φ), whose ramps follow "
                "their shape in cant, not in angle: bank differs by up to "
                f"{math.degrees(worst):.3g}°"
            )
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


def _profile_gap(a: VerticalProfile, b: VerticalProfile, v: Vertex) -> float:
    u = np.linspace(v.station_m - 0.5 * v.curve_m, v.station_m + 0.5 * v.curve_m, _NOTE_SAMPLES)
    return float(np.max(np.abs(a.evaluate(u, order=0)[0] - b.evaluate(u, order=0)[0])))


def _cant_gap_rad(bank: BankProfile) -> float:
    """Largest ``|asin(sin φa + (sin φb − sin φa) g) − φ(u)|`` over the bank ramps."""
    worst = 0.0
    for i in range(1, len(bank.stations)):
        a, b = bank.stations[i - 1], bank.stations[i]
        u = np.linspace(a, b, _NOTE_SAMPLES)
        phi = bank.evaluate(u).d[0]
        sa, sb = math.sin(bank.bank[i - 1]), math.sin(bank.bank[i])
        denom = bank.bank[i] - bank.bank[i - 1]
        g = (phi - bank.bank[i - 1]) / denom if denom else np.zeros_like(u)
        worst = max(worst, float(np.max(np.abs(np.arcsin(sa + (sb - sa) * g) - phi))))
    return worst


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
