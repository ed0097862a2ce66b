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
#: ``[sensors] estimator``: the controller uses the measurements as they are, or a
#: steady-state Kalman filter per channel (docs/model.md, "Sampled-data control")
ESTIMATORS = ("none", "kalman")
#: ``[sensors]`` noise keys: the CSV column each measures, and the largest standard deviation
SENSOR_NOISE = {"s_m": 10.0, "s_dot_mps": 10.0, "q_rad": 1.0, "q_dot_radps": 10.0}
#: the fastest controller rate (Hz) and the longest latency (s)
MAX_RATE_HZ = 10_000.0
MAX_DELAY_S = 1.0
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
    #: sampled-data control: the inputs are computed at ``rate_hz`` and held (zero-order
    #: hold); ``None`` is the continuous controller. ``delay_s``: each input is applied
    #: this long after the sample it was computed from (docs/model.md)
    rate_hz: float | None = None
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if self.rate_hz is not None and not (
            math.isfinite(self.rate_hz) and 0.0 < self.rate_hz <= MAX_RATE_HZ
        ):
            raise InputError(
                f"must be in (0, {MAX_RATE_HZ:g}] Hz, got {self.rate_hz:g}", key="rate_hz"
            )
        if not (math.isfinite(self.delay_s) and 0.0 <= self.delay_s <= MAX_DELAY_S):
            raise InputError(
                f"must be between 0 and {MAX_DELAY_S:g} s, got {self.delay_s:g}", key="delay_s"
            )
        if self.delay_s and self.rate_hz is None:
            raise InputError(
                "needs rate_hz (the continuous controller has no latency)", key="delay_s"
            )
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


@dataclass(frozen=True)
class Sensors:
    """``[sensors]``: what the sampled controller measures (docs/model.md, "Sampled-data
    control"). Each noise is the standard deviation of white Gaussian noise added to the
    quantity of that CSV column at every sample; ``seed`` draws them (same seed, same run).

    ``disturbance_accel_mps2`` and ``disturbance_tilt_accel_radps2`` are the Kalman filter's
    process noise: the standard deviation of the accelerations its model does not know
    (wind, friction, the model's mismatch), per channel.
    """

    s_m: float = 0.0
    s_dot_mps: float = 0.0
    q_rad: float = 0.0
    q_dot_radps: float = 0.0
    seed: int = 0
    estimator: str = "none"
    disturbance_accel_mps2: float = 0.1
    disturbance_tilt_accel_radps2: float = 0.5

    def __post_init__(self) -> None:
        for name, top in SENSOR_NOISE.items():
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= top):
                raise InputError(f"must be between 0 and {top:g}, got {v:g}", key=name)
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int)
            or not (0 <= self.seed < 2**63)
        ):
            raise InputError(f"must be an integer ≥ 0, got {self.seed!r}", key="seed")
        if self.estimator not in ESTIMATORS:
            raise InputError(
                f"expected one of {ESTIMATORS}, got {self.estimator!r}", key="estimator"
            )
        for name, top in (
            ("disturbance_accel_mps2", 100.0),
            ("disturbance_tilt_accel_radps2", 1000.0),
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 < v <= top):
                raise InputError(f"must be in (0, {top:g}], got {v:g}", key=name)

    @property
    def noise(self) -> tuple[float, float, float, float]:
        """The standard deviations of ``s, ṡ, q, q̇`` (m, m/s, rad, rad/s)."""
        return (self.s_m, self.s_dot_mps, self.q_rad, self.q_dot_radps)


@dataclass(frozen=True)
class Actuators:
    """``[actuators]``: what the motors can give. Each command of the sampled controller is
    first slewed (its step from the previous one at most ``rate / rate_hz``), then saturated
    (at most ``±max``); ``None``: no limit."""

    max_propulsion_N: float | None = None
    max_tilt_torque_Nm: float | None = None
    max_propulsion_rate_Nps: float | None = None
    max_tilt_torque_rate_Nmps: float | None = None

    def __post_init__(self) -> None:
        for name in (
            "max_propulsion_N",
            "max_tilt_torque_Nm",
            "max_propulsion_rate_Nps",
            "max_tilt_torque_rate_Nmps",
        ):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and 0.0 < v <= 1e9):
                raise InputError(f"must be in (0, 1e9], got {v:g}", key=name)

    def limits(self, rate_hz: float) -> tuple[float, float, float, float]:
        """``(max F_P, max T_A, max step of F_P, max step of T_A)`` per sample; ``inf``
        where there is no limit."""
        inf = math.inf

        def get(v: float | None, scale: float = 1.0) -> float:
            return inf if v is None else v / scale

        return (
            get(self.max_propulsion_N),
            get(self.max_tilt_torque_Nm),
            get(self.max_propulsion_rate_Nps, rate_hz),
            get(self.max_tilt_torque_rate_Nmps, rate_hz),
        )
