"""The site's pieces for the editor's scene, as arrays (no viser): the terrain as a surface,
the zones as outlines on the ground, the columns from the ground to the beam, and the
profile's lines (docs/site.md, "The editor")."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atn_viz.geometry.guideway import Guideway
from atn_viz.site.checks import SiteReport
from atn_viz.site.model import Site

Array = NDArray[np.float64]

#: outline colour of each zone kind (RGB)
ZONE_RGB = {
    "road": (90, 90, 90),
    "rail": (140, 86, 75),
    "water": (31, 119, 180),
    "building": (214, 39, 40),
    "keep_out": (148, 103, 189),
}
#: outlines float this far above the terrain so the surface does not hide them
LIFT_M = 0.3


@dataclass(frozen=True)
class Surface:
    """A triangle mesh: ``vertices`` (n, 3) float32, ``faces`` (m, 3) uint32."""

    vertices: NDArray[np.float32]
    faces: NDArray[np.uint32]


def terrain_surface(site: Site, xy_min: Array, xy_max: Array, n: int = 160) -> Surface:
    """The terrain over the box ``xy_min``–``xy_max`` on an ``n`` × ``n`` grid; cells with
    a corner off the terrain are left out."""
    x = np.linspace(xy_min[0], xy_max[0], n)
    y = np.linspace(xy_min[1], xy_max[1], n)
    gx, gy = np.meshgrid(x, y)
    gz = site.terrain.elevation_m(gx, gy)
    vertices = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    quads = np.stack([a, a + 1, a + n, a + n + 1], axis=1)
    ok = np.isfinite(vertices[quads, 2]).all(axis=1)
    q = quads[ok]
    faces = np.concatenate([q[:, [0, 1, 3]], q[:, [0, 3, 2]]])
    vertices[~np.isfinite(vertices[:, 2]), 2] = 0.0
    return Surface(vertices.astype(np.float32), faces.astype(np.uint32))


#: the terrain's colours from low to high ground (RGB), one mesh per band
BAND_RGB = ((205, 225, 190), (175, 205, 160), (145, 185, 130), (115, 165, 105), (90, 140, 85))


def height_bands(surface: Surface) -> list[tuple[NDArray[np.uint32], tuple[int, int, int]]]:
    """The surface's faces split into equal bands of their mean height, each with its
    colour (viser's simple meshes have one colour each)."""
    if len(surface.faces) == 0:
        return []
    z = surface.vertices[surface.faces, 2].mean(axis=1)
    lo, hi = float(z.min()), float(z.max())
    n = len(BAND_RGB)
    band = np.minimum(((z - lo) / max(hi - lo, 1e-9) * n).astype(int), n - 1)
    return [(surface.faces[band == i], BAND_RGB[i]) for i in range(n) if np.any(band == i)]


def drawn_key(site: Site) -> tuple[object, ...]:
    """What the drawn terrain and zones depend on: the same objects while their files are
    unchanged (they are read once), a level terrain by its elevation."""
    from atn_viz.site.terrain import ConstantTerrain

    terrain = site.terrain
    return (
        ("level", terrain.z_m) if isinstance(terrain, ConstantTerrain) else id(terrain),
        tuple(id(z) for z in site.zones),
    )


def zone_outlines(site: Site, step_m: float = 2.0) -> tuple[Array, NDArray[np.uint8]]:
    """Every zone's rings as line segments draped on the terrain (shape (k, 2, 3)) and their
    colours (shape (k, 2, 3)); a building's ring stands at its height."""
    segments, colours = [], []
    for zone in site.zones:
        geoms = getattr(zone.polygon, "geoms", [zone.polygon])
        for poly in geoms:
            for ring in (poly.exterior, *poly.interiors):
                xy = np.asarray(ring.coords)[:, :2]
                pieces = [xy[:1]]
                for p, q in itertools.pairwise(xy):
                    k = max(1, int(np.ceil(np.hypot(*(q - p)) / step_m)))
                    t = np.linspace(0.0, 1.0, k + 1)[1:, None]
                    pieces.append(p + t * (q - p))
                pts = np.concatenate(pieces)
                z = site.terrain.elevation_m(pts[:, 0], pts[:, 1])
                z = np.where(np.isfinite(z), z, np.nanmin(z) if np.isfinite(z).any() else 0.0)
                z = z + (zone.height_m if zone.kind == "building" else 0.0) + LIFT_M
                p3 = np.column_stack([pts, z])
                segments.append(np.stack([p3[:-1], p3[1:]], axis=1))
                colours.append(
                    np.broadcast_to(np.array(ZONE_RGB[zone.kind], np.uint8), (len(p3) - 1, 2, 3))
                )
    if not segments:
        return np.zeros((0, 2, 3)), np.zeros((0, 2, 3), np.uint8)
    return np.concatenate(segments), np.concatenate(colours)


def column_segments(report: SiteReport) -> Array:
    """Each column from its ground to the beam's underside, shape (k, 2, 3)."""
    return np.array(
        [[(c.x_m, c.y_m, c.ground_m), (c.x_m, c.y_m, c.underside_m)] for c in report.columns]
    ).reshape(-1, 2, 3)


def profile_lines(
    guideway: Guideway, site: Site, report: SiteReport, s_m: Array
) -> dict[str, Array]:
    """At stations ``s_m``: the beam's underside, the envelope's lowest point and the
    ground under the beam (m), for the editor's profile plot."""
    s = report.envelope.s_m
    z = guideway.evaluate(s_m).position_m[:, 2]
    return {
        "underside_m": z - site.columns.beam_depth_m,
        "envelope_m": np.interp(s_m, s, report.envelope.lowest_z_m),
        "ground_m": np.interp(s_m, s, report.ground_m),
    }


def failing_segments(guideway: Guideway, site: Site, report: SiteReport) -> Array:
    """Every failing stretch of the site's checks as line segments under the beam at the
    cabin envelope's lowest point (shape (k, 2, 3)): where the clearance runs out, for the
    editor to mark in red."""
    del site
    pieces = []
    env = report.envelope
    for check in report.checks:
        for a, b in check.stretches:
            s = np.linspace(a, max(b, a + 0.5), max(2, int((b - a) / 1.0) + 2))
            s = np.clip(s, 0.0, guideway.length_m)
            p = guideway.evaluate(s).position_m
            p[:, 2] = np.interp(s, env.s_m, env.lowest_z_m)
            pieces.append(np.stack([p[:-1], p[1:]], axis=1))
    return np.concatenate(pieces) if pieces else np.zeros((0, 2, 3))
