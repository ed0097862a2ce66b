"""Loop networks with sidings (and a spur), exact to the last digit: how
``guideways/network_demo.toml`` was made, and the benchmark's 20-station network
(docs/network.md). ``python -m atn_viz.network.demo DIR`` writes the demo again.

The loop is a rounded rectangle, anticlockwise, of straights joined by 90° turns (two
spirals and an arc). Each siding leaves a straight by a reverse curve of four spirals to
the outside, runs straight past its station and comes back the mirror way, so it leaves
and rejoins with the line's curvature (zero); the spur does the same on a larger scale with
sidings of its own. Links are stretches of the loop and spur guideways (they meet exactly)
and inline layouts for the sidings.
"""

from __future__ import annotations

import itertools
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from atn_viz.geometry.horizontal import HorizontalAlignment, Segment
from atn_viz.io.toml_writer import dumps


@dataclass(frozen=True)
class LoopNetwork:
    """A loop ``width_m`` × ``height_m`` (straights), sidings at these distances along the
    south and north straights, and optionally a spur on the east straight."""

    name: str = "Network demo"
    width_m: float = 700.0
    height_m: float = 1250.0
    turn_radius_m: float = 60.0
    turn_spiral_m: float = 40.0
    south: tuple[float, ...] = (60.0, 380.0)
    north: tuple[float, ...] = ()
    spur: bool = True
    spur_sidings: tuple[float, ...] = (60.0, 350.0)
    station_names: tuple[str, ...] = ("North Gate", "Library", "Hospital", "Stadium")
    berths: int = 4
    dwell_s: float = 30.0
    siding_radius_m: float = 100.0
    siding_spiral_m: float = 25.0
    platform_m: float = 60.0
    spur_radius_m: float = 60.0
    spur_spiral_m: float = 40.0
    spur_diagonal_m: float = 60.0
    spur_run_m: float = 680.0
    files: dict[str, str] = field(
        default_factory=lambda: {"loop": "network_demo_loop.toml", "spur": "network_demo_spur.toml"}
    )


def _spirals(pairs: tuple[tuple[float, float], ...], length: float) -> list[dict[str, Any]]:
    return [
        {"kind": "spiral", "length_m": length, "start_curvature_1pm": a, "end_curvature_1pm": b}
        for a, b in pairs
    ]


def _reverse(k: float, length: float, middle: float = 0.0) -> list[dict[str, Any]]:
    """Out to the right and back to the heading: two spirals each way, a straight between."""
    out = _spirals(((0.0, -k), (-k, 0.0)), length)
    if middle:
        out.append({"kind": "straight", "length_m": middle})
    return out + _spirals(((0.0, k), (k, 0.0)), length)


