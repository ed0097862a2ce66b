"""Hostile files of every kind, generated from the documented keys (hypothesis).

Guideway, point-table, scenario and sweep documents are drawn key by key: each value is a
sensible one or a hostile one (huge, tiny, negative, NaN, infinite, of the wrong type,
unicode, a path out of the folder), lines are sometimes repeated. Every document is run
through the commands that read it, and for every one: the exit status is 0, 1, 2 or 3
only; on 2 exactly one line on stderr naming the file; no traceback (an exception would
fail the test); no output file under its final name after a refusal; under 10 s each and
under 2 GB of memory in all.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import re
import resource
import stat
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atn_viz.cli import main
from atn_viz.io.toml_writer import dumps

ROOT = Path(__file__).resolve().parent.parent
GUIDEWAYS = ROOT / "guideways"
NETWORK = GUIDEWAYS / "network_demo.toml"
SHORT_SCENARIO = Path(__file__).parent / "data" / "short_controlled.toml"
#: the issue's bounds for one hostile document, and for the whole run's memory
SECONDS_PER_DOCUMENT = 10.0
MEMORY_GROWTH_BYTES = 2 * 2**30

#: ATN_VIZ_HOSTILE_EXAMPLES=5000 hunts further, on fresh random documents each time
_HUNT = int(os.environ.get("ATN_VIZ_HOSTILE_EXAMPLES", "0"))
SETTINGS = settings(
    max_examples=_HUNT or 120,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=not _HUNT,  # in CI the same documents every run: a failure can be rerun
    database=None,
)


@pytest.fixture(scope="module", autouse=True)
def _compiled_once():
    """The compiled engines loaded (or, on a fresh machine, compiled) before any timed
    document: the simulator, the speed planner's kernel and the fleet's motion loop."""
    from atn_viz.sim.runner import warm_up_compiled

    warm_up_compiled()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        main(["plan", str(GUIDEWAYS / "s_curve.toml"), "--json"])
        main(["operate", str(NETWORK), "--vehicles", "2", "--duration-s", "120", "--json"])


HOSTILE: list[Any] = [
    1e308,
    -1e308,
    1e300,
    10**400,
    -(10**30),
    2**63,
    5e-324,
    1e-300,
    1e-200,
    -1.0,
    -1e9,
    0,
    0.0,
    math.nan,
    math.inf,
    -math.inf,
    "",
    "Zürich ☃",
    "\u202e\n\t\x1b[31m",
    True,
    False,
    [],
    [1.0, 2.0, "x"],
    [[[[1.0]]]],
    {"a": 1.0},
    "../../../../../../etc/passwd",
    "/dev/zero",
    [0.0, 10**400, 0.0],  # an integer beyond any float inside a list
    [[10**400, 1.0]],
    -(10**400),
]


def value(valid: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    """A key's value: mostly sensible, one in eight hostile."""
    return st.integers(0, 7).flatmap(lambda i: st.sampled_from(HOSTILE) if i == 0 else valid)


def number(lo: float, hi: float) -> st.SearchStrategy[Any]:
    return value(st.floats(lo, hi, allow_nan=False))


def vector(n: int, lo: float, hi: float) -> st.SearchStrategy[Any]:
    return value(st.lists(st.floats(lo, hi, allow_nan=False), min_size=n, max_size=n))


def table(keys: dict[str, st.SearchStrategy[Any]]) -> st.SearchStrategy[dict[str, Any]]:
    """Some of ``keys``, sometimes an unknown one besides."""
    return st.fixed_dictionaries({}, optional={**keys, "unknown_key": st.sampled_from(HOSTILE[:6])})


CRITERIA = table(
    {
        "design_speed_mps": number(1, 30),
        "max_lateral_accel_mps2": number(0.5, 2),
        "max_tilt_deg": number(5, 40),
        "max_lateral_jerk_mps3": number(0.2, 1),
        "max_roll_rate_degps": number(2, 10),
        "max_grade": number(0.05, 0.2),
        "max_vertical_accel_mps2": number(0.2, 1),
        "gravity_mps2": number(9, 10),
    }
)
PI = table(
    {
        "position_m": vector(3, -500, 500),
        "radius_m": number(20, 300),
        "spiral_m": number(0, 60),
        "vertical_curve_m": number(0, 60),
    }
)
SEGMENT = table(
    {
        "kind": value(st.sampled_from(["straight", "arc", "spiral"])),
        "length_m": number(1, 300),
        "radius_m": number(20, 300),
        "turn": value(st.sampled_from(["left", "right"])),
        "start_curvature_1pm": number(-0.05, 0.05),
        "end_curvature_1pm": number(-0.05, 0.05),
    }
)
ROWS = {
    "pvi": table(
        {"station_m": number(0, 400), "elevation_m": number(-20, 20), "curve_m": number(0, 60)}
    ),
    "bank": table({"station_m": number(0, 400), "bank_deg": number(-10, 10)}),
}


