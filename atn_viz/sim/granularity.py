"""How densely a guideway must be surveyed: the thesis's open question on data granularity.

The same guideways given as point tables every 0.5 … 50 m, interpolated by the quintic
spline (today's), a cubic spline and the fit of straights, arcs and clothoids; each
against the exact guideway: frames, curvature, and a controlled ride (docs/studies.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from atn_viz.errors import InputError
from atn_viz.geometry.fit import fit_points
from atn_viz.geometry.guideway import Guideway, TableLayout
from atn_viz.geometry.point_table import PointSpline
from atn_viz.geometry.validation import frame_errors
from atn_viz.io.guideway_file import load_guideway
from atn_viz.io.scenario_file import load_scenario
from atn_viz.resources import guideways_dir, scenarios_dir
from atn_viz.sim.runner import Simulation

#: the guideways (label, shipped file): the thesis's circle and spiral, the demo, the S-curve
GUIDEWAYS = (
    ("thesis circle", "circle_100m.toml"),
    ("Euler spiral", "euler_spiral.toml"),
    ("demo loop", "demo_loop.toml"),
    ("S-curve", "s_curve.toml"),
)
#: survey spacings, metres of the 3D station between neighbouring points
SPACINGS_M = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
#: the ride: the S-curve's controlled scenario (general model, feed-forward, 12 m/s over
#: 560 m) on each guideway; the plant rides the exact guideway, the controller's model
#: sees the interpolated one (what a controller built from the survey would have)
RIDE_SCENARIO = "s_curve_controlled.toml"
#: the frames are compared every this far along
FRAME_STEP_M = 0.25

# the thesis's own tolerances: the worst its 100-point table reached (Figures 38–43) for the
# frames; for the ride, the 10 % within which issue 24 asks Table 16's performance to hold
#: 1 − |Ŝ·S| of any unit vector
UNIT_VECTOR_TOL = 2.5e-6
#: |Δκ|, 1/m
CURVATURE_TOL_1PM = 1e-7
#: the ride's passenger lateral acceleration within this share of the exact guideway's
COMFORT_SHARE = 0.10
#: the ride's tracking error within this of the exact guideway's (the thesis gives no
#: figure for data: a berth's stopping tolerance, 1 cm, is ours)
TRACKING_TOL_M = 0.01


def _spline(degree: int) -> Callable[[np.ndarray, bool, str], Guideway]:
    def interpolate(points: np.ndarray, closed: bool, name: str) -> Guideway:
        layout = TableLayout(PointSpline(points, closed, degree=degree))
        return Guideway(name, layout, closed=closed, kind="points")

    return interpolate


def _fit(points: np.ndarray, closed: bool, name: str) -> Guideway:
    return fit_points(points, closed=closed).guideway(name)


#: the interpolation methods by name: points (n, 3) and closedness in, a guideway out
METHODS: dict[str, Callable[[np.ndarray, bool, str], Guideway]] = {
    "quintic": _spline(5),  # thesis §3: the 5th-order spline point tables use today
    "cubic": _spline(3),  # the common interpolating cubic, C2: curvature kinks at every point
    "fit": _fit,  # what a designer would have drawn: atn_viz.geometry.fit
}


def sample(guideway: Guideway, spacing_m: float) -> np.ndarray:
    """The guideway's points every ``spacing_m`` (about: a whole number of intervals) of its
    3D station; a closed guideway's start is not repeated."""
    L = guideway.length_m
    s = np.linspace(0.0, L, max(2, round(L / spacing_m)) + 1)
    return guideway.evaluate(s[:-1] if guideway.closed else s).position_m


