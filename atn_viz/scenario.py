"""A simulation scenario: guideway, vehicle, initial state, inputs or controller, wind, solver.

Below both the simulator (which runs it) and the readers (which build it from a file)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from atn_viz import limits
from atn_viz.control.settings import (
    Actuators,
    Controller,
    OpenLoop,
    PlannedProfile,
    Profile,
    Sensors,
)
from atn_viz.dynamics.forces import WindGust
from atn_viz.dynamics.vehicle import Vehicle
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Guideway

SOLVER_METHODS = ("DOP853", "RK45", "Radau", "LSODA")
#: the most samples a sampled controller takes in one run (each draws its noise up front)
MAX_CONTROLLER_SAMPLES = 4 * limits.MAX_OUTPUT_SAMPLES


@dataclass(frozen=True)
class Initial:
    s_m: float = 0.0
    s_dot_mps: float = 0.0
    q_rad: float = 0.0
    q_dot_radps: float = 0.0


@dataclass(frozen=True)
class Solver:
    """Adaptive integration settings: ``rtol``/``atol`` bound each step's local error."""

    method: str = "DOP853"
    rtol: float = 1e-10
    atol: float = 1e-10

    def __post_init__(self) -> None:
        if self.method not in SOLVER_METHODS:
            raise InputError(f"expected one of {SOLVER_METHODS}, got {self.method!r}", key="method")
        for name in ("rtol", "atol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 1e-14 <= v <= 1e-2):
                raise InputError(f"must be between 1e-14 and 1e-2, got {v:g}", key=name)


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs (docs/formats.md, "Scenario file")."""

    guideway: Guideway
    duration_s: float
    output_rate_hz: float = 100.0
    vehicle: Vehicle = field(default_factory=Vehicle)
    initial: Initial = field(default_factory=Initial)
    open_loop: OpenLoop | None = field(default_factory=OpenLoop)
    controller: Controller | None = None
    profile: Profile | PlannedProfile | None = None
    winds: tuple[WindGust, ...] = ()
    solver: Solver = field(default_factory=Solver)
    #: the sampled controller's sensors and actuators (need ``controller.rate_hz``)
    sensors: Sensors | None = None
    actuators: Actuators | None = None
    name: str = "scenario"
    source: str = ""
    text: str = ""

    def __post_init__(self) -> None:
        src = self.source or None
        T_max = limits.MAX_DURATION_S
        if not (math.isfinite(self.duration_s) and 0 < self.duration_s <= T_max):
            raise InputError(
                f"must be in (0, {T_max:g}] s, got {self.duration_s:g}", src, "duration_s"
            )
        if not (math.isfinite(self.output_rate_hz) and 0 < self.output_rate_hz <= 10000):
            raise InputError(
                f"must be in (0, 10000], got {self.output_rate_hz:g}", src, "output_rate_hz"
            )
        samples = self.duration_s * self.output_rate_hz
        if samples > limits.MAX_OUTPUT_SAMPLES:
            raise InputError(
                f"{samples:.3g} output samples is more than {limits.MAX_OUTPUT_SAMPLES:,}; "
                "lower output_rate_hz or duration_s",
                src,
                "output_rate_hz",
            )
        ini = self.initial
        for name, value, bound in (
            ("s_m", ini.s_m, limits.MAX_LENGTH_M),
            ("s_dot_mps", ini.s_dot_mps, 1000.0),
            ("q_rad", ini.q_rad, math.pi),
            ("q_dot_radps", ini.q_dot_radps, 200.0),
        ):
            if not (math.isfinite(value) and abs(value) <= bound):
                raise InputError(
                    f"must be within ±{bound:g}, got {value:g}", src, f"initial.{name}"
                )
        L = self.guideway.length_m
        if not self.guideway.closed and not (0.0 <= self.initial.s_m < L):
            raise InputError(
                f"start {self.initial.s_m:g} m is outside the open guideway [0, {L:.6g}) m",
                src,
                "initial.s_m",
            )
        if (self.open_loop is None) == (self.controller is None):
            raise InputError(
                "exactly one of open-loop inputs or a controller is needed", src, "controller"
            )
        if self.controller is not None:
            if self.profile is None:
                raise InputError("feedback_linearization needs a [profile]", src, "profile")
            if not self.guideway.closed and self.initial.s_m + self.profile.distance_m > L + 1e-9:
                raise InputError(
                    f"the profile's {self.profile.distance_m:g} m from s = {self.initial.s_m:g} m "
                    f"run past the end of the guideway ({L:.6g} m)",
                    src,
                    "profile.distance_m",
                )
        c = self.controller
        rate = None if c is None else c.rate_hz
        for key, part in (("sensors", self.sensors), ("actuators", self.actuators)):
            if part is not None and rate is None:
                raise InputError(
                    "needs a sampled controller: [controller] kind = "
                    '"feedback_linearization" with rate_hz',
                    src,
                    key,
                )
        if rate is not None and self.duration_s * rate > MAX_CONTROLLER_SAMPLES:
            raise InputError(
                f"{self.duration_s * rate:.3g} controller samples is more than "
                f"{MAX_CONTROLLER_SAMPLES:,}; lower rate_hz or duration_s",
                src,
                "controller.rate_hz",
            )

    @property
    def sampled(self) -> bool:
        """Whether the controller is sampled (``[controller] rate_hz``)."""
        return self.controller is not None and self.controller.rate_hz is not None
