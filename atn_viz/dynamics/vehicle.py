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
    suspension : Suspension or None
        The passive joints between bogie and cabin; ``None``: the rigid model.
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
    suspension: Suspension | None = None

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


#: what each suspension parameter may be (docs/model.md, "Suspension"): a stiffness or an
#: inertia beyond these makes a mode so fast that the explicit integrator's steps would
#: not end a run; a roll spring, a hanger and the actuator's rotor cannot be zero
SUSPENSION_RANGES: dict[str, tuple[float, float]] = {
    "pitch_stiffness_Nm_per_rad": (0.0, 1e8),
    "pitch_damping_Nms": (0.0, 1e7),
    "roll_stiffness_Nm_per_rad": (1.0, 1e8),
    "roll_damping_Nms": (0.0, 1e7),
    "actuator_inertia_kgm2": (1e-3, 1e4),
    "hanger_stiffness_N_per_m": (10.0, 1e9),
    "hanger_damping_Ns_per_m": (0.0, 1e7),
}


@dataclass(frozen=True)
class Suspension:
    """The passive joints between bogie and cabin (docs/model.md, "Suspension"): the
    scenario's ``[vehicle.suspension]``. A joint is there when one of its keys is given.

    Parameters
    ----------
    pitch_stiffness_Nm_per_rad, pitch_damping_Nms : float or None
        The pitch hinge about the arm's lateral axis at the pivot, ``k_p θ + c_p θ̇``
        (either given: the hinge is there, the other is 0; stiffness 0 is a free swing).
    roll_stiffness_Nm_per_rad, roll_damping_Nms : float or None
        The torsional spring between the tilt actuator and the cabin, ``k_r (q − φ) +
        c_r (q̇ − φ̇)``; the stiffness is needed for roll compliance, > 0.
    actuator_inertia_kgm2 : float or None
        ``J_A``, the actuator's rotor as the tilt axis sees it (through its gear); needed
        with roll compliance (the actuator's angle is then a state of its own).
    hanger_stiffness_N_per_m, hanger_damping_Ns_per_m : float or None
        The hanger along the arm, ``k_h b + c_h ḃ`` beyond the cabin's weight; the
        stiffness is needed for bounce, > 0.
    """

    pitch_stiffness_Nm_per_rad: float | None = None
    pitch_damping_Nms: float | None = None
    roll_stiffness_Nm_per_rad: float | None = None
    roll_damping_Nms: float | None = None
    actuator_inertia_kgm2: float | None = None
    hanger_stiffness_N_per_m: float | None = None
    hanger_damping_Ns_per_m: float | None = None

    def __post_init__(self) -> None:
        for name, (lo, hi) in SUSPENSION_RANGES.items():
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"expected a number, got {value!r}", key=name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise InputError(f"must be between {lo:g} and {hi:g}, got {value:g}", key=name)
        needs = (
            ("roll_damping_Nms", "roll_stiffness_Nm_per_rad"),
            ("actuator_inertia_kgm2", "roll_stiffness_Nm_per_rad"),
            ("roll_stiffness_Nm_per_rad", "actuator_inertia_kgm2"),
            ("hanger_damping_Ns_per_m", "hanger_stiffness_N_per_m"),
        )
        for given, needed in needs:
            if getattr(self, given) is not None and getattr(self, needed) is None:
                raise InputError(f"needs {needed} beside it", key=given)

    @property
    def pitch(self) -> bool:
        return self.pitch_stiffness_Nm_per_rad is not None or self.pitch_damping_Nms is not None

    @property
    def roll(self) -> bool:
        return self.roll_stiffness_Nm_per_rad is not None

    @property
    def bounce(self) -> bool:
        return self.hanger_stiffness_N_per_m is not None

    @property
    def parameters(self) -> tuple[float, ...]:
        """``roll, k_r, c_r, J_A, pitch, k_p, c_p, bounce, k_h, c_h`` as floats (a joint's
        flag 1.0 where it is there, 0.0 where not; its numbers 0.0 then)."""

        def num(x: float | None) -> float:
            return 0.0 if x is None else float(x)

        return (
            float(self.roll),
            num(self.roll_stiffness_Nm_per_rad),
            num(self.roll_damping_Nms),
            num(self.actuator_inertia_kgm2),
            float(self.pitch),
            num(self.pitch_stiffness_Nm_per_rad),
            num(self.pitch_damping_Nms),
            float(self.bounce),
            num(self.hanger_stiffness_N_per_m),
            num(self.hanger_damping_Ns_per_m),
        )
