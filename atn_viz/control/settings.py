"""Controller settings and the displacement profile (scenario ``[controller]``, ``[profile]``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz import limits
from atn_viz.dynamics.vehicle import Vehicle
from atn_viz.errors import InputError

CONTROLLER_KINDS = ("feedback_linearization", "open_loop")
CONTROLLER_MODELS = ("planar", "general")
#: ``[profile] kind``: the thesis's ramp–cruise–ramp, or the speed planner's plan
PROFILE_KINDS = ("ramp", "planned")


#: the fastest pole: gains λ² = 1e6 already ask for a force far beyond any motor
MAX_POLE = 1000.0
#: the largest constant input, N and N·m
MAX_INPUT = 1e7


def _double_pole(poles: tuple[float, ...] | None, key: str) -> float | None:
    """``λ`` of a critically damped pair ``[−λ, −λ]`` (docs/model.md: the gains are λ², 2λ)."""
    if poles is None:
        return None
    if len(poles) != 2 or not all(math.isfinite(p) for p in poles):
        raise InputError("expected two finite poles [−λ, −λ]", key=key)
    if poles[0] != poles[1]:
        raise InputError(
            f"expected a repeated (critically damped) pair [−λ, −λ], got {list(poles)}", key=key
        )
    if poles[0] >= 0:
        raise InputError(f"poles must be negative (stable), got {list(poles)}", key=key)
    if poles[0] < -MAX_POLE:
        raise InputError(f"poles faster than −{MAX_POLE:g} 1/s, got {list(poles)}", key=key)
    return -poles[0]


@dataclass(frozen=True)
class OpenLoop:
    """Constant inputs: propulsion along +Sx and tilt torque about Ax."""

    propulsion_N: float = 0.0
    tilt_torque_Nm: float = 0.0

    def __post_init__(self) -> None:
        for name in ("propulsion_N", "tilt_torque_Nm"):
            v = getattr(self, name)
            if not (math.isfinite(v) and abs(v) <= MAX_INPUT):
                raise InputError(f"must be within ±{MAX_INPUT:g}, got {v:g}", key=name)


@dataclass(frozen=True)
class Profile:
    """Displacement profile (thesis eq. 97): dwell, ramp up, cruise, ramp down, stop at ``D``."""

    max_accel_mps2: float
    cruise_speed_mps: float
    distance_m: float
    dwell_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("max_accel_mps2", "cruise_speed_mps", "distance_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"must be > 0, got {v:g}", key=name)
        if not (math.isfinite(self.dwell_s) and 0 <= self.dwell_s <= limits.MAX_DURATION_S):
            raise InputError(
                f"must be between 0 and {limits.MAX_DURATION_S:g} s, got {self.dwell_s:g}",
                key="dwell_s",
            )
        for name, top in (("max_accel_mps2", 100.0), ("cruise_speed_mps", 1000.0)):
            if getattr(self, name) > top:
                raise InputError(f"must be ≤ {top:g}, got {getattr(self, name):g}", key=name)
        if self.distance_m < self.cruise_speed_mps * self.ramp_s:
            raise InputError(
                f"D = {self.distance_m:g} m is shorter than the ramps need "
                f"(v0·T = {self.cruise_speed_mps * self.ramp_s:g} m with T = 2 v0 / a_max); "
                "lower cruise_speed_mps or raise max_accel_mps2",
                key="distance_m",
            )

    @property
    def ramp_s(self) -> float:
        """``T = 2 v0 / a_max``."""
        return 2.0 * self.cruise_speed_mps / self.max_accel_mps2


@dataclass(frozen=True, eq=False)
class PlannedProfile:
    """A planned speed profile (``[profile] kind = "planned"``, docs/planning.md): the
    reference is the plan's table ``t, s, ṡ, s̈`` (rows by time; ``s`` from the start)."""

    table: NDArray[np.float64]  # (n, 4): t_s, s_m, v_mps, a_mps2
    dwell_s: float = 0.0
    #: what it was planned from (a :class:`~atn_viz.planning.speed.Trip` and the
    #: :class:`~atn_viz.geometry.criteria.Criteria`), so that a sweep can plan it again
    trip: Any = None
    criteria: Any = None
    #: seconds simulated after the plan ends, where a scenario's duration is the plan's
    settle_s: float = 3.0

    @property
    def distance_m(self) -> float:
        return float(self.table[-1, 1])

    @property
    def duration_s(self) -> float:
        return float(self.table[-1, 0])


@dataclass(frozen=True)
class Controller:
    """Feedback linearization with pole placement (docs/model.md, "Controller")."""

    model: str = "planar"
    bogie_poles: tuple[float, float] = (-12.0, -12.0)
    tilt_poles: tuple[float, float] | None = (-10.0, -10.0)
    feedforward: bool = False
    vehicle: Vehicle | None = None  # the controller's model of the plant
    #: beyond the thesis: aim the tilt at the setpoint this far ahead (s + ṡ t_p); 0 is
    #: the thesis's setpoint at the bogie. 2/λ_q cancels the tilt loop's lag on spirals.
    tilt_preview_s: float = 0.0

    def __post_init__(self) -> None:
        if self.model not in CONTROLLER_MODELS:
            raise InputError(
                f"expected one of {CONTROLLER_MODELS}, got {self.model!r}", key="model"
            )
        _double_pole(self.bogie_poles, "bogie_poles")
        _double_pole(self.tilt_poles, "tilt_poles")
        if not (math.isfinite(self.tilt_preview_s) and 0.0 <= self.tilt_preview_s <= 10.0):
            raise InputError(
                f"must be between 0 and 10 s, got {self.tilt_preview_s:g}", key="tilt_preview_s"
            )
        if self.tilt_preview_s and self.tilt_poles is None:
            raise InputError("needs tilt_poles (tilt control is off)", key="tilt_preview_s")

    @property
    def bogie_lambda(self) -> float:
        lam = _double_pole(self.bogie_poles, "bogie_poles")
        assert lam is not None
        return lam

    @property
    def tilt_lambda(self) -> float | None:
        return _double_pole(self.tilt_poles, "tilt_poles")
