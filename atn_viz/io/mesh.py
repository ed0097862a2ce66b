"""The guideway beam as a triangle mesh: a box or I-beam section swept along the frame.

Built with trimesh; written as GLB, STL or OBJ by the file's extension.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Guideway
from atn_viz.io.stations import station_grid

if TYPE_CHECKING:
    import trimesh

Array = NDArray[np.float64]

MESH_FORMATS = (".glb", ".stl", ".obj")


@dataclass(frozen=True)
class BeamSection:
    """Beam cross-section in the guideway frame (``y`` left, ``z`` up), metres.

    The bogie runs on the centreline; the section sits ``offset_m`` above it.
    """

    kind: str = "box"  # or "i_beam"
    width_m: float = 0.8
    depth_m: float = 1.0
    offset_m: float = 0.15
    flange_m: float = 0.12
    web_m: float = 0.16

    def __post_init__(self) -> None:
        if self.kind not in ("box", "i_beam"):
            raise InputError(f'expected "box" or "i_beam", got "{self.kind}"', key="kind")
        for name in ("width_m", "depth_m", "flange_m", "web_m"):
            if not getattr(self, name) > 0:
                raise InputError("must be > 0", key=name)

    def outline(self) -> tuple[Array, Array]:
        """Counter-clockwise outline ``(m, 2)`` in ``(y, z)`` and cap triangles ``(t, 3)``."""
        w, d, z0 = 0.5 * self.width_m, self.depth_m, self.offset_m
        if self.kind == "box":
            pts = np.array([[-w, z0], [w, z0], [w, z0 + d], [-w, z0 + d]])
            return pts, np.array([[0, 1, 2], [0, 2, 3]])
        f, t = self.flange_m, 0.5 * self.web_m
        pts = np.array(
            [
                [-w, z0],
                [w, z0],
                [w, z0 + f],
                [t, z0 + f],
                [t, z0 + d - f],
                [w, z0 + d - f],
                [w, z0 + d],
                [-w, z0 + d],
                [-w, z0 + d - f],
                [-t, z0 + d - f],
                [-t, z0 + f],
                [-w, z0 + f],
            ]
        )
        # flanges include the web's corners on their inner edges, so the caps share edges
        caps = np.array(
            [
                [0, 1, 2],
                [0, 2, 3],
                [0, 3, 10],
                [0, 10, 11],
                [10, 3, 4],
                [10, 4, 9],
                [6, 7, 8],
                [6, 8, 9],
                [6, 9, 4],
                [6, 4, 5],
            ]
        )
        return pts, caps


def beam_mesh(
    guideway: Guideway, section: BeamSection | None = None, step_m: float = 1.0
) -> trimesh.Trimesh:
    """Sweep ``section`` along the guideway; closed guideways give a closed tube."""
    import trimesh

    vertices, faces = beam_arrays(guideway, section, step_m)
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def beam_arrays(
    guideway: Guideway, section: BeamSection | None = None, step_m: float = 1.0
) -> tuple[Array, NDArray[np.int64]]:
    """:func:`beam_mesh`'s vertices ``(n, 3)`` and triangles ``(m, 3)``, as plain arrays
    (what a recording needs, without importing trimesh)."""
    section = section or BeamSection()
    outline, caps = section.outline()
    s = station_grid(guideway, step_m)
    if guideway.closed:
        s = s[s < guideway.length_m - 1e-9]
    fr = guideway.evaluate(s)
    vertices = beam_rings(fr.position_m, fr.R[:, 1], fr.R[:, 2], outline)
    return vertices, beam_faces(len(s), outline, caps, guideway.closed)


def beam_rings(position_m: Array, Sy: Array, Sz: Array, outline: Array) -> Array:
    """The section's outline ``(m, 2)`` in ``(y, z)`` placed at each station: vertices
    ``(n m, 3)``, station by station (``Sy``, ``Sz``: the frame's axes, shape (n, 3))."""
    rings = (
        position_m[:, None, :]
        + outline[None, :, 0, None] * Sy[:, None, :]
        + outline[None, :, 1, None] * Sz[:, None, :]
    )
    return rings.reshape(-1, 3)


def beam_faces(n: int, outline: Array, caps: Array, closed: bool) -> NDArray[np.int64]:
    """Triangles joining ``n`` rings of :func:`beam_rings` (the last to the first when
    ``closed``, else capped at both ends)."""
    m = len(outline)
    last = n if closed else n - 1
    i = np.arange(last)[:, None]
    j = np.arange(m)[None, :]
    a, b = i * m, ((i + 1) % n) * m
    j2 = (j + 1) % m
    quads = np.stack([a + j, a + j2, b + j2, a + j, b + j2, b + j], axis=-1).reshape(-1, 3)
    parts = [quads]
    if not closed:
        parts.append(caps[:, [0, 2, 1]])  # start cap faces backwards
        parts.append(caps + (n - 1) * m)
    return np.concatenate(parts)


def vertex_normals(vertices: Array, faces: NDArray[np.int64]) -> Array:
    """Unit normals at the vertices: the faces' normals around each, weighted by area."""
    tri = vertices[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # |n| = 2 × area
    n = vertices.shape[0]
    corners = faces.ravel()  # each face's normal to its three corners, summed per vertex
    out = np.stack(
        [np.bincount(corners, np.repeat(face_n[:, d], 3), minlength=n) for d in range(3)], axis=1
    )
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return np.divide(out, norm, out=np.zeros_like(out), where=norm > 0)


def box_arrays(
    size: tuple[float, float, float], centre: tuple[float, float, float]
) -> tuple[Array, NDArray[np.int64]]:
    """An axis-aligned box's 8 corners and 12 outward triangles."""
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    vertices = corners * np.asarray(size) + np.asarray(centre)
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # x = −, +
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # y = −, +
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # z = −, +
        ]
    )  # fmt: skip
    return vertices, faces


def check_mesh_path(path: Path) -> None:
    """Refuse a file name whose extension is not a mesh format we write."""
    ext = path.suffix.lower()
    if ext not in MESH_FORMATS:
        raise InputError(
            f"mesh format must be one of {', '.join(MESH_FORMATS)}, got {ext or 'none'}",
            str(path),
            "--mesh",
        )


def export_mesh(
    guideway: Guideway, path: Path, section: BeamSection | None = None, step_m: float = 1.0
) -> int:
    """Write the beam mesh (format by extension); returns the number of faces."""
    check_mesh_path(path)
    mesh = beam_mesh(guideway, section, step_m)
    mesh.export(str(path))
    return len(mesh.faces)
