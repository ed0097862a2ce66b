"""The suspension study (the thesis's ch. 7 question, docs/studies.md): does the feedback
linearization, designed on the rigid model, survive a cabin on springs, and where not?

The planned ride of the demo loop (``scenarios/planned_demo.toml``) with one passive joint at
a time (docs/model.md, "Suspension"), its stiffness and damping swept by the joint's natural
frequency and damping ratio; each run's tracking, tilt and comfort against the rigid run's.
And a free-hanging cabin's pitch under the plan's braking against ``atan(s̈/g)``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from atn_viz.dynamics.vehicle import Suspension, Vehicle
from atn_viz.io.scenario_file import load_scenario
from atn_viz.resources import scenarios_dir
from atn_viz.sim.result import SimulationResult
from atn_viz.sim.runner import Simulation

BASE = "planned_demo.toml"
#: a run degrades where one of these is more than this fraction worse than the rigid run's
DEGRADED = 0.10
#: what a run is judged by (the rigid run's beside it)
JUDGED = ("max_tracking_error_m", "max_tilt_error_rad", "max_lateral_mps2", "n_mv", "awk_z_mps2")
#: the actuator's rotor of the roll-compliance runs (kg m²): a geared drive's
ACTUATOR_INERTIA_KGM2 = 10.0
#: the swept natural frequencies (Hz) and damping ratios
PITCH_HZ = (0.6, 1.0, 2.0, 5.0)
ROLL_HZ = (0.5, 1.0, 2.0, 5.0, 15.0)
BOUNCE_HZ = (2.0, 5.0, 15.0)
RATIOS = (0.02, 0.2, 0.7)
#: the free pitch hinge's damping ratio (about its pendulum frequency) for the braking run
BRAKING_RATIO = 0.7


def _joint(v: Vehicle, joint: str, hz: float, ratio: float) -> Suspension:
    """The joint with natural frequency ``hz`` and damping ratio ``ratio`` on vehicle ``v``:
    pitch about its pendulum (``k_p + m_C g l_c`` over ``m_C l_c²``), roll compliance between
    the rotor and the cabin (their reduced inertia), the hanger under the cabin."""
    m, l_c, g = v.cabin_mass_kg, v.arm_length_m, v.gravity_mps2
    w = 2.0 * math.pi * hz
    if joint == "pitch":
        inertia = m * l_c * l_c
        k = max(0.0, w * w * inertia - m * g * l_c)
        return Suspension(pitch_stiffness_Nm_per_rad=k, pitch_damping_Nms=2 * ratio * w * inertia)
    if joint == "roll":
        J = ACTUATOR_INERTIA_KGM2
        reduced = J * m * l_c * l_c / (J + m * l_c * l_c)
        return Suspension(
            roll_stiffness_Nm_per_rad=w * w * reduced,
            roll_damping_Nms=2 * ratio * w * reduced,
            actuator_inertia_kgm2=J,
        )
    return Suspension(hanger_stiffness_N_per_m=w * w * m, hanger_damping_Ns_per_m=2 * ratio * w * m)


def _judged(r: SimulationResult) -> dict[str, Any]:
    comfort = r.metrics.get("comfort") or {}
    return {
        "end_reason": r.end_reason,
        "max_tracking_error_m": float(r.metrics["max_tracking_error_m"]),
        # the cabin's roll against the setpoint: what the passenger's tilt misses by
        "max_tilt_error_rad": float(np.max(np.abs(r["q_ref_rad"] - r["cabin_roll_rad"]))),
        "max_lateral_mps2": float(r.metrics["max_lateral_mps2"]),
        "n_mv": (comfort.get("en12299") or {}).get("n_mv"),
        "awk_z_mps2": (comfort.get("iso2631") or {}).get("awk_z_mps2"),
        "max_pitch_rad": float(np.max(np.abs(r["pitch_rad"]))),
        "max_bounce_m": float(np.max(np.abs(r["bounce_m"]))),
        "max_roll_twist_rad": float(np.max(np.abs(r["q_rad"] - r["cabin_roll_rad"]))),
    }


def _verdict(row: dict[str, Any], rigid: dict[str, Any]) -> str:
    if row["end_reason"].startswith("failed"):
        return "fails"
    worse = [
        k
        for k in JUDGED
        if row[k] is not None and rigid[k] and row[k] > (1.0 + DEGRADED) * rigid[k]
    ]
    return "holds" if not worse else "degrades: " + ", ".join(worse)


#: a braking is steady where |jerk| stays under this for :data:`SETTLE_S` (m/s³, s)
STEADY_JERK_MPS3, SETTLE_S = 0.05, 2.0


def hanging_pitch(r: SimulationResult, guideway: Any, g: float) -> np.ndarray:
    """The pitch at which a free-hanging cabin settles: along the bogie's specific force
    ``f_B = a_B − g_vec``, ``θ = atan2(f_B·Sx, f_B·Az)`` (``atan(s̈/g)`` on the level,
    the grade's angle more on a grade; docs/model.md, "Suspension")."""
    from atn_viz.geometry.stations import wrap_stations

    fr = guideway.evaluate(wrap_stations(r["s_m"], guideway.length_m, guideway.closed))
    R, k = fr.R, fr.k_1pm
    v2, a, phi = r["s_dot_mps"] ** 2, r["s_ddot_mps2"], r["cabin_roll_rad"]
    f_x = a + g * R[:, 0, 2]  # S components of f_B: a_B = s̈ Sx + ṡ² (k × Sx)
    f_y = v2 * k[:, 2] + g * R[:, 1, 2]
    f_z = -v2 * k[:, 1] + g * R[:, 2, 2]
    return np.arctan2(f_x, -np.sin(phi) * f_y + np.cos(phi) * f_z)


def braking_pitch(scn: Any, cg: Any) -> dict[str, Any]:
    """A free pitch hinge (no spring, damped at :data:`BRAKING_RATIO` of its pendulum) on
    the planned ride: its swing under the plan's braking, and where the braking has been
    steady for :data:`SETTLE_S` against :func:`hanging_pitch`."""
    v = scn.vehicle
    m, l_c, g = v.cabin_mass_kg, v.arm_length_m, v.gravity_mps2
    w = math.sqrt(g / l_c)
    susp = Suspension(pitch_damping_Nms=2 * BRAKING_RATIO * w * m * l_c * l_c)
    r = Simulation(replace(scn, vehicle=v.replace(suspension=susp)), cg).run()
    a = r["s_ddot_mps2"]
    calm = np.abs(r["jerk_mps3"]) < STEADY_JERK_MPS3
    window = max(1, round(SETTLE_S * scn.output_rate_hz))
    run = np.convolve(calm.astype(float), np.ones(window), mode="full")[: calm.size]
    steady = (run >= window) & (a < -0.5)
    settled = hanging_pitch(r, scn.guideway, g)
    r.series["hanging_pitch_rad"] = settled  # for the figure
    braking = a < -0.1
    hardest = int(np.argmin(a))
    return {
        "pitch_damping_Nms": float(susp.pitch_damping_Nms or 0.0),
        "end_reason": r.end_reason,
        "max_braking_accel_mps2": float(-a[hardest]),
        "max_pitch_braking_rad": float(-r["pitch_rad"][braking].min()),
        "atan_a_over_g_rad": float(math.atan(-a[hardest] / g)),
        "steady_samples": int(steady.sum()),
        "max_steady_deviation_rad": float(np.max(np.abs(r["pitch_rad"] - settled)[steady])),
        "max_steady_longitudinal_mps2": float(np.max(np.abs(r["longitudinal_mps2"][steady]))),
        "result": r,
    }


def suspension_study() -> tuple[dict[str, Any], str, list[SimulationResult]]:
    """The sweep's rows, its table, and the runs: the rigid one and the braking one (with
    its free-hanging angle, series ``hanging_pitch_rad``)."""
    scn, cg = load_scenario(scenarios_dir() / BASE)
    rigid_run = Simulation(scn, cg).run()
    rigid = _judged(rigid_run)
    rows: list[dict[str, Any]] = []
    for joint, freqs in (("pitch", PITCH_HZ), ("roll", ROLL_HZ), ("bounce", BOUNCE_HZ)):
        for hz in freqs:
            for ratio in RATIOS:
                susp = _joint(scn.vehicle, joint, hz, ratio)
                r = Simulation(replace(scn, vehicle=scn.vehicle.replace(suspension=susp)), cg).run()
                row = {"joint": joint, "frequency_Hz": hz, "damping_ratio": ratio}
                row.update(_numbers(susp, joint))
                row.update(_judged(r))
                row["verdict"] = _verdict(row, rigid)
                rows.append(row)
    braking = braking_pitch(scn, cg)
    runs = [rigid_run, braking.pop("result")]
    data = {"base": BASE, "rigid": rigid, "rows": rows, "braking": braking}
    return data, _table(data), runs


def _numbers(susp: Suspension, joint: str) -> dict[str, float]:
    names = {
        "pitch": ("pitch_stiffness_Nm_per_rad", "pitch_damping_Nms"),
        "roll": ("roll_stiffness_Nm_per_rad", "roll_damping_Nms"),
        "bounce": ("hanger_stiffness_N_per_m", "hanger_damping_Ns_per_m"),
    }[joint]
    return {
        "stiffness": float(getattr(susp, names[0]) or 0.0),
        "damping": float(getattr(susp, names[1]) or 0.0),
    }


def _table(data: dict[str, Any]) -> str:
    rigid, b = data["rigid"], data["braking"]
    head = (
        f"{'joint':<7}{'f Hz':>6}{'ζ':>6}{'stiffness':>11}{'damping':>10}{'track m':>10}"
        f"{'tilt rad':>10}{'lat m/s²':>10}{'N_MV':>7}{'awk_z':>8}{'joint max':>11}  verdict"
    )
    lines = [
        "Suspension (beyond the thesis, its §7): the planned demo ride, rigid-model controller",
        head,
        f"{'rigid':<7}{'':>6}{'':>6}{'':>11}{'':>10}{rigid['max_tracking_error_m']:>10.2e}"
        f"{rigid['max_tilt_error_rad']:>10.4f}{rigid['max_lateral_mps2']:>10.3f}"
        f"{rigid['n_mv']:>7.2f}{rigid['awk_z_mps2']:>8.4f}",
    ]
    for r in data["rows"]:
        largest = {
            "pitch": r["max_pitch_rad"],
            "roll": r["max_roll_twist_rad"],
            "bounce": r["max_bounce_m"],
        }[r["joint"]]
        n_mv = math.nan if r["n_mv"] is None else r["n_mv"]
        awk = math.nan if r["awk_z_mps2"] is None else r["awk_z_mps2"]
        lines.append(
            f"{r['joint']:<7}{r['frequency_Hz']:>6g}{r['damping_ratio']:>6g}{r['stiffness']:>11.4g}"
            f"{r['damping']:>10.4g}{r['max_tracking_error_m']:>10.2e}{r['max_tilt_error_rad']:>10.4f}"
            f"{r['max_lateral_mps2']:>10.3f}{n_mv:>7.2f}{awk:>8.4f}{largest:>11.3g}  {r['verdict']}"
        )
    lines += [
        f"joint max: the largest pitch (rad), roll twist q − φ (rad) or bounce (m); a run "
        f"degrades where one of track, tilt, lat, N_MV, awk_z is > {100 * DEGRADED:g} % over "
        f"the rigid run's",
        f"braking: a free pitch hinge (ζ = {BRAKING_RATIO:g}) swings forward up to "
        f"{b['max_pitch_braking_rad']:.4f} rad under the plan's braking (hardest "
        f"{b['max_braking_accel_mps2']:.3f} m/s²: atan(a/g) = {b['atan_a_over_g_rad']:.4f} rad);",
        f"  where the braking has been steady {SETTLE_S:g} s ({b['steady_samples']} samples) it "
        f"hangs along the bogie's specific force within {b['max_steady_deviation_rad']:.1e} rad "
        f"(the cabin's fore-and-aft force {b['max_steady_longitudinal_mps2']:.1e} m/s²)",
    ]
    return "\n".join(lines)