@st.composite
def guideway_documents(draw: st.DrawFn) -> dict[str, Any]:
    doc: dict[str, Any] = draw(
        table(
            {
                "name": value(st.text(max_size=20)),
                "closed": value(st.booleans()),
                "frame": value(st.sampled_from(["vertical", "frenet"])),
                "vertical_curve_kind": value(st.sampled_from(["smooth", "parabolic"])),
                "criteria": CRITERIA,
            }
        )
    )
    layout = draw(st.sampled_from(["pi", "segments", "points", "none"]))
    if layout == "pi":
        doc["pi"] = draw(st.lists(PI, min_size=0, max_size=6))
    elif layout == "segments":
        doc["start"] = draw(
            table(
                {
                    "position_m": vector(3, -100, 100),
                    "heading_deg": number(-180, 180),
                    "grade": number(-0.05, 0.05),
                }
            )
        )
        doc["segments"] = draw(st.lists(SEGMENT, min_size=0, max_size=5))
        if draw(st.booleans()):
            doc["pvi"] = draw(st.lists(ROWS["pvi"], max_size=4))
    elif layout == "points":
        doc["points"] = draw(
            table({"csv": value(st.just("table.csv")), "degree": value(st.sampled_from([5, 7]))})
        )
    if draw(st.booleans()):
        doc["bank"] = draw(st.lists(ROWS["bank"], max_size=3))
    return doc


@st.composite
def point_tables(draw: st.DrawFn) -> str:
    """A CSV point table: a circle's points with hostile cells, headers and rows."""
    header = draw(
        st.sampled_from(
            ["x_m,y_m,z_m", "x_m,y_m,z_m,s_m", "x_m,y_m", "x_m,x_m,z_m", "\ufeffx_m,y_m,z_m", ""]
        )
    )
    n = draw(st.integers(0, 40))
    rows = []
    for i in range(n):
        a = 2 * math.pi * i / max(n, 1)
        cells = [f"{100 * math.cos(a):.6f}", f"{100 * math.sin(a):.6f}", "5.0", f"{i * 10.0}"]
        if draw(st.integers(0, 9)) == 0:
            cells[draw(st.integers(0, 2))] = draw(
                st.sampled_from(["nan", "1e400", "", "x", "1e300", "inf", "9" * 5000])
            )
        rows.append(",".join(cells[: header.count(",") + 1]))
    return "\n".join([header, *rows]) + "\n"


def _guideway_path() -> st.SearchStrategy[Any]:
    shipped = [str(GUIDEWAYS / f) for f in ("s_curve.toml", "demo_loop.toml", "circle_100m.toml")]
    return value(st.sampled_from(shipped))


@st.composite
def scenario_documents(draw: st.DrawFn) -> dict[str, Any]:
    doc: dict[str, Any] = draw(
        table(
            {
                "name": value(st.text(max_size=20)),
                "output_rate_hz": number(5, 100),
                "vehicle": table(
                    {
                        "bogie_mass_kg": number(500, 2000),
                        "cabin_mass_kg": number(50, 400),
                        "arm_length_m": number(0.5, 1.5),
                        "davis_c0_N": number(0, 50),
                        "davis_c1_Ns_per_m": number(0, 10),
                        "davis_c2_Ns2_per_m2": number(0, 1),
                        "arm_damping_Nms": number(0, 100),
                        "gravity_mps2": number(9, 10),
                        "model": value(st.sampled_from(["general", "planar"])),
                        "arm_friction": vector(6, 0, 100),
                    }
                ),
                "initial": table(
                    {
                        "s_m": number(0, 50),
                        "s_dot_mps": number(-5, 15),
                        "q_rad": number(-0.3, 0.3),
                        "q_dot_radps": number(-1, 1),
                    }
                ),
                "open_loop": table(
                    {"propulsion_N": number(-500, 500), "tilt_torque_Nm": number(-50, 50)}
                ),
                "solver": table(
                    {
                        "method": value(st.sampled_from(["DOP853", "RK45"])),
                        "rtol": number(1e-10, 1e-6),
                        "atol": number(1e-10, 1e-6),
                    }
                ),
            }
        )
    )
    doc["guideway"] = draw(_guideway_path())
    doc["duration_s"] = draw(number(0.2, 2.0))
    if draw(st.booleans()):
        doc["controller"] = draw(
            table(
                {
                    "kind": value(st.sampled_from(["feedback_linearization", "open_loop"])),
                    "model": value(st.sampled_from(["general", "planar"])),
                    "bogie_poles": value(st.sampled_from([[-4.0, -4.0], [-2.0, -2.0]])),
                    "tilt_poles": value(st.sampled_from([[-6.0, -6.0], [-3.0, -3.0]])),
                    "feedforward": value(st.booleans()),
                    "tilt_preview_s": number(0, 1),
                    "guideway": _guideway_path(),
                    "rate_hz": number(10, 200),
                    "delay_s": number(0, 0.02),
                }
            )
        )
        if draw(st.booleans()):
            doc["sensors"] = draw(
                table(
                    {
                        "s_m": number(0, 0.01),
                        "s_dot_mps": number(0, 0.05),
                        "q_rad": number(0, 0.005),
                        "q_dot_radps": number(0, 0.05),
                        "seed": value(st.integers(0, 10)),
                        "estimator": value(st.sampled_from(["none", "kalman"])),
                        "disturbance_accel_mps2": number(0.01, 1),
                        "disturbance_tilt_accel_radps2": number(0.1, 10),
                    }
                )
            )
        if draw(st.booleans()):
            doc["actuators"] = draw(
                table(
                    {
                        "max_propulsion_N": number(100, 5000),
                        "max_tilt_torque_Nm": number(10, 500),
                        "max_propulsion_rate_Nps": number(1e3, 1e5),
                        "max_tilt_torque_rate_Nmps": number(1e2, 1e4),
                    }
                )
            )
        doc["profile"] = draw(
            table(
                {
                    "max_accel_mps2": number(0.5, 2),
                    "cruise_speed_mps": number(1, 5),
                    "distance_m": number(30, 100),
                    "dwell_s": number(0, 1),
                }
            )
        )
    if draw(st.booleans()):
        doc["wind"] = draw(
            st.lists(
                table(
                    {
                        "peak_N": number(-500, 500),
                        "start_s": number(0, 1),
                        "end_s": number(1, 2),
                        "direction": vector(3, -1, 1),
                    }
                ),
                max_size=2,
            )
        )
    return doc