def compare_frames(exact: Guideway, other: Guideway) -> dict[str, float]:
    """``other`` against ``exact`` every :data:`FRAME_STEP_M`, stations matched in proportion
    to the lengths: position, unit-vector and curvature errors, and the frame's own checks."""
    s = np.arange(0.0, other.length_m, FRAME_STEP_M)
    if not other.closed:
        s = np.append(s, other.length_m)
    fo = other.evaluate(s)
    fe = exact.evaluate(np.minimum(s * (exact.length_m / other.length_m), exact.length_m))
    ortho, det = frame_errors(fo.R)
    dots = np.abs(np.einsum("nij,nij->ni", fo.R, fe.R))
    return {
        "max_position_error_m": float(
            np.max(np.linalg.norm(fo.position_m - fe.position_m, axis=1))
        ),
        "length_error_m": float(other.length_m - exact.length_m),
        "max_unit_vector_error": float(np.max(1.0 - dots)),
        "max_curvature_error_1pm": float(np.max(np.abs(fo.curvature_1pm - fe.curvature_1pm))),
        "max_orthonormality_error": float(ortho.max()),
        "max_det_error": float(det.max()),
    }


def _ride(scenario: Any, controller_guideway: Guideway | None) -> dict[str, Any]:
    r = Simulation(scenario, controller_guideway).run()
    return {
        "end_reason": r.end_reason,
        "max_tracking_error_m": r.metrics["max_tracking_error_m"],
        "max_lateral_mps2": r.metrics["max_lateral_mps2"],
    }


def _within(case: dict[str, Any], ride0: dict[str, Any]) -> dict[str, bool]:
    """Which of the thesis's tolerances a case keeps (a method that gave nothing keeps none)."""
    if "error" in case:
        return dict.fromkeys(("frames", "curvature", "tracking", "comfort"), False)
    lateral0 = ride0["max_lateral_mps2"]
    ok_ride = case["end_reason"] == ride0["end_reason"]
    return {
        "frames": case["max_unit_vector_error"] <= UNIT_VECTOR_TOL,
        "curvature": case["max_curvature_error_1pm"] <= CURVATURE_TOL_1PM,
        "tracking": ok_ride
        and abs(case["max_tracking_error_m"] - ride0["max_tracking_error_m"]) <= TRACKING_TOL_M,
        "comfort": ok_ride and abs(case["max_lateral_mps2"] - lateral0) <= COMFORT_SHARE * lateral0,
    }


def largest_spacing(cases: list[dict[str, Any]], what: str) -> float | None:
    """The largest spacing at and below which every case keeps ``what`` (None: not even the
    finest)."""
    best = None
    for c in sorted(cases, key=lambda c: c["spacing_m"]):
        if not c["within"][what]:
            break
        best = c["spacing_m"]
    return best


def granularity_study(
    spacings_m: tuple[float, ...] = SPACINGS_M,
    guideways: tuple[tuple[str, str], ...] = GUIDEWAYS,
) -> tuple[dict[str, Any], str]:
    """Every guideway × method × spacing: the JSON data (docs/studies.md) and the table."""
    base, _ = load_scenario(scenarios_dir() / RIDE_SCENARIO)
    cases: list[dict[str, Any]] = []
    rides0: dict[str, dict[str, Any]] = {}
    for label, file in guideways:
        exact = load_guideway(guideways_dir() / file)
        scn = replace(base, guideway=exact, name=f"{base.name} on {label}")
        ride0 = rides0[label] = _ride(scn, None)
        for spacing in spacings_m:
            points = sample(exact, spacing)
            for method, interpolate in METHODS.items():
                case: dict[str, Any] = {
                    "guideway": label,
                    "method": method,
                    "spacing_m": spacing,
                    "points": len(points),
                }
                started = time.perf_counter()
                try:
                    other = interpolate(points, exact.closed, f"{label}, {method}, {spacing:g} m")
                except InputError as exc:  # too few points for the spline, no fit found
                    case["error"] = exc.message
                else:
                    case["interpolation_s"] = time.perf_counter() - started
                    case.update(compare_frames(exact, other))
                    case.update(_ride(scn, other))
                case["within"] = _within(case, ride0)
                cases.append(case)
    summary = _summary(cases, guideways)
    data = {
        "spacings_m": list(spacings_m),
        "methods": list(METHODS),
        "tolerances": {
            "unit_vector": UNIT_VECTOR_TOL,
            "curvature_1pm": CURVATURE_TOL_1PM,
            "tracking_m": TRACKING_TOL_M,
            "comfort_share": COMFORT_SHARE,
        },
        "exact_rides": rides0,
        "cases": cases,
        **summary,
    }
    return data, _table(data)


