"""The editor's guideway scene as arrays (centreline, what it is coloured by, the beam's
rings), built block by block between the PIs so a drag recomputes only the blocks it moves.

A PI layout's block runs from one PI's vertical vertex (its curve's middle) to the next. A
block's shape depends on the PIs near it only: its two curves on their neighbours' legs,
its grades and vertical curves on the curves one further on (docs/geometry.md, "The
control-point (PI) method"). So a block whose PIs, two before and three after, are
unchanged is the same in world coordinates, and only its stations move by the change of
length upstream: its frames are reused, not evaluated again. Stations are laid from each
block's start, so a fresh build and an updated one sample the same points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.guideway import AnalyticLayout, Guideway
from atn_viz.io.mesh import BeamSection, beam_faces, beam_rings
from atn_viz.viz.scene import values_at

Array = NDArray[np.float64]

#: about this many stations along the whole guideway (at least 1 m apart) ...
SCENE_STATIONS = 4000
#: ... at a step rounded up to a multiple of this, so a drag that changes the length a
#: little keeps the step (and the blocks it does not touch)
STEP_QUANTUM_M = 0.25
#: the PIs a block between PI ``i`` and PI ``i + 1`` depends on: ``i - 2`` … ``i + 3``
#: (the curves at ``i``, ``i + 1`` on ``i - 1`` … ``i + 2``; the grades either side, and so
#: the vertical curves at ``i``, ``i + 1``, on the curves at ``i - 1`` and ``i + 2``)
BEFORE, AFTER = 2, 3
#: stations are taken this far past a joint (and every other station with them), so that
#: where a quantity jumps the scene shows the piece after it, whichever way the station's
#: last digit rounds (``s ↔ u`` agree to ~1e-12 m)
PAST_JOINT_M = 1e-9


def scene_step_m(length_m: float) -> float:
    """The station step for a guideway ``length_m`` long (see :data:`SCENE_STATIONS`)."""
    quanta = math.ceil(length_m / SCENE_STATIONS / STEP_QUANTUM_M)
    return max(1.0, quanta * STEP_QUANTUM_M)


@dataclass(frozen=True)
class _Block:
    """One block's stations (from its start, m) and what was evaluated there."""

    local_s_m: Array
    position_m: Array
    Sy: Array
    Sz: Array
    values: dict[str, Array]
    #: the default :class:`BeamSection`'s rings at the stations, shape (n m, 3)
    rings: Array


@dataclass(frozen=True)
class SceneArrays:
    """The guideway as the editor draws it.

    Attributes
    ----------
    s_m : ndarray, shape (n,)
        Stations: every ``step_m`` from each block's start, every joint, and the end.
    position_m, Sy, Sz : ndarray, shape (n, 3)
        Centreline points and the frame's lateral and vertical axes (world).
    values : dict of str to ndarray, shape (n,)
        :func:`atn_viz.viz.scene.values_at` at the stations.
    closed : bool
    reused, evaluated : int
        Blocks taken from the previous build and blocks evaluated afresh.
    rings : ndarray, shape (n m, 3), optional
        The default :class:`BeamSection`'s rings at every station (kept block by block).
    """

    s_m: Array
    position_m: Array
    Sy: Array
    Sz: Array
    values: dict[str, Array]
    closed: bool
    step_m: float
    reused: int = 0
    evaluated: int = 0
    rings: Array | None = None

    def beam(self, section: BeamSection | None = None) -> tuple[Array, NDArray[np.int64]]:
        """The beam swept through the stations (a closed guideway's end station, its start
        again, left out): vertices ``(n m, 3)`` and triangles, as
        :func:`atn_viz.io.mesh.beam_arrays` builds them (the triangles depend on the number
        of stations only: :meth:`beam_faces`)."""
        return self.beam_vertices(section), self.beam_faces(section)

    @property
    def _rings(self) -> int:
        return len(self.s_m) - 1 if self.closed else len(self.s_m)

    def beam_vertices(self, section: BeamSection | None = None) -> Array:
        outline, _ = (section or BeamSection()).outline()
        n = self._rings
        if section is None and self.rings is not None:
            return self.rings[: n * len(outline)]
        return beam_rings(self.position_m[:n], self.Sy[:n], self.Sz[:n], outline)

    def beam_faces(self, section: BeamSection | None = None) -> NDArray[np.int64]:
        outline, caps = (section or BeamSection()).outline()
        return beam_faces(self._rings, outline, caps, self.closed)