#: values inside a [vary] list: sensible, beyond any float, not numbers at all
_VARY_ODD = [10**400, -(10**400), math.nan, math.inf, True, "x", [math.nan, math.nan]]


def _pole_values() -> st.SearchStrategy[Any]:
    pole = st.sampled_from([-2.0, -4.0, 0.0, [-6.0, -6.0], [0.0, 0.0]])
    return value(
        st.lists(st.one_of(pole, pole, pole, st.sampled_from(_VARY_ODD)), min_size=1, max_size=3)
    )


@st.composite
def sweep_documents(draw: st.DrawFn) -> dict[str, Any]:
    base = draw(value(st.just(str(SHORT_SCENARIO))))
    vary = draw(
        table(
            {
                "bogie_poles": _pole_values(),
                "tilt_poles": _pole_values(),
                "cabin_mass_kg": value(
                    st.one_of(
                        st.lists(st.floats(50, 400), min_size=1, max_size=2),
                        st.fixed_dictionaries(
                            {
                                "from": number(50, 100),
                                "to": number(100, 400),
                                "steps": value(st.integers(1, 2)),
                            }
                        ),
                    )
                ),
                "gust_peak_N": value(
                    st.lists(
                        st.one_of(st.floats(0, 500), st.sampled_from(_VARY_ODD)),
                        min_size=1,
                        max_size=3,
                    )
                ),
                "gust_direction": value(
                    st.sampled_from(
                        [
                            [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
                            [[0.0, 1.0, 0.0], [1.0, math.nan, 0.0]],
                            [[0.0, 10**400, 0.0]],
                        ]
                    )
                ),
            }
        )
    )
    return {"base": base, "vary": vary}


@st.composite
def capacity_sweep_documents(draw: st.DrawFn) -> dict[str, Any]:
    """A sweep whose base is a network (docs/network.md): vehicles and trip rates."""
    doc: dict[str, Any] = draw(
        table({"duration_s": number(10, 60), "seed": value(st.integers(0, 9))})
    )
    doc["base"] = draw(value(st.just(str(GUIDEWAYS / "network_demo.toml"))))
    doc["vary"] = draw(
        table(
            {
                "vehicles": value(
                    st.one_of(
                        st.lists(
                            st.one_of(st.integers(1, 4), st.sampled_from(_VARY_ODD)), max_size=2
                        ),
                        st.fixed_dictionaries(
                            {"from": number(1, 2), "to": number(2, 4), "steps": number(1, 2)}
                        ),
                    )
                ),
                "trips_per_hour": value(
                    st.lists(st.one_of(st.floats(0, 200), st.sampled_from(_VARY_ODD)), max_size=2)
                ),
            }
        )
    )
    doc.setdefault("duration_s", 30.0)
    return doc


# -- shipped files, mutated: mostly valid documents with a few hostile leaves -------------
def _shipped(folder: Path, names: list[str], fix: Any) -> list[dict[str, Any]]:
    import tomllib

    docs = []
    for name in names:
        doc = tomllib.loads((folder / name).read_text())
        fix(doc, folder)
        docs.append(doc)
    return docs


def _fix_guideway(doc: dict[str, Any], folder: Path) -> None:
    if "points" in doc:
        doc["points"]["csv"] = str(folder / doc["points"]["csv"])


def _fix_scenario(doc: dict[str, Any], folder: Path) -> None:
    doc["guideway"] = str((folder / doc["guideway"]).resolve())
    doc["duration_s"] = min(doc["duration_s"], 2.0)
    if "controller" in doc and "guideway" in doc["controller"]:
        doc["controller"]["guideway"] = str((folder / doc["controller"]["guideway"]).resolve())


def _fix_sweep(doc: dict[str, Any], folder: Path) -> None:
    doc["base"] = str(SHORT_SCENARIO)


SHIPPED_GUIDEWAYS = _shipped(
    GUIDEWAYS,
    [
        "s_curve.toml",
        "demo_loop.toml",
        "circle_100m.toml",
        "banked_hills.toml",
        "table7_circle.toml",
    ],
    _fix_guideway,
)
SHIPPED_SCENARIOS = _shipped(
    ROOT / "scenarios",
    [
        "demo_controlled.toml",
        "demo_open_loop.toml",
        "controlled_planar_4.toml",
        "general_controller_4.toml",
        "demo_sampled.toml",
    ],
    _fix_scenario,
)
SHIPPED_SWEEPS = _shipped(Path(__file__).parent / "data", ["sweep_small.toml"], _fix_sweep)


def _leaves(doc: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    if isinstance(doc, dict):
        return [p for k, v in doc.items() for p in _leaves(v, (*path, k))] or [path]
    if isinstance(doc, list) and doc and all(isinstance(x, dict) for x in doc):
        return [p for i, v in enumerate(doc) for p in _leaves(v, (*path, i))]
    return [path]


@st.composite
def mutated(draw: st.DrawFn, docs: list[dict[str, Any]]) -> dict[str, Any]:
    """A shipped document with up to three leaves made hostile, removed or doubled."""
    import copy

    doc = copy.deepcopy(draw(st.sampled_from(docs)))
    for _ in range(draw(st.integers(0, 3))):
        leaves = [p for p in _leaves(doc) if p]
        path = draw(st.sampled_from(leaves))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["hostile", "hostile", "delete", "unknown"]))
        hostile = copy.deepcopy(draw(st.sampled_from(HOSTILE)))  # never share HOSTILE's lists
        if action == "hostile":
            parent[path[-1]] = hostile
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent["extra_" + str(path[-1])] = hostile
    return doc