def _mirror(segments: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The way back, the run's mirror image across a cross-line: the segments in reverse
    order, each ridden the other way (its curvatures swapped end for end)."""
    out = []
    for s in reversed(segments):
        back = dict(s)
        if s["kind"] == "spiral":
            back["start_curvature_1pm"] = s["end_curvature_1pm"]
            back["end_curvature_1pm"] = s["start_curvature_1pm"]
        out.append(back)
    return out


def _projected_x(segments: list[dict[str, Any]]) -> float:
    h = HorizontalAlignment(
        (0.0, 0.0),
        0.0,
        [
            Segment(
                s["kind"],
                s["length_m"],
                s.get("start_curvature_1pm", 0.0),
                s.get("end_curvature_1pm", 0.0),
            )
            for s in segments
        ],
    )
    return float(h.end_state()[0])


def _heading_deg(fr: Any) -> float:
    return math.degrees(math.atan2(fr.R[0, 0, 1], fr.R[0, 0, 0]))


def build(spec: LoopNetwork) -> dict[str, str]:
    """The files of the network: ``{file name: TOML text}`` (the network file is
    ``network.toml`` under the key ``"network"``)."""
    from atn_viz.io.guideway_file import guideway_from_dict

    R, Ls = spec.turn_radius_m, spec.turn_spiral_m
    arc = (math.pi / 2 - Ls / R) * R
    turn = [
        *_spirals(((0.0, 1 / R),), Ls),
        {"kind": "arc", "length_m": arc, "radius_m": R, "turn": "left"},
        *_spirals(((1 / R, 0.0),), Ls),
    ]
    segs: list[dict[str, Any]] = []
    for side in (spec.width_m, spec.height_m, spec.width_m, spec.height_m):
        segs += [{"kind": "straight", "length_m": side}, *turn]
    loop_doc = {
        "name": f"{spec.name} loop",
        "closed": True,
        "start": {"position_m": [0.0, 0.0, 8.0], "heading_deg": 0.0},
        "segments": segs,
    }
    loop = guideway_from_dict(loop_doc)
    half = _reverse(1 / spec.siding_radius_m, spec.siding_spiral_m)
    siding = [*half, {"kind": "straight", "length_m": spec.platform_m}, *_mirror(half)]
    sx = _projected_x(siding)
    corner = 2 * Ls + arc
    starts = {
        "south": 0.0,
        "east": spec.width_m + corner,
        "north": spec.width_m + spec.height_m + 2 * corner,
    }
    guides = {"loop": loop}
    nodes: list[tuple[str, float, str, str, str | None]] = []  # (guideway, u, kind, name, branch)
    sidings: list[tuple[int, Any]] = []
    n = 0

    def add_siding(which: str, u: float) -> None:
        nonlocal n
        n += 1
        nodes.append((which, u, "diverge", f"d{n}", f"siding_{n}"))
        nodes.append((which, u + sx, "merge", f"m{n}", f"siding_{n}"))
        sidings.append((n, guides[which].evaluate(np.array([u]))))

    for straight, where in (("south", spec.south), ("north", spec.north)):
        for x in where:
            assert x + sx < spec.width_m - 20.0, "sidings must fit on the straight"
            add_siding("loop", starts[straight] + x)
    files = {
        spec.files["loop"]: "# The loop of a network made by atn_viz/network/demo.py\n"
        + dumps(loop_doc)
    }
    if spec.spur:
        half = _reverse(1 / spec.spur_radius_m, spec.spur_spiral_m, spec.spur_diagonal_m)
        spur_segs = [*half, {"kind": "straight", "length_m": spec.spur_run_m}, *_mirror(half)]
        u0 = starts["east"] + 40.0
        fr = loop.evaluate(np.array([u0]))
        spur_doc = {
            "name": f"{spec.name} spur",
            "start": {
                "position_m": [float(v) for v in fr.position_m[0]],
                "heading_deg": _heading_deg(fr),
            },
            "segments": spur_segs,
        }
        guides["spur"] = guideway_from_dict(spur_doc)
        px = _projected_x(spur_segs)
        assert u0 + px < starts["east"] + spec.height_m - 40.0, "the spur must fit"
        nodes.append(("loop", u0, "diverge", "ds", "spur_1"))
        nodes.append(("loop", u0 + px, "merge", "ms", "spur_last"))
        run0 = sum(s["length_m"] for s in half)
        for x in spec.spur_sidings:
            assert x + sx < spec.spur_run_m - 20.0, "spur sidings must fit on its run"
            add_siding("spur", run0 + x)
        files[spec.files["spur"]] = (
            "# The spur of a network made by atn_viz/network/demo.py\n" + dumps(spur_doc)
        )
    links: list[tuple[str, str, float, float]] = []
    for which, g in guides.items():
        cuts = sorted(u for w, u, *_ in nodes if w == which)
        if which == "loop":
            pairs = [(cuts[i], cuts[(i + 1) % len(cuts)]) for i in range(len(cuts))]
        else:
            pairs = [(0.0, cuts[0]), *itertools.pairwise(cuts), (cuts[-1], g.length_m)]
        links += [(f"{which}_{k + 1}", which, a, b) for k, (a, b) in enumerate(pairs)]
    spur_last = (
        next(
            (name for name, w, _, b in links if w == "spur" and b == guides["spur"].length_m), None
        )
        if spec.spur
        else None
    )

    def ending(which: str, u: float) -> str:
        return next(name for name, w, _, b in links if w == which and abs(b - u) < 1e-9)

    def starting(which: str, u: float) -> str:
        return next(name for name, w, a, _ in links if w == which and abs(a - u) < 1e-9)

    lines = [
        f"# {spec.name}: made by atn_viz/network/demo.py (docs/network.md); every position and",
        "# station is exact to the last digit, so every node joins exactly.",
        f'name = "{spec.name}"',
        "",
        "[criteria]",
        "beam_clearance_m = 2.5",
        "",
    ]
    for name, which, a, b in links:
        lines += [
            "[[link]]",
            f'name = "{name}"',
            f'guideway = "{spec.files[which]}"',
            f"from_s_m = {float(a)!r}",
            f"to_s_m = {float(b)!r}",
            "",
        ]
    for k, fr in sidings:
        pos = fr.position_m[0]
        lines += [
            "[[link]]",
            f'name = "siding_{k}"',
            "[link.layout]",
            f'name = "Siding {k}"',
            "[link.layout.start]",
            f"position_m = [{float(pos[0])!r}, {float(pos[1])!r}, {float(pos[2])!r}]",
            f"heading_deg = {_heading_deg(fr)!r}",
        ]
        for s in siding:
            lines.append("[[link.layout.segments]]")
            for key, v in s.items():
                lines.append(f'{key} = "{v}"' if isinstance(v, str) else f"{key} = {float(v)!r}")
        lines.append("")

    def q(xs: list[str]) -> str:
        return "[" + ", ".join(f'"{x}"' for x in xs) + "]"

    for which, u, kind, name, branch in nodes:
        before, after = ending(which, u), starting(which, u)
        if branch == "spur_last":
            branch = spur_last
        assert branch is not None
        ins, outs = (
            ([before], [after, branch]) if kind == "diverge" else ([before, branch], [after])
        )
        lines += [
            "[[node]]",
            f'name = "{name}"',
            f'kind = "{kind}"',
            f"in = {q(ins)}",
            f"out = {q(outs)}",
            "",
        ]
    names = list(spec.station_names) + [f"S{k}" for k in range(len(spec.station_names) + 1, n + 1)]
    for (k, _), station in zip(sidings, names, strict=False):
        lines += [
            "[[station]]",
            f'name = "{station}"',
            f'link = "siding_{k}"',
            f"position_m = {4 * spec.siding_spiral_m + spec.platform_m / 2!r}",
            f"berths = {spec.berths}",
            f"dwell_s = {spec.dwell_s!r}",
            "",
        ]
    files["network"] = "\n".join(lines)
    return files


def write(spec: LoopNetwork, folder: Path, network_file: str = "network_demo.toml") -> Path:
    """Write the network and its guideway files into ``folder``; returns the network file."""
    folder = Path(folder)
    for name, text in build(spec).items():
        (folder / (network_file if name == "network" else name)).write_text(text, encoding="utf-8")
    return folder / network_file


#: the benchmark's network: 20 stations on a 3 km by 300 m loop, no spur
TWENTY_STATIONS = LoopNetwork(
    name="Twenty stations",
    width_m=3000.0,
    height_m=300.0,
    south=tuple(60.0 + 290.0 * k for k in range(10)),
    north=tuple(60.0 + 290.0 * k for k in range(10)),
    spur=False,
    station_names=(),
    files={"loop": "twenty_stations_loop.toml"},
)


if __name__ == "__main__":  # pragma: no cover
    print(write(LoopNetwork(), Path(sys.argv[1] if len(sys.argv) > 1 else ".")))
