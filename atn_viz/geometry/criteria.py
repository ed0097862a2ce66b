"""Design limits for passenger comfort: checked by the validator at a design speed, and kept
at every station by the speed planner (docs/planning.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from atn_viz.errors import InputError


@dataclass(frozen=True)
class Criteria:
    """The ``[criteria]`` table (docs/formats.md); without a design speed the limits are skipped."""

    design_speed_mps: float | None = None
    max_lateral_accel_mps2: float = 1.0
    max_tilt_deg: float = 25.0
    max_lateral_jerk_mps3: float = 0.6
    max_roll_rate_degps: float = 7.0
    max_roll_accel_degps2: float = 15.0
    max_grade: float = 0.10
    max_vertical_accel_mps2: float = 0.5
    gravity_mps2: float = 9.8
    # the speed planner's longitudinal limits (docs/planning.md)
    max_accel_mps2: float = 1.0
    max_decel_mps2: float = 1.25
    max_jerk_mps3: float = 1.0
    line_speed_mps: float = 15.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if value is None and name == "design_speed_mps":
                continue
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"must be a finite number > 0, got {value!r}", key=name)
        if self.max_tilt_deg >= 90:
            raise InputError(f"must be < 90, got {self.max_tilt_deg:g}", key="max_tilt_deg")