# -- writing and running --------------------------------------------------------------------
def _toml(doc: dict[str, Any], repeat: int | None) -> str:
    """The document as TOML (the editor's writer), one line written twice if ``repeat``."""
    lines = dumps(doc).splitlines()
    if repeat is not None and lines:  # a repeated line: a duplicate key or table
        i = repeat % len(lines)
        lines.insert(i, lines[i])
    return "\n".join(lines) + "\n"


def _run(argv: list[str], named: Path, outputs: list[Path], refs: tuple[str, ...] = ()) -> int:
    """Run one command; ``named`` is the file it was given, ``refs`` the files that one
    names (an error in a referenced file names that file instead)."""
    err = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(argv)
    elapsed = time.perf_counter() - t0
    text = err.getvalue()
    assert code in (0, 1, 2, 3), (code, text)
    assert elapsed < SECONDS_PER_DOCUMENT, (elapsed, argv)
    assert "Traceback" not in text
    if code == 2:
        lines = [line for line in text.splitlines() if line.startswith("atn-viz: error: ")]
        assert len(lines) == 1 and text.strip() == lines[0], text
        line = lines[0].removeprefix("atn-viz: error: ")
        files = (str(named), *(str(named.parent / r) for r in refs), *refs)
        named_file = [f for f in files if line.startswith(f + ": ")]
        assert named_file or line.startswith("--"), text
        if named_file:  # then the key, unless the whole file is at fault
            who = max(named_file, key=len)
            rest = line[len(who) + 2 :]
            key = re.match(r"(?:row \d+|[^\s:]+): ", rest)  # a CSV names its row
            assert key or rest.startswith(WHOLE_FILE), text
            if key and who == str(named):
                _key_is_full(key.group()[:-2], rest, named, text)
        for out in outputs:
            assert not out.exists(), (out, text)
    return code


def _key_paths(doc: Any, prefix: str = "") -> set[str]:
    """Every key path of a parsed document as messages write them (``a.b[2].c``)."""
    out: set[str] = set()
    items = (
        doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    )
    for k, v in items:
        path = f"{prefix}[{k}]" if isinstance(k, int) else f"{prefix}.{k}" if prefix else k
        out |= {path, *_key_paths(v, path)}
    return out


def _leaf(path: str) -> str:
    return re.sub(r"\[\d+\]", "", path).rsplit(".", 1)[-1]


def _key_is_full(key: str, rest: str, named: Path, text: str) -> None:
    """A key a message names, whose leaf name occurs in the file, is the full path of a
    key that is there (``criteria.max_tilt_deg``, not ``max_tilt_deg``); a missing key
    and an option (``--csv``) are not in the file."""
    import tomllib

    if key.startswith("-") or "missing" in rest:
        return
    try:
        paths = _key_paths(tomllib.loads(named.read_text(encoding="utf-8")))
    except (tomllib.TOMLDecodeError, ValueError, RecursionError, UnicodeDecodeError):
        return
    if _leaf(key) in {_leaf(p) for p in paths}:
        assert key in paths, (key, text)


def _refs(doc: Any) -> tuple[str, ...]:
    """Every string in a document (any may name a file, whose own error then names it),
    and the shipped files that the shipped references name in turn."""
    if isinstance(doc, str):
        return (doc,)
    if isinstance(doc, dict):
        doc = list(doc.values())
    if isinstance(doc, list):
        found = [r for v in doc for r in _refs(v)]
        return (*found, str(GUIDEWAYS / "demo_loop.toml"), str(GUIDEWAYS / "table7_circle.csv"))
    return ()


#: what an error about a whole file says (no key to name)
WHOLE_FILE = (
    "not valid TOML",
    "not UTF-8",
    "not a regular file",
    "file not found",
    "is a directory",
    "point table is empty",
    "not a readable CSV",
    "exactly one layout is needed",  # a file with no layout at all
)
#: now and then one line of the file is written twice (a duplicate key or table)
REPEAT = st.integers(0, 5).flatmap(lambda i: st.integers(0, 99) if i == 0 else st.none())
_PEAK = [0]


def _memory_ok() -> None:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    if not _PEAK[0]:
        _PEAK[0] = peak
    assert peak - _PEAK[0] < MEMORY_GROWTH_BYTES


@SETTINGS
@given(
    doc=st.one_of(guideway_documents(), mutated(SHIPPED_GUIDEWAYS)),
    csv_text=point_tables(),
    repeat=REPEAT,
)
def test_hostile_guideways_and_point_tables(doc, csv_text, repeat):
    _memory_ok()
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        path = folder / "guideway.toml"
        path.write_text(_toml(doc, repeat), encoding="utf-8")
        (folder / "table.csv").write_text(csv_text, encoding="utf-8")
        refs = ("table.csv", *_refs(doc))
        _run(["validate", str(path), "--json"], path, [], refs)
        out = folder / "stations.csv"
        _run(["export", str(path), "--csv", str(out)], path, [out], refs)
        _run(["plan", str(path), "--json", "--csv", str(out)], path, [out], refs)
        _run(["advise", str(path), "--json"], path, [], refs)


