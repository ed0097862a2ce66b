"""Vehicle parameters (the scenario file's ``[vehicle]`` table) as a frozen, checked object."""

from __future__ import annotations

import math
from dataclasses import dataclass

from atn_viz.errors import InputError

MODELS = ("general", "planar", "sympy")


#: what each parameter may be: a vehicle of this kind, with room on either side; beyond
#: these the equations turn so stiff or so fast that a run would not end (docs/model.md)
RANGES: dict[str, tuple[float, float]] = {
    "bogie_mass_kg": (1.0, 1e5),
    "cabin_mass_kg": (1.0, 1e5),
    "arm_length_m": (0.05, 20.0),
    "davis_c0_N": (0.0, 1e5),
    "davis_c1_Ns_per_m": (0.0, 1e5),
    "davis_c2_Ns2_per_m2": (0.0, 1e4),
    "arm_damping_Nms": (0.0, 1e5),
    "gravity_mps2": (0.1, 100.0),
}


@dataclass(frozen=True)
class Vehicle:
    """The suspended vehicle (docs/model.md, "Bodies" and "Forces").

    Parameters
    ----------
    bogie_mass_kg, cabin_mass_kg : float
        ``m_B`` and ``m_C``, > 0.
    arm_length_m : float
        ``l_c``, the rod from bogie to cabin, > 0.
    davis_c0_N, davis_c1_Ns_per_m, davis_c2_Ns2_per_m2 : float
        Davis resistance ``c0 sign(ṡ) + c1 ṡ + c2 ṡ|ṡ|``, ≥ 0.
    arm_damping_Nms : float
        ``c_c``, viscous damping of the arm, ≥ 0.
    gravity_mps2 : float
    model : {"general", "planar", "sympy"}
        Which equations of motion integrate the plant.
    arm_friction : tuple of 6 floats or None
        Makkar coefficients ``γ1..γ6``; ``None`` turns friction off.
    """

    bogie_mass_kg: float = 1400.0
    cabin_mass_kg: float = 100.0
    arm_length_m: float = 0.75
    davis_c0_N: float = 0.0
    davis_c1_Ns_per_m: float = 5.0
    davis_c2_Ns2_per_m2: float = 0.7
    arm_damping_Nms: float = 0.5
    gravity_mps2: float = 9.8
    model: str = "general"
    arm_friction: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name, (lo, hi) in RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"expected a number, got {value!r}", key=name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise InputError(f"must be between {lo:g} and {hi:g}, got {value:g}", key=name)
        if self.model not in MODELS:
            raise InputError(f"expected one of {MODELS}, got {self.model!r}", key="model")
        if self.arm_friction is not None:
            g = self.arm_friction
            if len(g) != 6 or not all(math.isfinite(x) and 0.0 <= x <= 1e4 for x in g):
                raise InputError(
                    "expected six numbers γ1..γ6 between 0 and 1e4", key="arm_friction"
                )

    @property
    def parameters(self) -> tuple[float, float, float, float, float, float, float, float]:
        """``m_B, m_C, l_c, g, c0, c1, c2, c_c`` as floats (the equations' constants)."""
        return (
            float(self.bogie_mass_kg),
            float(self.cabin_mass_kg),
            float(self.arm_length_m),
            float(self.gravity_mps2),
            float(self.davis_c0_N),
            float(self.davis_c1_Ns_per_m),
            float(self.davis_c2_Ns2_per_m2),
            float(self.arm_damping_Nms),
        )

    def replace(self, **changes: object) -> Vehicle:
        """A copy with some parameters changed (the controller's model of the plant)."""
        from dataclasses import replace

        return replace(self, **changes)  # type: ignore[arg-type]
