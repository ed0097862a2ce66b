"""Steady apparent gravity along the guideway and the tilt that lines the cabin up with it.

Shared by the validator (design limits) and the controller (tilt setpoint, docs/model.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.geometry.frames import Frames

Array = NDArray[np.float64]


def apparent_gravity(rows: Any, k: Any, speed_mps: Any, gravity_mps2: float) -> tuple[Any, Any]:
    """``f_y, f_z`` of ``f = ṡ² (k × Sx) − g_vec`` in the guideway frame (numbers or arrays).

    ``k × Sx = k_z Sy − k_y Sz``, so ``f_y = ṡ² k_z + g Sy_z`` and ``f_z = −ṡ² k_y + g Sz_z``.
    """
    v2 = speed_mps * speed_mps
    return v2 * k[2] + gravity_mps2 * rows[1][2], -v2 * k[1] + gravity_mps2 * rows[2][2]


def specific_force_components(
    frames: Frames, speed_mps: float | Array, gravity_mps2: float
) -> tuple[Array, Array]:
    """:func:`apparent_gravity` at every station of ``frames``."""
    R, k = frames.R, frames.k_1pm
    rows = tuple((R[:, i, 0], R[:, i, 1], R[:, i, 2]) for i in range(3))
    return apparent_gravity(rows, (k[:, 0], k[:, 1], k[:, 2]), np.asarray(speed_mps), gravity_mps2)


def tilt_setpoint(frames: Frames, speed_mps: float | Array, gravity_mps2: float) -> Array:
    """``q_ref = atan2(−f_y, f_z)`` (docs/model.md, "Tilt setpoint"), rad, shape (n,)."""
    f_y, f_z = specific_force_components(frames, speed_mps, gravity_mps2)
    return np.arctan2(-f_y, f_z)


def tilt_setpoint_rate(frames: Frames, speed_mps: float, gravity_mps2: float) -> Array:
    """``d q_ref / ds`` at constant speed, rad/m, shape (n,)."""
    f_y, f_z = specific_force_components(frames, speed_mps, gravity_mps2)
    v2 = speed_mps**2
    dk, dR = frames.dk_ds_1pm2, frames.dR_ds
    df_y = v2 * dk[:, 2] + gravity_mps2 * dR[:, 1, 2]
    df_z = -v2 * dk[:, 1] + gravity_mps2 * dR[:, 2, 2]
    return (-df_y * f_z + f_y * df_z) / (f_y * f_y + f_z * f_z)