@SETTINGS
@given(
    doc=st.one_of(scenario_documents(), mutated(SHIPPED_SCENARIOS)),
    repeat=REPEAT,
)
def test_hostile_scenarios(doc, repeat):
    _memory_ok()
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        path = folder / "scenario.toml"
        path.write_text(_toml(doc, repeat), encoding="utf-8")
        csv_out, rrd_out = folder / "run.csv", folder / "run.rrd"
        argv = ["simulate", str(path), "--json", "--csv", str(csv_out), "--rrd", str(rrd_out)]
        _run(argv, path, [csv_out, rrd_out], _refs(doc))


@SETTINGS
@given(
    doc=st.one_of(sweep_documents(), capacity_sweep_documents(), mutated(SHIPPED_SWEEPS)),
    repeat=REPEAT,
)
def test_hostile_sweeps(doc, repeat):
    _memory_ok()
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        path = folder / "sweep.toml"
        path.write_text(_toml(doc, repeat), encoding="utf-8")
        out = folder / "rows.csv"
        _run(["sweep", str(path), "--out", str(out)], path, [out], _refs(doc))


# -- odd paths: every output option of every command, every input ---------------------------
#: every output option, as (command line with ``{T}`` for the target, the target's suffix,
#: whether it names a folder, whether a run writing through a device is cheap enough here)
OUTPUT_OPTIONS: list[tuple[str, list[str], str, bool, bool]] = [
    ("export --csv", ["export", "{G}", "--csv", "{T}"], ".csv", False, True),
    ("export --mesh", ["export", "{G}", "--mesh", "{T}"], ".glb", False, True),
    ("plan --csv", ["plan", "{G}", "--csv", "{T}"], ".csv", False, True),
    ("plan --plot", ["plan", "{G}", "--plot", "{T}"], ".png", False, False),
    ("plan --rrd", ["plan", "{G}", "--simulate", "--rrd", "{T}"], ".rrd", False, False),
    ("simulate --csv", ["simulate", "{S}", "--csv", "{T}"], ".csv", False, True),
    ("simulate --rrd", ["simulate", "{S}", "--rrd", "{T}"], ".rrd", False, False),
    ("simulate --save", ["simulate", "{S}", "--save", "{T}"], ".rrd", False, False),
    ("sweep --out", ["sweep", "{SW}", "--out", "{T}"], ".csv", False, False),
    ("sweep --rrd", ["sweep", "{SW}", "--rrd", "{T}"], ".rrd", False, False),
    ("sweep --plot", ["sweep", "{NSW}", "--plot", "{T}"], ".png", False, False),
    ("compare --out", ["compare", "{R}", "{R}", "--out", "{T}"], ".rrd", False, False),
    ("reproduce --plots", ["reproduce", "frame-validation", "--plots", "{T}"], "", True, False),
    ("reproduce --rrd-dir", ["reproduce", "frame-validation", "--rrd-dir", "{T}"], "", True, False),
    ("reproduce --save", ["reproduce", "frame-validation", "--save", "{T}"], ".rrd", False, False),
    (
        "operate --csv",
        ["operate", "{N}", "--duration-s", "60", "--csv", "{T}"],
        ".csv",
        False,
        False,
    ),
    (
        "operate --rrd",
        ["operate", "{N}", "--duration-s", "60", "--rrd", "{T}"],
        ".rrd",
        False,
        False,
    ),
    ("convert OUT", ["convert", "{G}", "{T}"], ".xml", False, True),
    ("fit OUT", ["fit", str(GUIDEWAYS / "table7_circle.csv"), "{T}"], ".toml", False, True),
    ("demo --out", ["demo", "--no-editor", "--out", "{T}"], "", True, False),
    ("demo --save", ["demo", "--no-editor", "--save", "{T}", "--out", "{D}"], ".rrd", False, False),
]
#: odd targets that every output option must refuse at once, with one line naming the path
ODD_TARGETS = ("fifo", "through_file", "missing_folder", "long", "proc", "dir_or_file")


def _workspace(folder: Path) -> dict[str, str]:
    """The inputs the odd-path tests run on, in ``folder``."""
    sweep = folder / "sweep.toml"
    sweep.write_text(f'base = "{SHORT_SCENARIO}"\n[vary]\ncabin_mass_kg = [100.0]\n')
    network_sweep = folder / "network_sweep.toml"
    network_sweep.write_text(f'base = "{NETWORK}"\n[vary]\nvehicles = [2]\n')
    recording = folder / "run.rrd"
    recording.write_bytes(b"not a recording")
    (folder / "a_file").write_text("x")
    return {
        "G": str(GUIDEWAYS / "s_curve.toml"),
        "S": str(SHORT_SCENARIO),
        "SW": str(sweep),
        "NSW": str(network_sweep),
        "R": str(recording),
        "N": str(NETWORK),
        "GS": str(GUIDEWAYS / "demo_site.toml"),
        "SS": str(ROOT / "scenarios" / "demo_site_loads.toml"),
        "D": str(folder / "demo_out"),
    }


def _odd_target(folder: Path, kind: str, suffix: str, is_folder: bool) -> Path | None:
    if kind == "fifo":
        path = folder / f"pipe{suffix}"
        os.mkfifo(path)
        return path
    if kind == "through_file":
        return folder / "a_file" / f"x{suffix}"
    if kind == "missing_folder":
        return folder / "no" / "such" / f"x{suffix}"
    if kind == "long":
        return folder / ("a" * 300 + suffix)
    if kind == "proc":
        return Path("/proc/atn-viz-x" + suffix) if Path("/proc/self").exists() else None
    if kind == "dir_or_file":  # a folder where a file is asked for, a file for a folder
        return folder / "a_file" if is_folder else folder
    raise AssertionError(kind)