class SceneBuilder:
    """Builds :class:`SceneArrays`, keeping each block of the last build for the next."""

    def __init__(self) -> None:
        self._blocks: dict[Any, _Block] = {}

    def build(self, guideway: Guideway, criteria: Criteria) -> SceneArrays:
        """The scene of ``guideway``: unchanged blocks of the previous build are reused."""
        g = guideway
        step = scene_step_m(g.length_m)
        bounds, keys = _blocks(g, criteria, step)
        joints = np.asarray(g.joints_s_m, dtype=float)
        nb = len(keys)
        blocks: list[_Block | None] = [self._blocks.get(k) if k is not None else None for k in keys]
        # the missing blocks' stations, evaluated in one call
        todo = [i for i in range(nb) if blocks[i] is None]
        if todo:
            stations = []
            for i in todo:
                a, b = float(bounds[i]), float(bounds[i + 1])
                inner = joints[(joints > a + 1e-6) & (joints < b - 1e-6)]
                on_grid = np.concatenate([a + np.arange(0.0, b - a, step), inner])
                end = [b] if i == nb - 1 else []
                stations.append(np.concatenate([np.unique(on_grid) + PAST_JOINT_M, end]))
            fr = g.evaluate(np.concatenate(stations))
            values = values_at(fr, criteria)
            outline, _ = BeamSection().outline()
            m = len(outline)
            rings = beam_rings(fr.position_m, fr.R[:, 1], fr.R[:, 2], outline)
            at = 0
            for i, s_i in zip(todo, stations, strict=True):
                sl = slice(at, at + len(s_i))
                at += len(s_i)
                blocks[i] = _Block(
                    s_i - bounds[i],
                    fr.position_m[sl],
                    fr.R[sl, 1],
                    fr.R[sl, 2],
                    {k: v[sl] for k, v in values.items()},
                    rings[sl.start * m : sl.stop * m],
                )
        done = [b for b in blocks if b is not None]
        self._blocks = {k: b for k, b in zip(keys, done, strict=True) if k is not None}
        return SceneArrays(
            np.concatenate([bounds[i] + b.local_s_m for i, b in enumerate(done)]),
            np.concatenate([b.position_m for b in done]),
            np.concatenate([b.Sy for b in done]),
            np.concatenate([b.Sz for b in done]),
            {k: np.concatenate([b.values[k] for b in done]) for k in done[0].values},
            g.closed,
            step,
            reused=nb - len(todo),
            evaluated=len(todo),
            rings=np.concatenate([b.rings for b in done]),
        )


def _blocks(g: Guideway, criteria: Criteria, step_m: float) -> tuple[Array, list[Any]]:
    """Block boundaries (stations, shape (k + 1,)) and each block's key (``None``: not
    kept): the whole guideway one block unless it is a PI layout without bank rows (bank
    stations are horizontal distances from the start, which a drag moves)."""
    layout = g.layout
    whole = np.array([0.0, g.length_m]), [None]
    if g.kind != "pi" or not isinstance(layout, AnalyticLayout) or layout.bank.stations.size:
        return whole
    pts, n = tuple(g.points), len(g.points)
    u = np.array([v.station_m for v in layout.profile.vertices])
    if len(u) != (n + 2 if g.closed else n):  # not the PI method's polygon
        return whole
    s = layout.profile.arc.s_of_p(u)
    s[0], s[-1] = 0.0, g.length_m
    common = (g.closed, g.frame, layout.profile.kind, criteria, step_m, n)
    nb = len(u) - 1
    keys: list[Any] = []
    for k in range(nb):
        if g.closed:  # block k runs from PI k - 1 to PI k; the first and last meet at s = 0
            if 0 < k < nb - 1:
                lo, hi = k - 1 - BEFORE, k + AFTER - 1
            else:  # s = 0 is halfway along the leg from PI n - 1 to PI 0, and the start's
                # elevation is interpolated over it: the curves at PIs n - 1 and 0 place both
                # (PIs n - 2 … 1); the first block's vertical curve at PI 0 reaches PI 2 by
                # its grade on, the last's at PI n - 1 PI n - 3 by its grade in
                lo, hi = (-2, 2) if k == 0 else (-3, 1)
            window = tuple(pts[j % n] for j in range(lo, hi + 1))
        else:  # block k runs from PI k to PI k + 1
            window = pts[max(0, k - BEFORE) : min(n, k + AFTER + 1)]
        keys.append((common, k, window))
    return s, keys
