"""The labelled result of one run: time series, inputs, derived outputs and metrics.

Recordings, CSV files and plots are all made from a :class:`SimulationResult`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: what the controller saw (docs/model.md, "Sampled-data control"): a sampled controller's
#: sensor readings and estimates, each held from its sample to the next; the continuous
#: controller's are the state itself; open loop: NaN
VIEW_COLUMNS = (
    "measured_s_m",
    "measured_s_dot_mps",
    "measured_q_rad",
    "measured_q_dot_radps",
    "estimated_s_m",
    "estimated_s_dot_mps",
    "estimated_q_rad",
    "estimated_q_dot_radps",
)

#: ``simulate --csv`` columns (docs/formats.md), in order
CSV_COLUMNS = (
    "t_s",
    "s_m",
    "s_dot_mps",
    "s_ddot_mps2",
    "jerk_mps3",
    "q_rad",
    "q_dot_radps",
    "q_ref_rad",
    "s_ref_m",
    "F_P_N",
    "T_A_Nm",
    "P_bogie_W",
    "P_tilt_W",
    "lateral_mps2",
    "vertical_mps2",
    "longitudinal_mps2",
    "energy_J",
    "x_m",
    "y_m",
    "z_m",
    # the suspension (docs/model.md, "Suspension"): rigid, 0 and the cabin rolls with q_rad
    "pitch_rad",
    "pitch_dot_radps",
    "bounce_m",
    "cabin_roll_rad",
    *VIEW_COLUMNS,
)

#: metric keys of ``simulate --json`` (docs/formats.md), in order
METRIC_KEYS = (
    "max_bogie_accel_mps2",
    "max_bogie_jerk_mps3",
    "max_tilt_accel_mps2",
    "max_tilt_jerk_mps3",
    "max_bogie_power_kW",
    "max_tilt_power_kW",
    "max_tracking_error_m",
    "max_horizontal_reaction_mps2",
    "max_vertical_reaction_mps2",
    "max_lateral_mps2",
    "max_vertical_mps2",
    "end_reason",
    "wall_s",
)

#: the comfort indices of ``simulate --json``'s ``comfort`` object (docs/planning.md),
#: by standard; sweep rows and the editor carry them flat, under these names
COMFORT_KEYS = {
    "iso2631": (
        "awd_x_mps2",
        "awd_y_mps2",
        "awk_z_mps2",
        "mtvv_y_mps2",
        "vdv_z_mps1_75",
        "msdv_z_mps1_5",
    ),
    "en12299": ("n_mv", "p_ct_standing_pct", "p_ct_seated_pct"),
}
#: sweep row metrics: the maxima, the comfort indices, then how the run ended
ROW_METRIC_KEYS = (
    *METRIC_KEYS[:-2],
    *(k for keys in COMFORT_KEYS.values() for k in keys),
    *METRIC_KEYS[-2:],
)


def flat_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """The metrics with the ``comfort`` object's indices as top-level keys (in
    :data:`ROW_METRIC_KEYS` order; ``None`` where an index is missing)."""
    comfort = metrics.get("comfort") or {}
    flat = {k: v for k, v in metrics.items() if k != "comfort"}
    for standard, keys in COMFORT_KEYS.items():
        values = comfort.get(standard) or {}
        for k in keys:
            flat[k] = values.get(k)
    return {k: flat.get(k) for k in ROW_METRIC_KEYS}


#: name suffixes and the units they stand for, for labels people read
_UNIT_SUFFIXES = (
    ("_mps1_75", "m/s^1.75"),
    ("_mps1_5", "m/s^1.5"),
    ("_pct", "%"),
    ("_mps3", "m/s³"),
    ("_mps2", "m/s²"),
    ("_mps", "m/s"),
    ("_kW", "kW"),
    ("_rad", "rad"),
    ("_deg", "°"),
    ("_m", "m"),
    ("_s", "s"),
    ("_N", "N"),
    ("_J", "J"),
)


def metric_label(key: str) -> str:
    """A metric's key as words with its unit: ``max_tracking_error_m`` → ``max tracking
    error [m]``, ``end_reason`` → ``end reason``."""
    for suffix, unit in _UNIT_SUFFIXES:
        if key.endswith(suffix):
            return f"{key[: -len(suffix)].replace('_', ' ')} [{unit}]"
    return key.replace("_", " ")


@dataclass
class SimulationResult:
    """One run.

    Attributes
    ----------
    series : dict of ndarray, each shape (n,)
        Every :data:`CSV_COLUMNS` entry, plus ``tilt_accel_mps2``, ``tilt_jerk_mps3``,
        ``horizontal_reaction_mps2``, ``vertical_reaction_mps2``, ``tilt_error_rad``,
        ``tracking_error_m``, ``cabin_roll_rate_radps`` (the cabin's roll velocity in the
        world: ``q̇ + ṡ k_x``).
    metrics : dict
        :data:`METRIC_KEYS`.
    end_reason : str
        ``"duration"``, ``"end_of_guideway"`` or ``"failed: …"``.
    """

    name: str
    series: dict[str, Array]
    metrics: dict[str, Any]
    end_reason: str
    curvature_jumps: bool = False
    joint_stops: int = 0
    rhs_evaluations: int = 0
    engine: str = "reference"  # "compiled" or "reference" (see Simulation)

    @property
    def failed(self) -> bool:
        return self.end_reason.startswith("failed")

    @property
    def t_s(self) -> Array:
        return self.series["t_s"]

    def __getitem__(self, key: str) -> Array:
        return self.series[key]

    def subset(self, rows: Any) -> SimulationResult:
        """The samples ``rows`` selects (a mask or indices), with the same metrics."""
        series = {k: v[rows] for k, v in self.series.items()}
        return replace(self, series=series)

    def to_csv(self, path: Path) -> None:
        table = np.column_stack([self.series[c] for c in CSV_COLUMNS])
        np.savetxt(
            path, table, delimiter=",", header=",".join(CSV_COLUMNS), comments="", fmt="%.15g"
        )
