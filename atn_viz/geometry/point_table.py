"""Guideways from surveyed point tables: a 5th-order spline through the points.

The spline is periodic for closed guideways; frames come from its exact derivatives and
are orthonormal by construction (the spline's speed is never trusted to be 1).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from scipy.interpolate import BSpline

from atn_viz.errors import InputError

Array = NDArray[np.float64]

#: the thesis's 5th-order spline; 7 is offered for tables that need more accuracy
SPLINE_DEGREE = 5
SPLINE_DEGREES = (5, 7)
#: what the library interpolates with: the files' degrees and the cubic the granularity
#: study compares them with (its fourth derivative is zero, its third jumps at every knot)
INTERPOLATION_DEGREES = (3, *SPLINE_DEGREES)


class PointSpline:
    """``r(t)`` through table points, ``t`` the table's ``s_m`` or cumulative chord length.

    Parameters
    ----------
    points_m : ndarray, shape (n, 3)
    closed : bool
        Periodic spline; a last point repeating the first is dropped.
    parameter_m : ndarray, shape (n,), optional
        The table's own stations (``s_m``), strictly increasing.
    """

    def __init__(
        self,
        points_m: Array,
        closed: bool,
        parameter_m: Array | None = None,
        degree: int = SPLINE_DEGREE,
    ):
        from scipy.interpolate import (
            make_interp_spline,  # only tables need it: keep it off start-up
        )

        if degree not in INTERPOLATION_DEGREES:
            raise InputError(
                f"spline degree must be one of {INTERPOLATION_DEGREES}, got {degree}",
                key="degree",
            )
        pts = np.asarray(points_m, dtype=float)
        if closed and len(pts) > 1 and np.linalg.norm(pts[-1] - pts[0]) < 1e-9:
            period_end = None if parameter_m is None else float(parameter_m[-1])
            pts = pts[:-1]
            parameter_m = None if parameter_m is None else parameter_m[:-1]
        else:
            period_end = None
        need = degree + 1
        if len(pts) < need:
            raise InputError(
                f"a degree-{degree} spline needs at least {need} points, got {len(pts)}",
                key="rows",
            )
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(chords < 1e-9):
            i = int(np.flatnonzero(chords < 1e-9)[0]) + 1
            raise InputError(
                f"point {i + 1} repeats point {i} (duplicate points)", key=f"row {i + 2}"
            )
        if parameter_m is None:
            t = np.concatenate(([0.0], np.cumsum(chords)))
        else:
            t = np.asarray(parameter_m, dtype=float)
            bad = np.flatnonzero(np.diff(t) <= 0)
            if bad.size:
                i = int(bad[0]) + 1
                raise InputError("s_m must increase strictly", key=f"row {i + 2}")
        if closed:
            closing = float(np.linalg.norm(pts[0] - pts[-1]))
            if period_end is None and parameter_m is not None:
                # the closing interval's station step, scaled like its neighbours' (s/chord)
                ratio = 0.5 * ((t[1] - t[0]) / chords[0] + (t[-1] - t[-2]) / chords[-1])
                period_end = t[-1] + closing * ratio
            end = period_end if period_end is not None else t[-1] + closing
            t = np.concatenate((t, [end]))
            pts = np.vstack((pts, pts[:1]))
            self.spline: BSpline = make_interp_spline(t, pts, k=degree, bc_type="periodic")
        else:
            self.spline = make_interp_spline(t, pts, k=degree)
        self.knots = t
        self.closed = closed
        self._derivs = [self.spline.derivative(k) for k in range(1, min(4, degree) + 1)]

    def derivatives(self, t: Array) -> list[Array]:
        """``[r, r', r'', r''', r'''']``, each shape (n, 3), at parameters ``t``."""
        out = [self.spline(t)] + [d(t) for d in self._derivs]
        return out + [np.zeros_like(out[0])] * (5 - len(out))  # beyond a cubic's degree