def _summary(cases: list[dict[str, Any]], guideways: tuple[tuple[str, str], ...]) -> dict[str, Any]:
    """The largest spacing within each tolerance per guideway and method, and the survey
    spacing recommended: the largest that keeps every tolerance on every guideway."""
    largest: list[dict[str, Any]] = []
    for label, _ in guideways:
        for method in METHODS:
            mine = [c for c in cases if c["guideway"] == label and c["method"] == method]
            row: dict[str, Any] = {"guideway": label, "method": method}
            for what in ("frames", "curvature", "tracking", "comfort"):
                row[what] = largest_spacing(mine, what)
            spans = [row[w] for w in ("frames", "curvature", "tracking", "comfort")]
            row["all"] = None if None in spans else min(spans)
            largest.append(row)
    recommended: dict[str, float | None] = {}
    for method in METHODS:
        spans = [r["all"] for r in largest if r["method"] == method]
        recommended[method] = None if None in spans else min(spans)
    return {"largest_spacing_m": largest, "recommended_spacing_m": recommended}


def _cell(x: float | None, fmt: str = ".1e") -> str:
    return "-" if x is None else format(x, fmt)


def _table(data: dict[str, Any]) -> str:
    tol = data["tolerances"]
    lines = [
        "Granularity (the thesis's open question, §7): point tables every "
        f"{', '.join(f'{h:g}' for h in data['spacings_m'])} m through the quintic, a cubic "
        "and the fit; against the exact guideway",
        f"{'guideway':<15}{'method':<9}{'h [m]':>6}{'pts':>6}{'|Δr| [m]':>10}{'1−|Ŝ·S|':>10}"
        f"{'|Δκ| [1/m]':>11}{'track [m]':>11}{'lat [m/s²]':>11}",
    ]
    for c in data["cases"]:
        head = f"{c['guideway']:<15}{c['method']:<9}{c['spacing_m']:>6g}{c['points']:>6}"
        if "error" in c:
            lines.append(f"{head}  {c['error'][:60]}")
            continue
        ride = data["exact_rides"][c["guideway"]]["end_reason"]
        lines.append(
            f"{head}{c['max_position_error_m']:>10.1e}{c['max_unit_vector_error']:>10.1e}"
            f"{c['max_curvature_error_1pm']:>11.1e}{c['max_tracking_error_m']:>11.2e}"
            f"{c['max_lateral_mps2']:>11.4f}"
            + ("" if c["end_reason"] == ride else f"  ride {c['end_reason'][:50]}")
        )
    lines.append(
        "exact guideways' rides: "
        + "; ".join(
            f"{k} track {v['max_tracking_error_m']:.2e} m, lat {v['max_lateral_mps2']:.4f} m/s²"
            for k, v in data["exact_rides"].items()
        )
    )
    lines.append(
        f"largest spacing within the tolerances [m] (unit vectors {tol['unit_vector']:g}, "
        f"κ {tol['curvature_1pm']:g} 1/m: thesis Figures 38–43; tracking ±{tol['tracking_m']:g} m, "
        f"lateral ±{100 * tol['comfort_share']:g} % of the exact guideway's ride)"
    )
    lines.append(
        f"{'guideway':<15}{'method':<9}{'frames':>8}{'κ':>8}{'track':>8}{'comfort':>9}{'all':>8}"
    )
    for r in data["largest_spacing_m"]:
        lines.append(
            f"{r['guideway']:<15}{r['method']:<9}{_cell(r['frames'], 'g'):>8}"
            f"{_cell(r['curvature'], 'g'):>8}{_cell(r['tracking'], 'g'):>8}"
            f"{_cell(r['comfort'], 'g'):>9}{_cell(r['all'], 'g'):>8}"
        )
    rec = data["recommended_spacing_m"]
    lines.append(
        "recommended survey spacing (every tolerance on every guideway): "
        + ", ".join(f"{m} {_cell(h, 'g')} m" for m, h in rec.items())
    )
    return "\n".join(lines)
