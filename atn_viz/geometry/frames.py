"""The moving frame ``R(s)`` and its arc-length derivatives, from heading, pitch and roll.

Rows of ``R`` are the guideway axes ``Sx, Sy, Sz`` in world coordinates (docs/model.md): yaw
``θ`` about +z, pitch ``β`` up the grade, roll ``ρ`` about the tangent (bank, or the
Frenet normal's angle). ``dR/ds`` and ``d²R/ds²`` follow from the Darboux vector ``k``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.geometry.jets import Jet

Array = NDArray[np.float64]
#: a 3-vector as a tuple of numbers or of arrays, and three of them (the rows of R)
Vec = tuple[Any, Any, Any]
Rows = tuple[Vec, Vec, Vec]


@dataclass(frozen=True)
class Frames:
    """The guideway at stations ``s``.

    Attributes
    ----------
    s_m : ndarray, shape (n,)
    position_m : ndarray, shape (n, 3)
        Centreline points in world coordinates.
    R : ndarray, shape (n, 3, 3)
        Rows ``Sx, Sy, Sz`` in world coordinates.
    dR_ds, d2R_ds2 : ndarray, shape (n, 3, 3)
        First and second arc-length derivatives of ``R`` (1/m, 1/m²).
    k_1pm : ndarray, shape (n, 3)
        Darboux vector in S components ``(k_x, k_y, k_z)``.
    dk_ds_1pm2 : ndarray, shape (n, 3)
        Its arc-length derivative, in S components.
    curvature_1pm : ndarray, shape (n,)
        ``sqrt(k_y² + k_z²)``.
    grade : ndarray, shape (n,)
        Rise over horizontal run.
    """

    s_m: Array
    position_m: Array
    R: Array
    dR_ds: Array
    d2R_ds2: Array
    k_1pm: Array
    dk_ds_1pm2: Array
    curvature_1pm: Array
    grade: Array

    def __len__(self) -> int:
        return len(self.s_m)

    def __getitem__(self, index: int | slice | NDArray[np.intp]) -> Frames:
        return Frames(*(getattr(self, f)[index] for f in self.__dataclass_fields__))

    @classmethod
    def empty(cls, n: int) -> Frames:
        """Frames at ``n`` stations, their arrays allocated, not filled."""
        return cls(
            np.empty(n),
            np.empty((n, 3)),
            np.empty((n, 3, 3)),
            np.empty((n, 3, 3)),
            np.empty((n, 3, 3)),
            np.empty((n, 3)),
            np.empty((n, 3)),
            np.empty(n),
            np.empty(n),
        )


def frame_kernel(
    th1: Any,
    th2: Any,
    st: Any,
    ct: Any,
    sb: Any,
    cb: Any,
    be1: Any,
    be2: Any,
    sr: Any,
    cr: Any,
    ro1: Any,
    ro2: Any,
) -> tuple[Rows, Vec, Vec]:
    """Rows ``Sx, Sy, Sz``, ``k`` and ``dk/ds`` (S components) from yaw, pitch and roll.

    Plain arithmetic on numbers or arrays alike, in tuples, so the vectorized evaluation,
    the simulator's single-station path and its compiled form (:mod:`atn_viz.sim.compiled`)
    share one formula. Each angle enters as its sine and cosine with its first two
    derivatives: yaw ``θ``, pitch ``β``, roll ``ρ``.
    """
    # unrolled vertical frame: Sy0 = (−sθ, cθ, 0), Sz0 = (−sβ cθ, −sβ sθ, cβ);
    # Sy = cρ Sy0 + sρ Sz0, Sz = −sρ Sy0 + cρ Sz0
    sbct, sbst = sb * ct, sb * st
    rows = (
        (cb * ct, cb * st, sb),
        (-cr * st - sr * sbct, cr * ct - sr * sbst, sr * cb),
        (sr * st - cr * sbct, -sr * ct - cr * sbst, cr * cb),
    )
    # its angular velocity per metre: ω = θ' ẑ − β' Sy0 with ẑ = sβ Sx + cβ Sz0
    k0x, k0y, k0z = th1 * sb, -be1, th1 * cb
    dk0x = th2 * sb + th1 * cb * be1
    dk0y = -be2
    dk0z = th2 * cb - th1 * sb * be1
    ky = cr * k0y + sr * k0z
    kz = -sr * k0y + cr * k0z
    k = (k0x + ro1, ky, kz)
    dk = (dk0x + ro2, cr * dk0y + sr * dk0z + ro1 * kz, -sr * dk0y + cr * dk0z - ro1 * ky)
    return rows, k, dk


def dot(a: Vec, b: Vec) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def world_vector(c: Vec, rows: Rows) -> Vec:
    """A vector given in S components, in world coordinates: ``Σ c_i S_i``."""
    Sx, Sy, Sz = rows
    return (
        c[0] * Sx[0] + c[1] * Sy[0] + c[2] * Sz[0],
        c[0] * Sx[1] + c[1] * Sy[1] + c[2] * Sz[1],
        c[0] * Sx[2] + c[1] * Sy[2] + c[2] * Sz[2],
    )


def frame_rates(rows: Rows, k: Vec, dk: Vec) -> tuple[Rows, Rows]:
    """``dS_i/ds = k × S_i`` and ``d²S_i/ds² = dk/ds × S_i + k × dS_i/ds`` (docs/model.md)."""
    kN, dkN = world_vector(k, rows), world_vector(dk, rows)
    d1 = (cross(kN, rows[0]), cross(kN, rows[1]), cross(kN, rows[2]))

    def second(i: int) -> Vec:
        a, b = cross(dkN, rows[i]), cross(kN, d1[i])
        return (a[0] + b[0], a[1] + b[1], a[2] + b[2])

    return d1, (second(0), second(1), second(2))


def _assemble(rows: Rows, out: Array | None = None) -> Array:
    """Stack component rows into ``(n, 3, 3)``, into ``out`` when given."""
    if out is None:
        out = np.empty((np.shape(rows[0][0])[0], 3, 3))
    for i, row in enumerate(rows):
        for j, c in enumerate(row):
            out[:, i, j] = c
    return out


def frames_series(
    th: Any,
    th1: Any,
    th2: Any,
    be: Any,
    be1: Any,
    be2: Any,
    ro: Any,
    ro1: Any,
    ro2: Any,
    R: Any,
    dR: Any,
    d2R: Any,
    k: Any,
    dk: Any,
    curvature: Any,
) -> None:
    """:func:`frame_kernel` and :func:`frame_rates` station by station, from yaw, pitch and
    roll and their first two derivatives (shape (n,)), into the rows of ``R, dR, d2R``
    (n, 3, 3), ``k, dk`` (n, 3) and ``curvature`` (n,): compiled by
    :func:`_compiled_series`, the same operations in the same order as the whole-array
    pass (the sines and cosines from the same C library as numpy's), so the same numbers
    to the last bit, without its temporaries."""
    for i in range(th.size):
        st, ct = math.sin(th[i]), math.cos(th[i])
        sb, cb = math.sin(be[i]), math.cos(be[i])
        sr, cr = math.sin(ro[i]), math.cos(ro[i])
        rows, kl, dkl = frame_kernel(
            th1[i], th2[i], st, ct, sb, cb, be1[i], be2[i], sr, cr, ro1[i], ro2[i]
        )
        d1, d2 = frame_rates(rows, kl, dkl)
        for a in range(3):
            k[i, a] = kl[a]
            dk[i, a] = dkl[a]
            for b in range(3):
                R[i, a, b] = rows[a][b]
                dR[i, a, b] = d1[a][b]
                d2R[i, a, b] = d2[a][b]
        curvature[i] = math.hypot(kl[1], kl[2])


@functools.cache
def _compiled_series() -> Any:
    """:func:`frames_series` compiled with the functions it calls (numba, imported here:
    only long evaluations ask for it, so short commands start without it)."""
    from atn_viz.jit import compile_shared

    for f in (dot, cross, world_vector, frame_kernel, frame_rates):
        compile_shared(f)
    return compile_shared(frames_series, nogil=True)


def frames_from_angles(
    s_m: Array,
    position_m: Array,
    theta: Jet,
    beta: Jet,
    roll: Jet,
    grade: Array,
    out: Frames | None = None,
    compiled: bool = False,
) -> Frames:
    """Assemble :class:`Frames` from s-jets of yaw, pitch and roll (into ``out`` if given).

    ``compiled``: station by station in compiled code (:func:`frames_series`: the same
    numbers, without the whole-array passes' temporaries; numba is loaded for it).
    """
    th, be, ro = theta.d[0], beta.d[0], roll.d[0]
    if compiled:
        n = np.shape(s_m)[0]
        if out is None:
            out = Frames.empty(n)
        inputs = (*theta.d[:3], *beta.d[:3], *roll.d[:3])
        _compiled_series()(
            *(np.ascontiguousarray(np.broadcast_to(x, (n,)), dtype=float) for x in inputs),
            out.R,
            out.dR_ds,
            out.d2R_ds2,
            out.k_1pm,
            out.dk_ds_1pm2,
            out.curvature_1pm,
        )
        out.s_m[...] = s_m
        out.position_m[...] = position_m
        out.grade[...] = grade
        return out
    rows, kl, dkl = frame_kernel(
        theta.d[1],
        theta.d[2],
        np.sin(th),
        np.cos(th),
        np.sin(be),
        np.cos(be),
        beta.d[1],
        beta.d[2],
        np.sin(ro),
        np.cos(ro),
        roll.d[1],
        roll.d[2],
    )
    d1, d2 = frame_rates(rows, kl, dkl)
    k, dk = np.stack(kl, axis=-1), np.stack(dkl, axis=-1)
    curvature = np.hypot(k[:, 1], k[:, 2])
    if out is None:
        return Frames(
            s_m, position_m, _assemble(rows), _assemble(d1), _assemble(d2), k, dk, curvature, grade
        )
    _assemble(rows, out.R)
    _assemble(d1, out.dR_ds)
    _assemble(d2, out.d2R_ds2)
    for name, value in (
        ("s_m", s_m),
        ("position_m", position_m),
        ("k_1pm", k),
        ("dk_ds_1pm2", dk),
        ("curvature_1pm", curvature),
        ("grade", grade),
    ):
        getattr(out, name)[...] = value
    return out


def quaternions_xyzw(R: Array) -> Array:
    """Unit quaternions ``(x, y, z, w)`` of the rotations that map the guideway axes to the
    world, for frames ``R`` of shape ``(n, 3, 3)`` (rows ``Sx, Sy, Sz``: the rotation
    matrix is ``Rᵀ``), by Shepperd's method (the largest of ``w, x, y, z`` first, so no
    division loses digits); ``w ≥ 0``."""
    M = np.transpose(np.asarray(R, dtype=float).reshape(-1, 3, 3), (0, 2, 1))
    m00, m11, m22 = M[:, 0, 0], M[:, 1, 1], M[:, 2, 2]
    m01, m02, m10, m12, m20, m21 = (
        M[:, 0, 1],
        M[:, 0, 2],
        M[:, 1, 0],
        M[:, 1, 2],
        M[:, 2, 0],
        M[:, 2, 1],
    )
    pick = np.argmax(np.stack([m00 + m11 + m22, m00, m11, m22]), axis=0)
    big = 0.5 * np.sqrt(
        np.maximum(
            1.0
            + np.choose(pick, [m00 + m11 + m22, m00 - m11 - m22, m11 - m00 - m22, m22 - m00 - m11]),
            0.0,
        )
    )
    f = 0.25 / big
    q = np.empty((M.shape[0], 4))
    w = pick == 0
    q[w] = np.stack(
        [(m21 - m12)[w] * f[w], (m02 - m20)[w] * f[w], (m10 - m01)[w] * f[w], big[w]], axis=1
    )
    x = pick == 1
    q[x] = np.stack(
        [big[x], (m01 + m10)[x] * f[x], (m02 + m20)[x] * f[x], (m21 - m12)[x] * f[x]], axis=1
    )
    y = pick == 2
    q[y] = np.stack(
        [(m01 + m10)[y] * f[y], big[y], (m12 + m21)[y] * f[y], (m02 - m20)[y] * f[y]], axis=1
    )
    z = pick == 3
    q[z] = np.stack(
        [(m02 + m20)[z] * f[z], (m12 + m21)[z] * f[z], big[z], (m10 - m01)[z] * f[z]], axis=1
    )
    q *= np.where(q[:, 3:4] < 0.0, -1.0, 1.0)
    return q
