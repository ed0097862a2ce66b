"""Pieces of the editor's 3D scene that are plain computation: what to colour the guideway
by, the colours, the support columns, the vehicle's pose along a run."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.geometry.comfort import specific_force_components, tilt_setpoint, tilt_setpoint_rate
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.frames import Frames
from atn_viz.geometry.guideway import Guideway
from atn_viz.io.stations import station_grid

Array = NDArray[np.float64]

QUANTITIES = ("curvature", "required tilt", "lateral jerk", "comfort margin")
UNITS = {"curvature": "1/km", "required tilt": "deg", "lateral jerk": "m/s³", "comfort margin": "–"}


@dataclass
class Sampled:
    """The guideway sampled for drawing, with every quantity the scene can colour by."""

    s_m: Array
    frames: Frames
    values: dict[str, Array]


def sample(guideway: Guideway, criteria: Criteria, step_m: float = 2.0) -> Sampled:
    """Stations every ``step_m`` (and at joints) with curvature, tilt, jerk and comfort margin
    (:func:`values_at`)."""
    s = station_grid(guideway, step_m)
    fr = guideway.evaluate(s)
    return Sampled(s, fr, values_at(fr, criteria))


def values_at(fr: Frames, criteria: Criteria) -> dict[str, Array]:
    """Every quantity of :data:`QUANTITIES` at the frames' stations, shape (n,) each.

    The comfort margin is ``min over limits of (1 − value / limit)``: 1 on a level straight,
    0 at a limit, negative beyond it.
    """
    v = criteria.design_speed_mps or 12.0
    g = criteria.gravity_mps2
    q_ref = tilt_setpoint(fr, v, g)
    jerk = v**3 * np.abs(fr.dk_ds_1pm2[:, 2])
    roll = np.degrees(np.abs(v * tilt_setpoint_rate(fr, v, g)))
    q_max = math.radians(criteria.max_tilt_deg)
    q = np.clip(q_ref, -q_max, q_max)
    f_y, f_z = specific_force_components(fr, v, g)
    lateral = np.abs(f_y * np.cos(q) + f_z * np.sin(q))
    ratios = np.stack(
        [
            np.degrees(np.abs(q_ref)) / criteria.max_tilt_deg,
            lateral / criteria.max_lateral_accel_mps2,
            jerk / criteria.max_lateral_jerk_mps3,
            roll / criteria.max_roll_rate_degps,
            np.abs(fr.grade) / criteria.max_grade,
            v * v * np.abs(fr.k_1pm[:, 1]) / criteria.max_vertical_accel_mps2,
        ]
    )
    return {
        "curvature": fr.curvature_1pm * 1000.0,
        "required tilt": np.degrees(np.abs(q_ref)),
        "lateral jerk": jerk,
        "comfort margin": 1.0 - ratios.max(axis=0),
    }


#: what the centreline can be coloured by from the speed planner's plan (the Plan tab)
PLAN_QUANTITIES = ("planned speed", "binding limit")
#: a grey for stations no limit holds
FREE_COLOUR = (150, 150, 150)


def plan_colours(plan: Any, s_m: Array, quantity: str) -> NDArray[np.uint8]:
    """Colours at guideway stations ``s_m`` from a plan: its speed on the blue–red ramp
    (0 to line speed), or the colour of the limit that holds each station (the colours of
    the ``plan --plot`` figure; grey where none does)."""
    from matplotlib.colors import to_rgb

    from atn_viz.planning.output import COLOURS

    g = plan.guideway
    d = s_m - plan.trip.from_s_m
    d = np.mod(d, g.length_m) if g.closed else d
    if quantity == "planned speed":
        v = np.interp(d, plan.d_m, plan.v_mps)
        return colours(v, 0.0, plan.criteria.line_speed_mps)
    names = plan.binding
    idx = np.clip(np.searchsorted(plan.d_m, d), 0, len(names) - 1)
    palette = {k: tuple(int(255 * c) for c in to_rgb(v)) for k, v in COLOURS.items()}
    return np.array([palette.get(names[i], FREE_COLOUR) for i in idx], dtype=np.uint8)


def colours(values: Array, lo: float | None = None, hi: float | None = None) -> NDArray[np.uint8]:
    """A blue–green–yellow–red ramp over ``[lo, hi]`` (defaults: the values' range), (n, 3)."""
    v = np.asarray(values, dtype=float)
    lo = float(np.nanmin(v)) if lo is None else lo
    hi = float(np.nanmax(v)) if hi is None else hi
    t = np.clip((v - lo) / (hi - lo), 0.0, 1.0) if hi > lo else np.zeros_like(v)
    stops = np.array([[40, 80, 200], [40, 170, 120], [240, 210, 40], [220, 50, 40]], dtype=float)
    x = t * (len(stops) - 1)
    i = np.minimum(x.astype(int), len(stops) - 2)
    f = (x - i)[:, None]
    return ((1 - f) * stops[i] + f * stops[i + 1]).astype(np.uint8)


def support_columns(
    s_m: Array, position_m: Array, length_m: float, spacing_m: float = 30.0, ground_z_m: float = 0.0
) -> Array:
    """Segments ``(n, 2, 3)`` from the beam down to the ground, every ``spacing_m``.

    Placed on the drawn centreline: ``position_m`` (shape (k, 3)) at stations ``s_m``
    (increasing, from 0 to ``length_m``), interpolated between them (within ``h²/8R`` of
    the guideway for stations ``h`` apart on a curve of radius ``R``: 0.7 mm at 1.25 m on
    300 m).
    """
    s = np.arange(0.0, length_m, spacing_m)
    p = np.column_stack([np.interp(s, s_m, position_m[:, k]) for k in range(3)])
    top = p + np.array([0.0, 0.0, 1.15])  # the beam's top surface
    bottom = top.copy()
    bottom[:, 2] = ground_z_m
    keep = top[:, 2] > ground_z_m + 0.5
    return np.stack([top[keep], bottom[keep]], axis=1)


def cabin_quaternions_xyzw(roll_rad: Array, pitch_rad: Array) -> Array:
    """The cabin's rotation in the vehicle (guideway) frame: rolled by ``φ`` about ``Sx``,
    then pitched by ``θ`` about the rolled ``Ay`` (docs/model.md, "Suspension"; a rigid
    cabin: ``φ = q``, ``θ = 0``).

    Parameters
    ----------
    roll_rad, pitch_rad : ndarray, shape (n,)
        The cabin's roll ``φ`` (``cabin_roll_rad``) and pitch ``θ`` (``pitch_rad``).

    Returns
    -------
    ndarray, shape (n, 4)
        Quaternions ``xyzw`` (scipy's order; viser takes ``wxyz``): the product of the roll
        about ``x`` and the pitch about ``y``, exactly the roll alone where ``θ = 0``.
    """
    sr, cr = np.sin(np.asarray(roll_rad) / 2), np.cos(np.asarray(roll_rad) / 2)
    sp, cp = np.sin(np.asarray(pitch_rad) / 2), np.cos(np.asarray(pitch_rad) / 2)
    return np.column_stack([sr * cp, cr * sp, sr * sp, cr * cp])
