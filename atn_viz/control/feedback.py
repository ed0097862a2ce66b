"""Inputs to the plant: constant open-loop inputs, or feedback linearization (docs/model.md).

Both give the inputs at one state (floats, inside the integrator) and at many (arrays, for
the output series) through the same lines.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from atn_viz.control.profile import reference
from atn_viz.control.settings import Controller, OpenLoop, PlannedProfile, Profile
from atn_viz.dynamics.general import MassForcing
from atn_viz.dynamics.plant import Plant
from atn_viz.geometry.comfort import apparent_gravity
from atn_viz.geometry.frames import Rows, Vec


class Inputs(Protocol):
    def __call__(
        self,
        t: Any,
        s: Any,
        s_dot: Any,
        q: Any,
        q_dot: Any,
        rows: Rows,
        k: Vec,
        dk: Vec,
        model_frame: tuple[Rows, Vec, Vec] | None = None,
    ) -> tuple[Any, Any, Any, Any]:
        """``F_P, T_A, s_ref, q_ref``."""
        ...


def tilt_setpoint(rows: Rows, k: Vec, s_dot: Any, gravity_mps2: float) -> Any:
    """``q_ref = atan2(−f_y, f_z)``: the rod along the apparent gravity at the bogie."""
    f_y, f_z = apparent_gravity(rows, k, s_dot, gravity_mps2)
    return np.arctan2(-f_y, f_z)


class OpenLoopInputs:
    """Constant ``F_P`` and ``T_A``; ``q_ref`` is reported, ``s_ref`` is NaN."""

    def __init__(self, settings: OpenLoop, gravity_mps2: float):
        self.F_P = settings.propulsion_N
        self.T_A = settings.tilt_torque_Nm
        self.g = gravity_mps2

    def __call__(
        self,
        t: Any,
        s: Any,
        s_dot: Any,
        q: Any,
        q_dot: Any,
        rows: Rows,
        k: Vec,
        dk: Vec,
        model_frame: Any = None,
    ) -> tuple[Any, Any, Any, Any]:
        zero = 0.0 * s_dot
        q_ref = tilt_setpoint(rows, k, s_dot, self.g)
        return self.F_P + zero, self.T_A + zero, zero + np.nan, q_ref


class FeedbackLinearization:
    """``[F_P, T_A] = M̂ [s̈_d, q̈_d] − f̂`` on the controller's model (thesis §5.5–5.6).

    Parameters
    ----------
    settings : Controller
    profile : Profile or PlannedProfile
    model : Plant
        The controller's model of the vehicle (no wind, no friction).
    s_start_m : float
        The profile starts here.
    """

    def __init__(
        self,
        settings: Controller,
        profile: Profile | PlannedProfile,
        model: Plant,
        s_start_m: float,
        lookup: Callable[[Any], tuple[Rows, Vec, Vec]] | None = None,
    ):
        self.settings = settings
        self.lookup = lookup  # the controller's view of the guideway, for the tilt preview
        self.profile = profile
        self.model = model
        self.s0 = s_start_m
        #: ``(λ_s, λ_q)``, ``λ_q = 0`` when the tilt is not controlled
        self.gains = (settings.bogie_lambda, settings.tilt_lambda or 0.0)
        self.g = model.vehicle.gravity_mps2

    def __call__(
        self,
        t: Any,
        s: Any,
        s_dot: Any,
        q: Any,
        q_dot: Any,
        rows: Rows,
        k: Vec,
        dk: Vec,
        model_frame: Any = None,
    ) -> tuple[Any, Any, Any, Any]:
        F_P, T_A, s_ref, q_ref, _mf = self.command(t, s, s_dot, q, q_dot, rows, k, dk, model_frame)
        return F_P, T_A, s_ref, q_ref

    def command(
        self,
        t: Any,
        s: Any,
        s_dot: Any,
        q: Any,
        q_dot: Any,
        rows: Rows,
        k: Vec,
        dk: Vec,
        model_frame: Any = None,
    ) -> tuple[Any, Any, Any, Any, MassForcing]:
        """``F_P, T_A, s_ref, q_ref`` and the controller's model ``M̂, f̂`` at the state (the
        sampled controller predicts with the model: docs/model.md)."""
        s_ref, v_ref, a_ref = reference(self.profile, t)
        s_ref = s_ref + self.s0
        m_rows, m_k, m_dk = model_frame if model_frame is not None else (rows, k, dk)
        preview = self.settings.tilt_preview_s
        if preview and self.lookup is not None:
            p_rows, p_k, _ = self.lookup(s + s_dot * preview)
            q_ref = tilt_setpoint(p_rows, p_k, s_dot, self.g)
        else:
            q_ref = tilt_setpoint(m_rows, m_k, s_dot, self.g)
        zero_wind = (0.0 * s_dot, 0.0 * s_dot, 0.0 * s_dot)
        mf = self.model.mass_forcing(s, m_rows, m_k, m_dk, s_dot, q, q_dot, zero_wind)
        F_P, T_A = feedback_law(
            mf,
            s,
            s_dot,
            q,
            q_dot,
            s_ref,
            v_ref,
            a_ref,
            q_ref,
            self.gains,
            self.settings.feedforward,
        )
        return F_P, T_A, s_ref, q_ref, mf


def feedback_law(
    mf: MassForcing,
    s: Any,
    s_dot: Any,
    q: Any,
    q_dot: Any,
    s_ref: Any,
    v_ref: Any,
    a_ref: Any,
    q_ref: Any,
    gains: tuple[float, float],
    feedforward: bool,
) -> tuple[Any, Any]:
    """``F_P, T_A`` that place the closed loop's poles at ``−λ_s`` and ``−λ_q`` (twice each).

    ``mf`` is the controller's model at the state; ``gains`` is ``(λ_s, λ_q)`` with
    ``λ_q = 0`` for no tilt control (``T_A = 0`` and ``F_P`` makes ``s̈ = s̈_d`` anyway).
    """
    lam, lq = gains
    if feedforward:
        s_dd = a_ref + 2.0 * lam * (v_ref - s_dot) + lam * lam * (s_ref - s)
    else:  # thesis form: lags the reference by 2 ṡ / λ at cruise
        s_dd = lam * lam * (s_ref - s) - 2.0 * lam * s_dot
    if lq == 0.0:
        q_dd = (mf.f2 - mf.M12 * s_dd) / mf.M22
        F_P = mf.M11 * s_dd + mf.M12 * q_dd - mf.f1
        return F_P, 0.0 * F_P
    q_dd = lq * lq * (q_ref - q) - 2.0 * lq * q_dot
    F_P = mf.M11 * s_dd + mf.M12 * q_dd - mf.f1
    T_A = mf.M12 * s_dd + mf.M22 * q_dd - mf.f2
    return F_P, T_A
