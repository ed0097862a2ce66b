"""The thesis studies (docs/studies.md) behind ``atn-viz reproduce``: each prints a table.

Every study returns a :class:`Study` with the JSON data of docs/formats.md and the table text;
the thesis's own figures are printed beside ours for comparison.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from atn_viz.control.settings import Profile
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.validation import frame_errors
from atn_viz.io.guideway_file import guideway_from_dict, load_guideway
from atn_viz.io.scenario_file import load_scenario
from atn_viz.resources import guideways_dir, scenarios_dir
from atn_viz.scenario import Scenario
from atn_viz.sim.result import SimulationResult
from atn_viz.sim.runner import Simulation

STATE_KEYS = (
    ("s_m", "s_m"),
    ("s_dot_mps", "s_dot_mps"),
    ("q_rad", "q_rad"),
    ("q_dot_radps", "q_dot_radps"),
)


@dataclass
class Study:
    """What a study found: its numbers, its table, and the runs behind them (the command
    line draws the figure and writes the recordings from these)."""

    data: dict[str, Any]
    table: str
    results: list[SimulationResult] = field(default_factory=list)
    sources: list[tuple[SimulationResult, Scenario]] = field(default_factory=list)
    #: the figure's file stem: a controlled study's (thesis Figures 44–50), "granularity",
    #: "suspension" or "sampled" for those studies', else ""
    figure: str = ""

    @property
    def labels(self) -> list[str]:
        """One legend label per run: its bogie poles, or its controller form."""
        return [_run_label(r) for r in self.data.get("runs", [])]


def _scenario(name: str) -> tuple[Scenario, Guideway | None]:
    return load_scenario(scenarios_dir() / name)


def _with_model(scn: Scenario, model: str, guideway: Guideway | None = None) -> Scenario:
    from dataclasses import replace

    return replace(scn, vehicle=scn.vehicle.replace(model=model), guideway=guideway or scn.guideway)


def _run(scn: Scenario, controller_guideway: Guideway | None = None) -> SimulationResult:
    return Simulation(scn, controller_guideway).run()


def _diff(a: SimulationResult, b: SimulationResult) -> dict[str, float]:
    return {key: float(np.max(np.abs(a[col] - b[col]))) for key, col in STATE_KEYS}


def _pairs_table(title: str, pairs: list[dict[str, Any]], thesis: str) -> str:
    lines = [
        title,
        f"{'pair':<18}{'max |Δs| [m]':>15}{'max |Δṡ| [m/s]':>17}{'max |Δq| [rad]':>16}"
        f"{'max |Δq̇| [rad/s]':>18}",
    ]
    for p in pairs:
        d = p["max_abs_diff"]
        lines.append(
            f"{p['a'] + ' vs ' + p['b']:<18}{d['s_m']:>15.3e}{d['s_dot_mps']:>17.3e}"
            f"{d['q_rad']:>16.3e}{d['q_dot_radps']:>18.3e}"
        )
    lines.append(thesis)
    return "\n".join(lines)


def planar_comparison() -> Study:
    """Study 1: hand (planar), general and sympy models on the analytic circle, 300 s."""
    scn, _cg = _scenario("planar_comparison.toml")
    runs = {
        "hand": _run(_with_model(scn, "planar")),
        "general": _run(_with_model(scn, "general")),
        "sympy": _run(_with_model(scn, "sympy")),
    }
    pairs = [
        {"a": a, "b": b, "max_abs_diff": _diff(runs[a], runs[b])}
        for a, b in (("hand", "general"), ("hand", "sympy"), ("general", "sympy"))
    ]
    tol = scn.solver
    table = _pairs_table(
        f"Study 1, planar comparison (thesis §6.2): 300 s open loop at 50 m/s on R = 100 m, "
        f"{tol.method} rtol = atol = {tol.rtol:g}",
        pairs,
        "thesis (Table 11, hand vs MotionGenesis planar): max |Δs| = 9.3e-6 m",
    )
    return Study({"pairs": pairs}, table, list(runs.values()))


def general_comparison() -> Study:
    """Study 3: the general model on the 100-point table circle vs the hand model."""
    hand_scn, _cg = _scenario("planar_comparison.toml")
    gen_scn, _cg = _scenario("general_comparison.toml")
    hand, general = _run(_with_model(hand_scn, "planar")), _run(gen_scn)
    pairs = [{"a": "hand", "b": "general", "max_abs_diff": _diff(hand, general)}]
    table = _pairs_table(
        "Study 3, general model on the point-table circle (thesis §6.4)",
        pairs,
        "thesis (Table 12): max |Δs| = 4.6e-2 m",
    )
    return Study({"pairs": pairs, "guideway": gen_scn.guideway.name}, table, [hand, general])


def _circle_frame(s: np.ndarray) -> np.ndarray:
    """The exact frame of the thesis circle (R = 100 m, counter-clockwise from (100, 0, 0))."""
    a = s / 100.0
    R = np.zeros((s.size, 3, 3))
    R[:, 0, 0], R[:, 0, 1] = -np.sin(a), np.cos(a)
    R[:, 1, 0], R[:, 1, 1] = -np.cos(a), -np.sin(a)
    R[:, 2, 2] = 1.0
    return R


def frame_case(
    name: str,
    g: Guideway,
    frame: str,
    s: np.ndarray,
    exact_R: np.ndarray | None,
    exact_curvature: np.ndarray,
) -> dict[str, Any]:
    """The study-2 figures for one guideway and frame."""
    fr = g.evaluate(s, frame=frame)
    ortho, det = frame_errors(fr.R)
    case: dict[str, Any] = {
        "name": name,
        "frame": frame,
        "max_det_error": float(det.max()),
        "max_orthonormality_error": float(ortho.max()),
        "max_curvature_error_1pm": float(np.max(np.abs(fr.curvature_1pm - exact_curvature))),
    }
    if exact_R is not None:
        dots = np.abs(np.einsum("nij,nij->ni", fr.R, exact_R))
        case["max_unit_vector_error"] = [float(x) for x in np.max(1.0 - dots, axis=0)]
    return case


def _frame_table(title: str, cases: list[dict[str, Any]], thesis: str) -> str:
    lines = [
        title,
        f"{'case':<34}{'frame':<10}{'|det R − 1|':>12}{'|R Rᵀ − I|':>12}"
        f"{'1−|Ŝx·Sx|':>11}{'1−|Ŝy·Sy|':>11}{'1−|Ŝz·Sz|':>11}{'|Δκ| [1/m]':>12}",
    ]
    for c in cases:
        u = c.get("max_unit_vector_error", [float("nan")] * 3)
        lines.append(
            f"{c['name'][:33]:<34}{c['frame']:<10}{c['max_det_error']:>12.2e}"
            f"{c['max_orthonormality_error']:>12.2e}{u[0]:>11.2e}{u[1]:>11.2e}{u[2]:>11.2e}"
            f"{c['max_curvature_error_1pm']:>12.2e}"
        )
    lines.append(thesis)
    return "\n".join(lines)


def frame_validation() -> Study:
    """Study 2: the circle as analytic segments and as the 100-point table, over 24 laps."""
    s = np.linspace(0.0, 15072.0, 60289)  # every 0.25 m
    exact = _circle_frame(s)
    cases = []
    for label, file in (
        ("circle, analytic segments", "circle_100m.toml"),
        ("circle, 100-point table", "table7_circle.toml"),
    ):
        g = load_guideway(guideways_dir() / file)
        for frame in ("vertical", "frenet"):
            cases.append(frame_case(label, g, frame, s, exact, np.full(s.size, 0.01)))
    # beyond the thesis: the same table through a degree-7 spline shows that the curvature
    # figure above is the quintic interpolant's own error, not rounding
    table7 = guideway_from_dict(
        {"closed": True, "points": {"csv": "table7_circle.csv", "degree": 7}},
        "table7_circle (degree 7)",
        guideways_dir(),
    )
    cases.append(
        frame_case(
            "circle, table, degree-7 spline", table7, "vertical", s, exact, np.full(s.size, 0.01)
        )
    )
    table = _frame_table(
        "Study 2, frame validation (thesis §6.3): 15,072 m (24 laps), every 0.25 m",
        cases,
        "thesis (worst, Figures 38–43): |R Rᵀ − I| 1e-4, |det R − 1| 1e-6, "
        "unit vectors 2.5e-6, κ 1e-7",
    )
    return Study({"cases": cases}, table)


def euler_spiral() -> Study:
    """Study 7: open loop along the Euler spiral from rest at s = 0 until its end."""
    scn, _cg = _scenario("euler_spiral.toml")
    g = scn.guideway
    A = 2.5e-5
    s = np.linspace(0.0, g.length_m, 4001)
    # the exact frame of a flat spiral from the origin heading +x: θ = π A s² / 2
    theta = 0.5 * np.pi * A * s * s
    exact = np.zeros((s.size, 3, 3))
    exact[:, 0, 0], exact[:, 0, 1] = np.cos(theta), np.sin(theta)
    exact[:, 1, 0], exact[:, 1, 1] = -np.sin(theta), np.cos(theta)
    exact[:, 2, 2] = 1.0
    cases = [frame_case(g.name, g, "vertical", s, exact, np.pi * A * s)]
    fr = g.evaluate(s)
    curvature_vs_pi_A_s = float(np.max(np.abs(fr.k_1pm[:, 2] - np.pi * A * s)))
    run = _run(scn)
    t = run.t_s
    picks = [int(np.argmin(np.abs(t - x))) for x in np.arange(0.0, t[-1] + 1e-9, 10.0)] + [
        len(t) - 1
    ]
    curvature = np.pi * A * run["s_m"]
    states = [
        {
            "t_s": float(t[i]),
            "s_m": float(run["s_m"][i]),
            "s_dot_mps": float(run["s_dot_mps"][i]),
            "curvature_1pm": float(curvature[i]),
            "q_rad": float(run["q_rad"][i]),
            "q_ref_rad": float(run["q_ref_rad"][i]),
        }
        for i in sorted(set(picks))
    ]
    data = {
        **cases[0],
        "curvature_vs_pi_A_s_1pm": curvature_vs_pi_A_s,
        "end_reason": run.end_reason,
        "t_end_s": float(t[-1]),
        "states": states,
    }
    lines = [
        _frame_table(
            f"Study 7, Euler spiral (thesis §6.8): κ = π A s, A = {A:g} 1/m², vertical frame",
            cases,
            f"curvature vs π A s: max |Δ| = {curvature_vs_pi_A_s:.2e} 1/m",
        ),
        f"run: {run.end_reason} at t = {t[-1]:.2f} s (started at rest at s = 0)",
        f"{'t [s]':>8}{'s [m]':>10}{'ṡ [m/s]':>10}{'κ [1/m]':>10}{'q [deg]':>10}"
        f"{'q_ref [deg]':>12}",
    ]
    for st in states:
        lines.append(
            f"{st['t_s']:>8.1f}{st['s_m']:>10.2f}{st['s_dot_mps']:>10.3f}{st['curvature_1pm']:>10.4f}"
            f"{np.degrees(st['q_rad']):>10.3f}{np.degrees(st['q_ref_rad']):>12.3f}"
        )
    return Study(data, "\n".join(lines), [run])


POLE_SETS = (("0p4", 0.4), ("4", 4.0), ("12", 12.0))

#: rows of the controlled-study tables (thesis Table 16), with their labels
TABLE16_ROWS = (
    ("max_bogie_accel_mps2", "max bogie acceleration [m/s²]"),
    ("max_bogie_jerk_mps3", "max bogie jerk [m/s³]"),
    ("max_tilt_accel_mps2", "max tilt acceleration l_c q̈ [m/s²]"),
    ("max_tilt_jerk_mps3", "max tilt jerk [m/s³]"),
    ("max_bogie_power_kW", "max bogie power [kW]"),
    ("max_tilt_power_kW", "max tilt power [kW]"),
    ("max_tracking_error_m", "max path tracking error [m]"),
    ("max_horizontal_reaction_mps2", "max horizontal reaction RH [m/s²]"),
    ("max_vertical_reaction_mps2", "max vertical reaction RV [m/s²]"),
    ("max_lateral_mps2", "max passenger lateral [m/s²]"),
    ("max_vertical_mps2", "max passenger vertical [m/s²]"),
)


def _run_label(r: dict[str, Any]) -> str:
    return str(r.get("form") or "[" + ", ".join(f"{p:g}" for p in r["bogie_poles"]) + "]")


def _metrics_table(title: str, runs: list[dict[str, Any]], notes: list[str]) -> str:
    head = f"{'':<38}" + "".join(f"{_run_label(r):>16}" for r in runs)
    lines = [title, head]
    for key, label in TABLE16_ROWS:
        cells = "".join(f"{r[key]:>16.4g}" if r[key] is not None else f"{'-':>16}" for r in runs)
        lines.append(f"{label:<38}{cells}")
    lines.append(f"{'end':<38}" + "".join(f"{r['end_reason']:>16}" for r in runs))
    return "\n".join([*lines, *notes])


def _controlled(prefix: str, title: str, notes: list[str]) -> Study:
    runs, results = [], []
    sources: list[tuple[SimulationResult, Scenario]] = []
    for key, _lam in POLE_SETS:
        scn, cg = _scenario(f"{prefix}_{key}.toml")
        r = _run(scn, cg)
        assert scn.controller is not None
        runs.append({**r.metrics, "bogie_poles": list(scn.controller.bogie_poles)})
        results.append(r)
        sources.append((r, scn))
    return Study({"runs": runs}, _metrics_table(title, runs, notes), results, sources, prefix)


_STUDY4_NOTES = [
    "plant: planar, m_B = 1400 kg, c1 = 5, c2 = 0.7, c_c = 0.5, arm friction (thesis Table 8) on;",
    "controller: feedback linearization on a planar model with m_B = 1150 kg, thesis form "
    "(s̈_d = λ²(s_ref − s) − 2λṡ), tilt poles [−10, −10]; profile a_max 5, v0 15, D 1000 m;",
    "gust 518 N along +y from 20 s to 60 s; 80 s. The cruise lag of the thesis form is 2 v0/λ "
    "(75, 7.5, 2.5 m).",
]


def controlled_planar() -> Study:
    """Study 4: the planar plant under planar feedback linearization, three bogie pole sets."""
    return _controlled(
        "controlled_planar",
        "Study 4, controlled planar (thesis §6.5, Table 16)",
        _STUDY4_NOTES,
    )


def no_tilt_control() -> Study:
    """Study 5: study 4 with T_A = 0: the horizontal reaction the tilt control removes."""
    return _controlled(
        "no_tilt_control",
        "Study 5, no tilt control (thesis §6.6)",
        ["as study 4, with the tilt control off (T_A = 0)"],
    )


def general_controller() -> Study:
    """Study 6: the controller linearizes with the general model on the point-table circle."""
    return _controlled(
        "general_controller",
        "Study 6, general-model controller (thesis §6.7, Table 17)",
        [
            "as study 4, but the controller's model is the general model on the 100-point "
            "table circle (study 2b); the plant stays planar"
        ],
    )


def feedforward() -> Study:
    """Beyond the thesis: study 4 at [−4, −4] with and without the feed-forward form."""
    thesis_scn, _cg = _scenario("controlled_planar_4.toml")
    ff_scn, _cg = _scenario("controlled_planar_feedforward_4.toml")
    thesis, ff = _run(thesis_scn), _run(ff_scn)
    runs = [
        {**thesis.metrics, "bogie_poles": [-4.0, -4.0], "form": "thesis"},
        {**ff.metrics, "bogie_poles": [-4.0, -4.0], "form": "feedforward"},
    ]
    a_max = ff_scn.profile.max_accel_mps2 if isinstance(ff_scn.profile, Profile) else math.nan
    ratio = thesis.metrics["max_tracking_error_m"] / ff.metrics["max_tracking_error_m"]
    over = ff.metrics["max_bogie_accel_mps2"] / a_max - 1.0
    table = _metrics_table(
        "Study 4 with feed-forward (beyond the thesis), poles [−4, −4]: thesis form | feed-forward",
        runs,
        [
            f"feed-forward reduces the max tracking error {ratio:.1f}× and exceeds the profile's "
            f"peak acceleration ({a_max:g} m/s²) by {100 * over:.2f} %"
        ],
    )
    study = Study(
        {"runs": runs, "tracking_error_ratio": ratio, "peak_accel_excess": over},
        table,
        [thesis, ff],
        [(thesis, thesis_scn), (ff, ff_scn)],
        "controlled_feedforward",
    )
    return study


def granularity() -> Study:
    """Beyond the thesis (its §7 open question): the guideways as point tables every
    0.5 … 50 m through the quintic, a cubic and the fit, against the exact guideways."""
    from atn_viz.sim.granularity import granularity_study

    data, table = granularity_study()
    return Study(data, table, figure="granularity")


def suspension() -> Study:
    """Beyond the thesis (its §7 open question): the planned demo ride with each passive
    joint swept by frequency and damping, the rigid-model controller against the rigid
    run, and a free pitch hinge under the plan's braking (docs/studies.md)."""
    from atn_viz.sim.suspension_study import suspension_study

    data, table, runs = suspension_study()
    return Study(data, table, runs, figure="suspension")


def sampled() -> Study:
    """Beyond the thesis (its §7 open question): study 4 (Table 16) under the sampled
    controller, its rate and its sensors' noise swept (docs/studies.md)."""
    from atn_viz.sim.sampled_study import sampled_study

    data, table, runs = sampled_study()
    return Study(data, table, runs, figure="sampled")


STUDIES: dict[str, Callable[..., Study]] = {
    "planar-comparison": planar_comparison,
    "frame-validation": frame_validation,
    "general-comparison": general_comparison,
    "euler-spiral": euler_spiral,
    "controlled-planar": controlled_planar,
    "no-tilt-control": no_tilt_control,
    "general-controller": general_controller,
    "controlled-feedforward": feedforward,
    "granularity": granularity,
    "suspension": suspension,
    "sampled": sampled,
}
