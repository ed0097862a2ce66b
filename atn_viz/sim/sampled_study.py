"""The sampled-data study (the thesis's ch. 7 question, docs/studies.md): how fast must the
controller run, and how noisy may its sensors be, before thesis Table 16's performance goes?

Thesis study 4 (``scenarios/controlled_planar_{4,12}.toml``: Table 16's runs) under the
sampled controller (docs/model.md, "Sampled-data control"): the rate swept 10 … 1000 Hz
with exact sensors, then the sensors' noise swept at 100 Hz with and without the Kalman
filter; each run's Table 16 rows, tilt error and comfort against the continuous run's.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from atn_viz.control.settings import Sensors
from atn_viz.io.scenario_file import load_scenario
from atn_viz.resources import scenarios_dir
from atn_viz.sim.result import METRIC_KEYS, SimulationResult
from atn_viz.sim.runner import Simulation

#: Table 16's runs swept: the thesis's middle and fastest bogie poles (the fastest asks most
#: of the sampling), by scenario file
BASES = ("controlled_planar_4.toml", "controlled_planar_12.toml")
#: a run keeps Table 16's performance where none of :data:`JUDGED` is more than this
#: fraction worse than the continuous run's (issue 24: "within 10 %")
HOLDS = 0.10
#: what a run is judged by: Table 16's rows, the tilt error and the comfort indices
#: (the metrics of ``simulate --json`` that are maxima: Table 16's rows, :data:`METRIC_KEYS`)
TABLE_16 = tuple(k for k in METRIC_KEYS if k.startswith("max_"))
JUDGED = (*TABLE_16, "max_tilt_error_rad", "n_mv", "awd_y_mps2", "awk_z_mps2")
#: the swept controller rates (Hz), with exact sensors and no delay
RATES_HZ = (10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)
#: the noise sweep's rate (Hz) and its levels, multiples of :data:`ENCODER_NOISE`
NOISE_RATE_HZ = 100.0
NOISE_LEVELS = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
#: one level of sensor noise: encoder-grade standard deviations of s, ṡ, q, q̇
ENCODER_NOISE = (0.001, 0.01, 0.0005, 0.005)
ESTIMATORS = ("none", "kalman")
SEED = 1


def disturbance_levels(scn: Any) -> tuple[float, float]:
    """The Kalman filter's process noise from what study 4 knows it does not model: on the
    bogie, the controller's 1150 kg against the plant's 1400 kg (``Δm/m`` of the profile's
    peak acceleration); on the tilt, the gust's peak over the cabin's inertia about the
    pivot (``F_w / (m_C l_c)``)."""
    v = scn.vehicle
    model = scn.controller.vehicle or v
    m, m_hat = v.bogie_mass_kg + v.cabin_mass_kg, model.bogie_mass_kg + model.cabin_mass_kg
    a_max = getattr(scn.profile, "max_accel_mps2", 1.0)
    gust = max((abs(w.peak_N) for w in scn.winds), default=0.0)
    bogie = max(abs(m - m_hat) / m * a_max, 0.1)
    tilt = max(gust / (v.cabin_mass_kg * v.arm_length_m), 0.5)
    return bogie, tilt


def _judged(r: SimulationResult) -> dict[str, Any]:
    comfort = r.metrics.get("comfort") or {}
    iso, en = comfort.get("iso2631") or {}, comfort.get("en12299") or {}
    row: dict[str, Any] = {k: float(r.metrics[k]) for k in TABLE_16}
    row.update(
        {
            "end_reason": r.end_reason,
            "max_tilt_error_rad": float(np.max(np.abs(r["tilt_error_rad"]))),
            "n_mv": en.get("n_mv"),
            "awd_y_mps2": iso.get("awd_y_mps2"),
            "awk_z_mps2": iso.get("awk_z_mps2"),
        }
    )
    return row


def _worse(row: dict[str, Any], base: dict[str, Any]) -> list[str]:
    """The judged keys more than :data:`HOLDS` over the continuous run's ("fails": it did
    not finish)."""
    if row["end_reason"] != base["end_reason"]:
        return ["fails"]
    return [
        k
        for k in JUDGED
        if row[k] is not None and base[k] and not row[k] <= (1.0 + HOLDS) * base[k]
    ]


def _over(row: dict[str, Any], jerk: bool) -> bool:
    """Whether ``row`` misses (``jerk=False``: besides the two jerk maxima, which noise on
    a twice-differentiated reading shows first)."""
    return any(jerk or "jerk" not in k for k in row["worse"])


def _slowest(rows: list[dict[str, Any]], jerk: bool = True) -> float | None:
    """The slowest rate at which it and every faster rate hold."""
    best = None
    for r in sorted(rows, key=lambda r: -r["rate_hz"]):
        if _over(r, jerk):
            break
        best = r["rate_hz"]
    return best


def _largest(rows: list[dict[str, Any]], jerk: bool = True) -> float | None:
    """The largest noise level at which it and every lower level hold."""
    best = None
    for r in sorted(rows, key=lambda r: r["noise_level"]):
        if _over(r, jerk):
            break
        best = r["noise_level"]
    return best


def sampled_study(
    bases: tuple[str, ...] = BASES,
    rates: tuple[float, ...] = RATES_HZ,
    levels: tuple[float, ...] = NOISE_LEVELS,
    duration_s: float | None = None,
) -> tuple[dict[str, Any], str, list[SimulationResult]]:
    """The sweep's rows per base scenario, its table, and the runs the figure draws (per
    base: the continuous run, then the slowest rate's and 100 Hz with the largest noise).
    ``duration_s`` shortens every run (the test's reduced grid)."""
    out: dict[str, Any] = {"holds_within": HOLDS, "encoder_noise": list(ENCODER_NOISE)}
    studies, runs = [], []
    for name in bases:
        scn, cg = load_scenario(scenarios_dir() / name)
        if duration_s is not None:
            scn = replace(scn, duration_s=duration_s)
        assert scn.controller is not None
        cont_run = Simulation(scn, cg).run()
        base = _judged(cont_run)
        rate_rows = []
        for hz in rates:
            s = replace(scn, controller=replace(scn.controller, rate_hz=hz))
            row = {"rate_hz": hz, **_judged(Simulation(s, cg).run())}
            row["worse"] = _worse(row, base)
            rate_rows.append(row)
        noise_rows = []
        noisy_run = None
        d_s, d_q = disturbance_levels(scn)
        for est in ESTIMATORS:
            for level in levels:
                noise = tuple(level * x for x in ENCODER_NOISE)
                sensors = Sensors(
                    s_m=noise[0],
                    s_dot_mps=noise[1],
                    q_rad=noise[2],
                    q_dot_radps=noise[3],
                    seed=SEED,
                    estimator=est,
                    disturbance_accel_mps2=d_s,
                    disturbance_tilt_accel_radps2=d_q,
                )
                s = replace(
                    scn,
                    controller=replace(scn.controller, rate_hz=NOISE_RATE_HZ),
                    sensors=sensors,
                )
                r = Simulation(s, cg).run()
                row = {"estimator": est, "noise_level": level, **_judged(r)}
                row["noise"] = list(noise)
                row["worse"] = _worse(row, base)
                noise_rows.append(row)
                if est == "kalman" and level == max(levels):
                    noisy_run = r
        slowest = _slowest(rate_rows)
        by = {e: [r for r in noise_rows if r["estimator"] == e] for e in ESTIMATORS}
        largest = {e: _largest(by[e]) for e in ESTIMATORS}
        largest_no_jerk = {e: _largest(by[e], jerk=False) for e in ESTIMATORS}
        studies.append(
            {
                "base": name,
                "bogie_poles": list(scn.controller.bogie_poles),
                "continuous": base,
                "rates": rate_rows,
                "noise": noise_rows,
                "slowest_rate_hz": slowest,
                "slowest_rate_hz_but_jerk": _slowest(rate_rows, jerk=False),
                "largest_noise_level": largest,
                "largest_noise_level_but_jerk": largest_no_jerk,
                "disturbance_accel_mps2": d_s,
                "disturbance_tilt_accel_radps2": d_q,
            }
        )
        runs.append(cont_run)
        if noisy_run is not None:
            runs.append(noisy_run)
    out["studies"] = studies
    return out, _table(out), runs


#: the table's columns: (label, key, format)
_COLUMNS = (
    ("track m", "max_tracking_error_m", "{:>9.4g}"),
    ("tilt rad", "max_tilt_error_rad", "{:>9.3g}"),
    ("s̈ m/s²", "max_bogie_accel_mps2", "{:>8.3g}"),
    ("jerk", "max_bogie_jerk_mps3", "{:>8.3g}"),
    ("tilt jerk", "max_tilt_jerk_mps3", "{:>10.3g}"),
    ("P kW", "max_bogie_power_kW", "{:>7.3g}"),
    ("lat", "max_lateral_mps2", "{:>7.3g}"),
    ("N_MV", "n_mv", "{:>6.3g}"),
)


def _cells(row: dict[str, Any]) -> str:
    out = ""
    for _label, key, fmt in _COLUMNS:
        v = row[key]
        out += fmt.format(math.nan if v is None else v)
    return out


def _verdict(row: dict[str, Any]) -> str:
    return "holds" if not row["worse"] else "over: " + ", ".join(row["worse"])


def _table(data: dict[str, Any]) -> str:
    head = f"{'':<16}" + "".join(f"{label:>{len(fmt.format(0.0))}}" for label, _k, fmt in _COLUMNS)
    lines = [
        "Sampled-data control (beyond the thesis, its §7): thesis study 4 (Table 16) sampled, "
        "with noisy sensors"
    ]
    for st in data["studies"]:
        poles = ", ".join(f"{p:g}" for p in st["bogie_poles"])
        lines += [f"bogie poles [{poles}] ({st['base']}), exact sensors, no delay:", head]
        lines.append(f"{'continuous':<16}{_cells(st['continuous'])}")
        for r in st["rates"]:
            lines.append(f"{r['rate_hz']:>8g} Hz{'':<5}{_cells(r)}  {_verdict(r)}")
        lines.append(
            f"noise at {NOISE_RATE_HZ:g} Hz (× encoder: s 1 mm, ṡ 1 cm/s, q 0.5 mrad, q̇ 5 mrad/s):"
        )
        for r in st["noise"]:
            label = f"×{r['noise_level']:g} {r['estimator']}"
            lines.append(f"{label:<16}{_cells(r)}  {_verdict(r)}")
        largest = st["largest_noise_level"]
        lines.append(
            f"  (Kalman process noise: {st['disturbance_accel_mps2']:.3g} m/s² bogie, "
            f"{st['disturbance_tilt_accel_radps2']:.3g} rad/s² tilt: the mass mismatch, the gust)"
        )
        lines.append(
            f"→ slowest rate within {100 * HOLDS:g} %: "
            f"{_or_none(st['slowest_rate_hz'], ' Hz')}; largest noise within {100 * HOLDS:g} % "
            f"at {NOISE_RATE_HZ:g} Hz: {_or_none(largest['none'], '× encoder')} raw, "
            f"{_or_none(largest['kalman'], '× encoder')} with the Kalman filter"
        )
        but = st["largest_noise_level_but_jerk"]
        lines.append(
            f"  all but the jerks: slowest {_or_none(st['slowest_rate_hz_but_jerk'], ' Hz')}; "
            f"largest noise {_or_none(but['none'], '× encoder')} raw, "
            f"{_or_none(but['kalman'], '× encoder')} with the Kalman filter"
        )
    lines.append(
        f"a run holds where none of Table 16's rows, the tilt error max |q_ref − q|, N_MV, "
        f"a_wd,y, a_wk,z is > {100 * HOLDS:g} % over the continuous run's; seed {SEED}"
    )
    return "\n".join(lines)


def _or_none(v: float | None, unit: str) -> str:
    return "none of them" if v is None else f"{v:g}{unit}"