def _run_line(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(argv)
    assert time.perf_counter() - t0 < SECONDS_PER_DOCUMENT, argv
    text = err.getvalue()
    assert code in (0, 1, 2, 3) and "Traceback" not in text, (code, text)
    if code == 2:
        lines = text.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("atn-viz: error: "), text
    return code, text.strip()


def _argv(template: list[str], names: dict[str, str], target: Path) -> list[str]:
    return [names.get(w.strip("{}"), w) if w != "{T}" else str(target) for w in template]


def test_odd_output_targets_are_refused_at_once():
    """A pipe nobody reads, a path through a file, a missing folder, a name too long for
    the file system, a folder that holds no files (/proc) and a folder for a file (or a
    file for a folder): every output option refuses each before any work, in one line
    naming the path, and leaves it as it was."""
    for label, template, suffix, is_folder, _ in OUTPUT_OPTIONS:
        for kind in ODD_TARGETS:
            with tempfile.TemporaryDirectory() as d:
                folder = Path(d)
                names = _workspace(folder)
                target = _odd_target(folder, kind, suffix, is_folder)
                if target is None or (is_folder and kind == "missing_folder"):  # made
                    continue
                code, line = _run_line(_argv(template, names, target))
                assert code == 2, (label, kind, line)
                named = line.removeprefix("atn-viz: error: ")
                assert named.startswith((str(target), str(target.parent))), (label, kind, line)
                if kind == "fifo":
                    assert stat.S_ISFIFO(os.stat(target).st_mode), (label, line)


def _device(folder: Path) -> Path:
    """A character device to write to: a null device of our own where we may make one
    (root), else /dev/null itself (which only root could replace)."""
    if os.geteuid() == 0:
        path = folder / "null"
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        return path
    return Path(os.devnull)


def test_a_device_is_written_through_never_replaced():
    """``export --csv /dev/null`` and the like: the command writes through the device (or
    refuses it in one line); the device stays a device."""
    for label, template, _, _, cheap in OUTPUT_OPTIONS:
        if not cheap:
            continue
        with tempfile.TemporaryDirectory() as d:
            folder = Path(d)
            device = _device(folder)
            code, line = _run_line(_argv(template, _workspace(folder), device))
            assert stat.S_ISCHR(os.stat(device).st_mode), (label, line)
            assert code in (0, 1, 2), (label, line)
            assert not list(folder.glob(".*partial*")), label


def test_a_pipe_with_a_reader_gets_the_whole_file():
    """A named pipe someone reads is written through (not replaced by a regular file)."""
    import threading

    with tempfile.TemporaryDirectory() as d:
        pipe = Path(d) / "rows.csv"
        os.mkfifo(pipe)
        got: list[bytes] = []
        reader = threading.Thread(target=lambda: got.append(pipe.read_bytes()))
        reader.start()
        time.sleep(0.2)  # the reader is waiting in open()
        code, line = _run_line(["export", str(GUIDEWAYS / "s_curve.toml"), "--csv", str(pipe)])
        reader.join(10)
        assert code == 0, line
        assert stat.S_ISFIFO(os.stat(pipe).st_mode)
        assert got and got[0].startswith(b"s_m,") and got[0].count(b"\n") > 100


#: every command that reads a file named on its command line, with ``{I}`` for it
INPUT_COMMANDS = [
    ["validate", "{I}"],
    ["export", "{I}", "--csv", "{D}/x.csv"],
    ["plan", "{I}"],
    ["advise", "{I}"],
    ["simulate", "{I}"],
    ["sweep", "{I}", "--out", "{D}/x.csv"],
    ["operate", "{I}"],
    ["convert", "{I}", "{D}/x.xml"],
    ["fit", "{I}", "{D}/x.toml"],
    ["compare", "{I}", "{I}", "--out", "{D}/x.rrd"],
]


def test_odd_input_paths_are_one_line():
    """A name too long, a folder, a path through a file, /dev/null and a pipe nobody
    writes (which must not hang): every command refuses each in one line naming it."""
    for template in INPUT_COMMANDS:
        with tempfile.TemporaryDirectory() as d:
            folder = Path(d)
            (folder / "a_file.toml").write_text("x = 1\n")
            os.mkfifo(folder / "pipe.toml")
            for odd in (
                folder / ("a" * 300 + ".toml"),
                folder / "sub.toml",
                folder / "a_file.toml" / "x.toml",
                Path(os.devnull),
                folder / "pipe.toml",
            ):
                if odd.name == "sub.toml":
                    odd.mkdir(exist_ok=True)
                argv = [str(odd) if w == "{I}" else w.replace("{D}", d) for w in template]
                code, line = _run_line(argv)
                assert code == 2, (argv, line)
                assert line.removeprefix("atn-viz: error: ").startswith(str(odd)), (argv, line)


def _scenario_with_model_guideway(name: str) -> str:
    text = SHORT_SCENARIO.read_text().replace(
        '"../../guideways/demo_loop.toml"', f'"{GUIDEWAYS / "demo_loop.toml"}"'
    )
    return text.replace("[controller]\n", f'[controller]\nguideway = "{GUIDEWAYS / name}"\n')


#: the shapes issue 21 found short, each one line naming the file and the full key
LAST_SHAPES = [
    ("deep.toml", "a" + ".a" * 20_000 + " = 1\n", ["validate"], "not valid TOML here"),
    (
        "g.toml",
        (GUIDEWAYS / "s_curve.toml")
        .read_text()
        .replace("[criteria]", "[criteria]\nmax_tilt_deg = 95.0"),
        ["validate"],
        "criteria.max_tilt_deg: must be < 90",
    ),
    (
        "sw.toml",
        f'base = "{SHORT_SCENARIO}"\n[vary]\ncabin_mass_kg = [100.0, 1{"0" * 400}]\n',
        ["sweep"],
        "vary.cabin_mass_kg[1]: expected a finite number",
    ),
    (
        "sw.toml",
        f'base = "{SHORT_SCENARIO}"\n[vary]\nbogie_poles = [-2.0, [-1.0, nan]]\n',
        ["sweep"],
        "vary.bogie_poles[1][1]: expected a finite number",
    ),
    (
        "sw.toml",
        f'base = "{SHORT_SCENARIO}"\n[vary]\n'
        "cabin_mass_kg = {from = 50.0, to = -1e-300, steps = 2}\n",
        ["sweep"],
        "vary.cabin_mass_kg.to: must be > 0 (plant cabin mass > 0), got -1e-300",
    ),
    (
        "sw.toml",
        f'base = "{NETWORK}"\n[vary]\nvehicles = {{from = 1.0, to = 2.5, steps = 3}}\n',
        ["sweep"],
        "vary.vehicles.to: expected a whole number 1..2000, got 2.5",
    ),
    (
        "sw.toml",
        f'base = "{GUIDEWAYS / "s_curve.toml"}"\n[vary]\ncabin_mass_kg = [100.0]\n',
        ["sweep"],
        "sw.toml: base: names",
    ),
    (
        "sc.toml",
        _scenario_with_model_guideway("s_curve.toml"),
        ["simulate"],
        "controller.guideway: is open",
    ),
    (
        "sc.toml",
        _scenario_with_model_guideway("circle_100m.toml"),
        ["simulate"],
        "controller.guideway: is 628.319 m long, shorter",
    ),
]


def test_the_last_shapes_are_one_line_naming_file_and_key(tmp_path):
    for name, text, command, expected in LAST_SHAPES:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        t0 = time.perf_counter()
        code, line = _run_line(
            [
                *command,
                str(path),
                *(["--out", str(tmp_path / "o.csv")] if command == ["sweep"] else []),
            ]
        )
        assert time.perf_counter() - t0 < 2.0, name  # at once, not after tomllib's minute
        assert code == 2 and line == f"atn-viz: error: {path}: " + line.split(f"{path}: ", 1)[1]
        assert expected in line, line
        assert not (tmp_path / "o.csv").exists()


def test_tilt_poles_zero_in_a_sweep_turns_tilt_control_off(tmp_path):
    """docs/scenarios.md: ``tilt_poles = [0.0, …]`` in ``[vary]`` turns tilt control off."""
    path = tmp_path / "sw.toml"
    path.write_text(f'base = "{SHORT_SCENARIO}"\n[vary]\ntilt_poles = [0.0, [0.0, 0.0], -6.0]\n')
    code, line = _run_line(["sweep", str(path), "--out", str(tmp_path / "o.csv")])
    assert code == 0, line
    rows = (tmp_path / "o.csv").read_text().splitlines()
    assert len(rows) == 4 and all("failed" not in r for r in rows), rows


# -- every command's every option, with hostile values -------------------------------------
_NUM = ["nan", "inf", "-inf", "-1", "0", "1e400", "9" * 400, "1e-320", "", "x", "\x1b[31m", "1"]
_FLAG: list[str | None] = [None]
_ENGINE = ["auto", "reference", "x", ""]  # not "compiled": a cold cache compiles for 15 s
_NAME = ["x", "", "Zürich ☃", "\n"]
#: each command's positionals (``{…}`` from the workspace) and its options' values
COMMAND_OPTIONS: dict[str, tuple[list[str], dict[str, list[Any]]]] = {
    "validate": (["{G}"], {"--json": _FLAG, "--alignment": _NAME}),
    "export": (
        ["{G}"],
        {
            "--csv": ["{D}/x.csv", "{D}/x", "{D}"],
            "--mesh": ["{D}/x.glb", "{D}/x.stl", "{D}/x.foo"],
            "--step-m": [*_NUM, "0.5"],
            "--section": ["box", "i_beam", "x", ""],
            "--alignment": _NAME,
        },
    ),
    "plan": (
        ["{G}"],
        {
            "--from": [*_NUM, "10", "577"],
            "--to": [*_NUM, "300", "1e9"],
            "--stop": [*_NUM, "100"],
            "--dwell-s": _NUM,
            "--step-m": [*_NUM, "0.5"],
            "--json": _FLAG,
            "--csv": ["{D}/x.csv", "{D}/x.txt"],
            "--plot": ["{D}/x.png", "{D}/x.jpg"],
            "--engine": _ENGINE,
            "--alignment": _NAME,
        },
    ),
    "advise": (["{G}"], {"--speed": [*_NUM, "12", "1e9"], "--json": _FLAG, "--alignment": _NAME}),
    "simulate": (
        ["{S}"],
        {"--json": _FLAG, "--engine": _ENGINE, "--csv": ["{D}/x.csv", "{D}/x.rrd"]},
    ),
    "operate": (
        ["{N}"],
        {
            "--vehicles": ["0", "-1", "9" * 400, "3", "1e3", "x"],
            "--trips-per-hour": [*_NUM, "60"],
            "--duration-s": ["nan", "-1", "0", "1e400", "9" * 400, "60", "x"],
            "--seed": ["-1", "0", "9" * 400, "x", "1"],
            "--ride": ["0", "-1", "9" * 40, "1", "x"],
            "--demand": ["{D}", "{G}", "{D}/none.csv"],
            "--dispatch": ["nearest", "dtp", "x", ""],
            "--json": _FLAG,
            "--engine": _ENGINE,
        },
    ),
    "sweep": (
        ["{SW}"],
        {
            "--workers": ["0", "-1", "9" * 30, "1", "2", "x"],
            "--keep": ["0", "-1", "9" * 30, "1", "x"],
            "--by": ["x", "", "max_tracking_error_m", "end_reason"],
            "--resume": _FLAG,
            "--out": ["{D}/x.csv", "{D}/x.txt", "{D}/x.parquet"],
            "--engine": _ENGINE,
        },
    ),
    "convert": (["{G}", "{D}/x.xml"], {"--alignment": _NAME}),
    "fit": (
        [str(GUIDEWAYS / "table7_circle.csv"), "{D}/x.toml"],
        {"--tolerance-m": [*_NUM, "1e-3", "1e-12"], "--json": _FLAG},
    ),
    "profile": (
        ["{GS}"],
        {
            "--plot": ["{D}/x.png", "{D}/x.jpg", "{D}"],
            "--json": _FLAG,
            "--alignment": _NAME,
            "--link": _NAME,
        },
    ),
    "loads": (
        ["{SS}"],
        {
            "--json": _FLAG,
            "--csv": ["{D}/x.csv", "{D}"],
            "--solver": ["three_moment", "x", ""],
            "--engine": _ENGINE,
        },
    ),
    "compare": (["{R}", "{R}"], {"--out": ["{D}/x.rrd", "{D}/x.csv"]}),
    "reproduce": (["no-such-study"], {"--json": _FLAG, "--plots": ["{D}/p"]}),
}


#: the commands the options hunt leaves out: the editor serves until stopped, the demo runs
#: every other command's work (its options have their own tests)
NOT_HUNTED = {"editor", "demo"}
#: options hunted elsewhere: the output options against odd targets (OUTPUT_OPTIONS), a
#: plan's ride (a full simulation), a Dask scheduler (a cluster)
HUNTED_ELSEWHERE = {
    ("plan", "--rrd"),
    ("plan", "--simulate"),
    ("simulate", "--rrd"),
    ("operate", "--csv"),
    ("operate", "--rrd"),
    ("sweep", "--plot"),
    ("sweep", "--rrd"),
    ("sweep", "--scheduler"),
    ("reproduce", "--rrd-dir"),
}


def test_the_options_hunt_covers_every_command():
    """A new command gets its hostile options here, or says why not."""
    from atn_viz.cli import COMMANDS, command_module, parser

    assert set(COMMANDS) - NOT_HUNTED == set(COMMAND_OPTIONS)
    sub = next(a for a in parser()._actions if a.dest == "command")
    for name, (_, options) in COMMAND_OPTIONS.items():
        declared = {
            o
            for a in sub.choices[name]._actions  # type: ignore[union-attr]
            for o in a.option_strings
            if o not in ("-h", "--help")
        }
        elsewhere = {o for c, o in HUNTED_ELSEWHERE if c == name}
        assert declared - elsewhere == set(options), (name, declared ^ set(options))
        assert command_module(name).HELP


@st.composite
def command_lines(draw: st.DrawFn) -> list[str]:
    command = draw(st.sampled_from(sorted(COMMAND_OPTIONS)))
    positionals, options = COMMAND_OPTIONS[command]
    argv = [command, *positionals]
    for option in draw(st.lists(st.sampled_from(sorted(options)), max_size=4, unique=True)):
        v = draw(st.sampled_from(options[option]))
        argv += [option] if v is None else [option, v]
    if draw(st.integers(0, 9)) == 0:
        argv.append(draw(st.sampled_from(["--no-such", "extra", "--json=1", "-"])))
    return argv


@settings(SETTINGS, max_examples=_HUNT or 40)
@given(argv=command_lines())
def test_hostile_options(argv):
    """Every command with hostile option values: 0 to 3, one line on 2, no traceback, in time."""
    _memory_ok()
    with tempfile.TemporaryDirectory() as d:
        names = {**_workspace(Path(d)), "D": d}
        filled = [re.sub(r"\{(\w+)\}", lambda m: names[m.group(1)], w) for w in argv]
        code, line = _run_line(filled)
        if code == 2:
            assert line.count(": ") >= 1, line


def test_a_million_run_sweep_is_refused_at_once_when_its_output_cannot_be_written(tmp_path):
    """A sweep at the run limit, into a pipe nobody reads: refused before a single run,
    a compile or a list of a million combinations."""
    path = tmp_path / "sw.toml"
    path.write_text(
        f'base = "{SHORT_SCENARIO}"\n[vary]\n'
        "bogie_mass_kg = {from = 1000.0, to = 2000.0, steps = 1000}\n"
        "gust_peak_N = {from = 1.0, to = 2.0, steps = 1000}\n"
    )
    pipe = tmp_path / "rows.csv"
    os.mkfifo(pipe)
    t0 = time.perf_counter()
    code, line = _run_line(["sweep", str(path), "--out", str(pipe)])
    assert code == 2 and f"{pipe}: --out: is a named pipe that nothing reads" in line, line
    assert time.perf_counter() - t0 < 2.0
