"""The plant: the vehicle's accelerations under one of the three model formulations.

``general`` (any guideway), ``planar`` (the hand closed form on a circle) and ``sympy``
(the KanesMethod derivation, slow, for verification) take the same state and inputs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from atn_viz.dynamics.general import (
    MassForcing,
    solve_2x2,
    vehicle_arm_torque,
    vehicle_mass_forcing,
    vehicle_resistance,
)
from atn_viz.dynamics.planar import Circle, planar_vehicle_mass_forcing
from atn_viz.dynamics.suspended import STATE, suspended_accelerations
from atn_viz.dynamics.vehicle import Vehicle
from atn_viz.geometry.frames import Rows, Vec, frame_rates
from atn_viz.geometry.guideway import Guideway


class Plant:
    """Accelerations of a vehicle on a guideway, one state (floats) or many (arrays).

    Parameters
    ----------
    vehicle : Vehicle
        Its ``model`` picks the formulation; wind and arm friction are included when given.
    guideway : Guideway
        Needed by the planar model, which checks that it is a horizontal circle.
    with_disturbances : bool
        ``False`` for a controller's model: no wind, no arm friction, and the rigid model
        whatever the vehicle's suspension (docs/model.md, "Suspension").
    """

    def __init__(self, vehicle: Vehicle, guideway: Guideway, with_disturbances: bool = True):
        self.vehicle = vehicle
        self.model = vehicle.model
        self.circle = Circle.of(guideway) if self.model == "planar" else None
        self.friction = vehicle.arm_friction if with_disturbances else None
        self.parameters = vehicle.parameters
        #: the joints' numbers (Suspension.parameters) of a suspended plant, else None: a
        #: controller's model is rigid whatever the vehicle's suspension
        self.suspension = (
            vehicle.suspension.parameters
            if with_disturbances and vehicle.suspension is not None
            else None
        )

    @property
    def state_size(self) -> int:
        """4 (``s, q, ṡ, q̇``), or 10 for a suspended plant (:data:`suspended.STATE`)."""
        return 4 if self.suspension is None else len(STATE)

    def initial_state(self, s_m: float, s_dot: float, q: float, q_dot: float) -> list[float]:
        """The state from the rigid one: the cabin's roll with the actuator, pitch and
        bounce at rest (the joints' equilibrium at rest)."""
        y = [s_m, q, s_dot, q_dot]
        if self.suspension is not None:
            y += [q, 0.0, 0.0, q_dot, 0.0, 0.0]
        return y

    def suspended_accelerations(
        self, rows: Any, k: Any, dk: Any, y: Any, F_P: Any, T_A: Any, wind_N: Vec
    ) -> tuple[Any, Any, Any, Any, Any]:
        """``(s̈, q̈, φ̈, θ̈, b̈)`` of a suspended plant at a state ``y`` (:data:`STATE`,
        floats) or at many (rows of arrays); the sympy model runs its own derivation."""
        assert self.suspension is not None
        susp = self.suspension
        if self.model == "sympy":
            return self._sympy_suspended(rows, k, dk, y, F_P, T_A, wind_N)
        return suspended_accelerations(
            rows, k, dk, y, self.parameters, susp, self.friction, wind_N, F_P, T_A
        )

    def _sympy_suspended(
        self, rows: Any, k: Any, dk: Any, y: Any, F_P: Any, T_A: Any, wind_N: Any
    ) -> tuple[Any, Any, Any, Any, Any]:
        from atn_viz.dynamics.derivation import sympy_suspended_accelerations

        assert self.suspension is not None
        p, j = self.parameters, self.suspension
        one = np.ndim(y[0]) == 0
        n = 1 if one else len(y[0])
        out = np.zeros((5, n))
        for i in range(n):

            def at(c: Any, i: int = i) -> float:
                return float(c) if one else float(c[i])

            col = [at(v) for v in y]
            pick: Any = tuple(tuple(at(c) for c in r) for r in rows)
            d1, d2 = frame_rates(
                pick, (at(k[0]), at(k[1]), at(k[2])), (at(dk[0]), at(dk[1]), at(dk[2]))
            )
            phi_dot = col[7] if j[0] > 0 else col[3]
            constants = [*p[:4], j[3], j[1], j[2], j[5], j[6], j[8], j[9]]
            constants += [
                float(np.broadcast_to(F_P, n)[i]),
                float(np.broadcast_to(T_A, n)[i]),
                float(self.resistance(col[2])),
                float(self.arm_torque(phi_dot)),
                *(float(np.broadcast_to(w, n)[i]) for w in wind_N),
            ]
            dofs = (j[0] > 0, j[4] > 0, j[7] > 0)
            out[:, i] = sympy_suspended_accelerations(
                np.array(pick), np.array(d1), np.array(d2), col, constants, dofs
            )
        if one:
            return tuple(float(x) for x in out[:, 0])  # type: ignore[return-value]
        return out[0], out[1], out[2], out[3], out[4]

    def resistance(self, s_dot: Any) -> Any:
        return vehicle_resistance(s_dot, self.parameters)

    def arm_torque(self, q_dot: Any) -> Any:
        """``c_c q̇ + T_f(q̇)``: what the arm's damping and friction take from the swing."""
        return vehicle_arm_torque(q_dot, self.parameters, self.friction)

    def mass_forcing(
        self,
        s: Any,
        rows: Rows,
        k: Vec,
        dk: Vec,
        s_dot: Any,
        q: Any,
        q_dot: Any,
        wind_N: Vec,
    ) -> MassForcing:
        """Mass matrix and input-free forcing (general or planar formulation)."""
        if self.circle is not None:
            c = self.circle
            return planar_vehicle_mass_forcing(
                c.curvature_1pm,
                c.phase0_rad,
                s,
                s_dot,
                q,
                q_dot,
                self.parameters,
                self.friction,
                wind_N,
            )
        if isinstance(q, float):
            cq, sq = math.cos(q), math.sin(q)
        else:
            cq, sq = np.cos(q), np.sin(q)
        return vehicle_mass_forcing(
            rows, k, dk, s_dot, cq, sq, q_dot, self.parameters, self.friction, wind_N
        )

    def accelerations(
        self,
        s: Any,
        rows: Rows,
        k: Vec,
        dk: Vec,
        s_dot: Any,
        q: Any,
        q_dot: Any,
        F_P: Any,
        T_A: Any,
        wind_N: Vec,
    ) -> tuple[Any, Any]:
        """``s̈, q̈`` at a state (floats) or at many (arrays, ``rows`` lists of arrays)."""
        if self.model == "sympy":
            return self._sympy(rows, k, dk, s_dot, q, q_dot, F_P, T_A, wind_N)
        return solve_2x2(self.mass_forcing(s, rows, k, dk, s_dot, q, q_dot, wind_N), F_P, T_A)

    def _sympy(
        self,
        rows: Any,
        k: Any,
        dk: Any,
        s_dot: Any,
        q: Any,
        q_dot: Any,
        F_P: Any,
        T_A: Any,
        wind_N: Any,
    ) -> tuple[Any, Any]:
        from atn_viz.dynamics.derivation import sympy_accelerations

        m_B, m_C, l_c, g = self.parameters[:4]
        if np.ndim(s_dot) == 0:
            d1, d2 = frame_rates(rows, k, dk)
            return sympy_accelerations(
                np.array(rows),
                np.array(d1),
                np.array(d2),
                s_dot,
                q,
                q_dot,
                m_B,
                m_C,
                l_c,
                g,
                F_P,
                T_A,
                self.resistance(s_dot),
                self.arm_torque(q_dot),
                wind_N,
            )
        n = len(s_dot)
        out = np.zeros((2, n))
        for i in range(n):
            pick = [[c[i] for c in r] for r in rows]
            out[:, i] = self._sympy(
                pick,
                [c[i] for c in k],
                [c[i] for c in dk],
                float(s_dot[i]),
                float(q[i]),
                float(q_dot[i]),
                float(np.broadcast_to(F_P, n)[i]),
                float(np.broadcast_to(T_A, n)[i]),
                [float(w[i]) for w in wind_N],
            )
        return out[0], out[1]
