"""Geometry validation: frame checks, joint continuity, closure and comfort design limits.

:func:`validate` samples the guideway every 0.25 m and at every joint (both sides) and
returns a :class:`Report` the command line prints as a table or JSON (docs/formats.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from atn_viz import tolerances as tol
from atn_viz.geometry.comfort import specific_force_components, tilt_setpoint, tilt_setpoint_rate
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.frames import Frames
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.stations import distinct_sorted

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Check:
    name: str
    passed: bool
    value: float | None
    limit: float | None
    at_s_m: float | None
    message: str = ""
    skipped: bool = False
    #: where a site check fails, ``(first, last)`` 3D stations of each failing stretch
    stretches: tuple[tuple[float, float], ...] = ()

    def cells(self, digits: int = 4, none: str = "-") -> tuple[str, str, str]:
        """Worst value, limit and station as text, for tables."""
        value = none if self.value is None else f"{self.value:.{digits}g}"
        limit = none if self.limit is None else f"{self.limit:.{digits}g}"
        at = none if self.at_s_m is None else f"{self.at_s_m:.2f}"
        return value, limit, at

    def as_dict(self) -> dict[str, object]:
        out: dict[str, object] = {
            "name": self.name,
            "passed": self.passed,
            "value": self.value,
            "limit": self.limit,
            "at_s_m": self.at_s_m,
        }
        if self.skipped:
            out["skipped"] = True
        if self.message:
            out["message"] = self.message
        if self.stretches:
            out["failing_stretches_s_m"] = [list(iv) for iv in self.stretches]
        return out


@dataclass(frozen=True)
class FrameErrors:
    max_orthonormality_error: float
    max_det_error: float


@dataclass
class Report:
    guideway: str
    length_m: float
    checks: list[Check]
    frame: FrameErrors
    frenet: FrameErrors
    frenet_undefined_m: list[tuple[float, float]] = field(default_factory=list)
    frenet_flips_m: list[float] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def as_dict(self) -> dict[str, object]:
        return {
            "guideway": self.guideway,
            "length_m": self.length_m,
            "passed": self.passed,
            "checks": [c.as_dict() for c in self.checks],
            "frame": vars(self.frame),
            "frenet": {
                **vars(self.frenet),
                "undefined_at_s_m": [list(iv) for iv in self.frenet_undefined_m],
                "flips_at_s_m": self.frenet_flips_m,
            },
        }


def frame_errors(R: Array) -> tuple[Array, Array]:
    """Per-station ``max |R Rᵀ − I|`` (element-wise) and ``|det R − 1|``."""
    gram = np.einsum("nij,nkj->nik", R, R) - np.eye(3)
    return np.max(np.abs(gram), axis=(1, 2)), np.abs(np.linalg.det(R) - 1.0)


def sample_stations(guideway: Guideway, step_m: float = tol.VALIDATION_STEP_M) -> Array:
    """Every ``step_m`` from 0 to the end (inclusive when open), plus every joint."""
    L = guideway.length_m
    s = np.arange(0.0, L, step_m)
    extra = [guideway.joints_s_m] if guideway.closed else [guideway.joints_s_m, [L]]
    return distinct_sorted(np.concatenate([s, *extra]))


def _worst(values: Array, s: Array) -> tuple[float, float | None]:
    i = int(np.argmax(values))
    at = float(s[i])
    return float(values[i]), (at if math.isfinite(at) else None)


def _limit_check(name: str, values: Array, s: Array, limit: float) -> Check:
    v, at = _worst(values, s)
    return Check(name, bool(v <= limit), v, limit, at)


def _runs(mask: NDArray[np.bool_], s: Array) -> list[tuple[float, float]]:
    """Contiguous runs of ``mask`` as ``(first, last)`` stations."""
    if not mask.any():
        return []
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(s[a]), float(s[b])) for a, b in zip(starts, ends, strict=True)]


def frenet_analysis(
    guideway: Guideway, s: Array
) -> tuple[FrameErrors, list[tuple[float, float]], list[float]]:
    """Frenet frame errors where defined, its undefined stretches and its flips."""
    fr = guideway.evaluate(s, frame="frenet")
    defined = fr.curvature_1pm >= tol.FRENET_MIN_CURVATURE_1PM
    ortho, det = frame_errors(fr.R[defined]) if defined.any() else (np.zeros(1), np.zeros(1))
    errors = FrameErrors(float(np.max(ortho, initial=0.0)), float(np.max(det, initial=0.0)))
    undefined = _runs(~defined, s)
    idx = np.flatnonzero(defined)
    normals = fr.R[idx, 1]
    dots = np.einsum("ni,ni->n", normals[:-1], normals[1:])
    flips = [float(0.5 * (s[idx[j]] + s[idx[j + 1]])) for j in np.flatnonzero(dots < 0)]
    return errors, undefined, flips


def validate(
    guideway: Guideway, criteria: Criteria | None = None, step_m: float = tol.VALIDATION_STEP_M
) -> Report:
    """Run every check of docs/geometry.md ("Validation") on ``guideway``.

    ``step_m`` is the sampling step between joints (0.25 m; the editor may use a coarser
    one while a point is being dragged).
    """
    crit = criteria or guideway.criteria or Criteria()
    assert isinstance(crit, Criteria)
    s = sample_stations(guideway, step_m)
    frames = guideway.evaluate(s)
    joints = guideway.joints_s_m
    left, right = guideway.evaluate(joints, side="left"), guideway.evaluate(joints, side="right")
    ortho, det = frame_errors(np.concatenate([frames.R, left.R, right.R]))
    s_all = np.concatenate([s, joints, joints])
    frenet_err, undefined, flips = frenet_analysis(guideway, s)
    checks: list[Check] = []
    own_frenet = guideway.frame == "frenet"
    both_ortho = np.concatenate([ortho, [frenet_err.max_orthonormality_error]])
    both_det = np.concatenate([det, [frenet_err.max_det_error]])
    s_both = np.concatenate([s_all, [math.nan]])
    checks.append(_limit_check("orthonormality", both_ortho, s_both, tol.ORTHONORMALITY_LIMIT))
    checks.append(_limit_check("determinant", both_det, s_both, tol.DETERMINANT_LIMIT))
    checks += _joint_checks(guideway, joints, left, right)
    if guideway.closed:
        checks.append(_closure_check(guideway))
    if own_frenet:
        ok = not undefined and not flips
        msg = "" if ok else _frenet_message(undefined, flips)
        at = undefined[0][0] if undefined else (flips[0] if flips else None)
        checks.append(Check("frenet_frame", ok, float(len(undefined) + len(flips)), 0.0, at, msg))
    checks += design_checks(frames, crit)
    checks += roll_checks(guideway, frames, crit)
    frame_summary = FrameErrors(float(np.max(ortho)), float(np.max(det)))
    return Report(
        guideway.name, guideway.length_m, checks, frame_summary, frenet_err, undefined, flips
    )


def _frenet_message(undefined: list[tuple[float, float]], flips: list[float]) -> str:
    parts = []
    if undefined:
        shown = ", ".join(f"s {a:.6g}–{b:.6g} m" for a, b in undefined[:3])
        more = f" and {len(undefined) - 3} more" if len(undefined) > 3 else ""
        parts.append(f"undefined (zero curvature) on {len(undefined)} stretch(es): {shown}{more}")
    if flips:
        shown = ", ".join(f"{x:.6g} m" for x in flips[:3])
        parts.append(f"flips at {len(flips)} inflection(s): s = {shown}")
    return (
        'frame = "frenet" cannot ride this guideway: '
        + "; ".join(parts)
        + ' (use frame = "vertical")'
    )


def _joint_checks(guideway: Guideway, joints: Array, left: Frames, right: Frames) -> list[Check]:
    if joints.size == 0:
        return [
            Check("position_continuity", True, 0.0, tol.POSITION_CONTINUITY_M, None),
            Check("tangent_continuity", True, 0.0, tol.TANGENT_CONTINUITY_RAD, None),
            Check("curvature_continuity", True, 0.0, tol.CURVATURE_CONTINUITY_1PM, None),
        ]
    dpos = np.linalg.norm(left.position_m - right.position_m, axis=1)
    dtan = _angle_between(left.R[:, 0], right.R[:, 0])
    dk = np.linalg.norm(left.k_1pm - right.k_1pm, axis=1)
    out = [
        _limit_check("position_continuity", dpos, joints, tol.POSITION_CONTINUITY_M),
        _limit_check("tangent_continuity", dtan, joints, tol.TANGENT_CONTINUITY_RAD),
        _limit_check("curvature_continuity", dk, joints, tol.CURVATURE_CONTINUITY_1PM),
    ]
    bad = int(np.sum(dk > tol.CURVATURE_CONTINUITY_1PM))
    if bad:
        c = out[2]
        out[2] = Check(
            c.name,
            c.passed,
            c.value,
            c.limit,
            c.at_s_m,
            f"curvature jumps at {bad} joint(s): lateral or vertical jerk is unbounded there",
        )
    return out


def _angle_between(a: Array, b: Array) -> Array:
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.arctan2(cross, np.einsum("ni,ni->n", a, b))


def _closure_check(guideway: Guideway) -> Check:
    L = guideway.length_m
    end = guideway.evaluate(np.array([L]), side="left")
    start = guideway.evaluate(np.array([0.0]), side="right")
    gap = float(np.linalg.norm(end.position_m - start.position_m))
    turn = float(_angle_between(end.R[:, 0], start.R[:, 0])[0])
    ok = gap <= tol.POSITION_CONTINUITY_M and turn <= tol.TANGENT_CONTINUITY_RAD
    msg = f"position gap {gap:.3g} m, tangent {turn:.3g} rad"
    return Check("closure", ok, gap, tol.POSITION_CONTINUITY_M, L, msg)


DESIGN_CHECKS = ("tilt", "lateral_accel", "lateral_jerk", "roll_rate", "grade", "vertical_accel")
ROLL_CHECKS = ("roll_accel", "roll_rate_jump")


def _skipped(names: tuple[str, ...]) -> list[Check]:
    """Checks that need a design speed, skipped for want of one."""
    msg = "no design_speed_mps in [criteria]"
    return [Check(name, True, None, None, None, msg, skipped=True) for name in names]


def roll_checks(guideway: Guideway, frames: Frames, crit: Criteria) -> list[Check]:
    """A tilting cabin's roll acceleration at design speed (docs/geometry.md, "Design limits").

    ``roll_accel`` is ``v² d²q_ref/ds²`` between the samples inside pieces; where the
    curvature rate jumps (a clothoid's ends) the roll rate itself jumps, an unbounded roll
    acceleration that ``roll_rate_jump`` reports (Bloss, cosine, sine and Helmert
    transitions make it zero).
    """
    v = crit.design_speed_mps
    if v is None:
        return _skipped(ROLL_CHECKS)
    g = crit.gravity_mps2
    s = frames.s_m
    rate = tilt_setpoint_rate(frames, v, g)
    breaks = np.asarray(guideway.layout.smoothness_breaks_s_m(), dtype=float)
    # an interval [a, b] touching a break may mix the two sides of a jump (a sample on a
    # joint can round into either piece): leave it out
    straddles = np.searchsorted(breaks, s[1:], "right") > np.searchsorted(breaks, s[:-1], "left")
    ds = np.diff(s)
    inside = ~straddles & (ds > 0)
    accel = np.zeros(max(len(s) - 1, 1))
    accel[: len(ds)][inside] = np.abs(np.diff(rate))[inside] / ds[inside]
    accel = np.degrees(v * v * accel)
    mid = 0.5 * (s[:-1] + s[1:]) if len(s) > 1 else s
    checks = [_limit_check("roll_accel", accel, mid, crit.max_roll_accel_degps2)]
    if breaks.size:
        left = guideway.evaluate(breaks, side="left")
        right = guideway.evaluate(breaks, side="right")
        jumps = np.degrees(
            v * np.abs(tilt_setpoint_rate(right, v, g) - tilt_setpoint_rate(left, v, g))
        )
    else:
        jumps = np.zeros(1)
        breaks = np.array([math.nan])
    worst, at = _worst(jumps, breaks)
    count = int(np.sum(jumps > 1e-6))
    msg = (
        f"the roll rate jumps at {count} joint(s): roll acceleration is unbounded there "
        "(a clothoid's ends; Bloss, cosine, sine or Helmert transitions avoid it)"
        if count
        else ""
    )
    checks.append(Check("roll_rate_jump", True, worst, None, at, msg))
    return checks


def design_checks(frames: Frames, crit: Criteria) -> list[Check]:
    """The ``[criteria]`` limits at the design speed (docs/geometry.md, "Design limits")."""
    v = crit.design_speed_mps
    if v is None:
        return _skipped(DESIGN_CHECKS)
    g = crit.gravity_mps2
    s = frames.s_m
    q_ref = tilt_setpoint(frames, v, g)
    q_max = math.radians(crit.max_tilt_deg)
    q = np.clip(q_ref, -q_max, q_max)
    f_y, f_z = specific_force_components(frames, v, g)
    lateral = np.abs(f_y * np.cos(q) + f_z * np.sin(q))
    roll_rate = np.degrees(np.abs(v * tilt_setpoint_rate(frames, v, g)))
    tilt = _limit_check("tilt", np.degrees(np.abs(q_ref)), s, crit.max_tilt_deg)
    return [
        tilt,
        _limit_check("lateral_accel", lateral, s, crit.max_lateral_accel_mps2),
        _limit_check(
            "lateral_jerk", v**3 * np.abs(frames.dk_ds_1pm2[:, 2]), s, crit.max_lateral_jerk_mps3
        ),
        _limit_check("roll_rate", roll_rate, s, crit.max_roll_rate_degps),
        _limit_check("grade", np.abs(frames.grade), s, crit.max_grade),
        _limit_check(
            "vertical_accel", v**2 * np.abs(frames.k_1pm[:, 1]), s, crit.max_vertical_accel_mps2
        ),
    ]
