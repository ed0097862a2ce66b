"""atn-viz benchmarks: ``python benchmarks/run.py [--check] [--quick] [--json] [NAME ...]``
(docs/formats.md, "Benchmarks").

Each benchmark runs several times and reports the median; where a baseline applies it is
measured in the same process, and ``ratio`` is baseline / value (> 1: we are faster).
Every benchmark has a budget in :data:`BUDGETS`, the one table of them: ``--check`` prints
each measured value against its budget and exits 1 when one is over (times ``--slack``;
CI runs ``--check --quick --slack 3``, the short benchmarks, so a regression of several
times cannot land). Where a budget is still above the speed issue's target, the table
says so beside it.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

ROOT = Path(__file__).resolve().parent.parent
GUIDEWAYS = ROOT / "guideways"

Result = dict[str, Any]
BENCHMARKS: dict[str, Callable[[int], Result]] = {}


class Budget(NamedTuple):
    """What a benchmark may take: ``limit`` in the benchmark's unit; ``target``, the speed
    issue's aim where the limit is not there yet; ``quick``: short enough for every CI run."""

    limit: float
    quick: bool
    target: float | None = None


#: the budgets (one table; README's benchmark table comes from a full run)
BUDGETS: dict[str, Budget] = {
    "frames_1e6": Budget(0.6, True, target=0.3),
    "validate_demo_cli": Budget(0.4, True),
    "export_csv_cli": Budget(0.5, True),
    "simulate_demo_cli": Budget(2.0, True, target=1.0),
    "open_loop_demo_80s": Budget(0.05, True),
    "rhs_eval": Budget(2.0, True),
    "controlled_circle_80s": Budget(0.06, True, target=0.01),
    "controlled_demo_80s": Budget(0.05, True, target=0.01),
    "suspended_demo_80s": Budget(0.1, True),
    "sampled_demo_80s": Budget(0.5, True),
    "compiled_start": Budget(1.5, False),
    "convert_landxml_25km": Budget(6.0, False, target=3.0),
    "validate_landxml_25km": Budget(2.0, False),
    "plan_demo": Budget(0.1, True),
    "plan_25km": Budget(2.0, False),
    "plan_25km_cli": Budget(3.0, False, target=1.0),
    "operate_40": Budget(5.0, False),
    "operate_40_cli": Budget(5.0, False, target=3.0),
    "operate_300": Budget(60.0, False, target=30.0),
    "recording_80s": Budget(0.1, True, target=0.05),
    "recording_80s_bytes": Budget(5e6, True),
    "editor_pi_move": Budget(0.05, True, target=0.016),
    "editor_simulate": Budget(2.0, False),
    "sweep_1000": Budget(60.0, False, target=10.0),
    "terrain_samples_1e6": Budget(0.2, True),
    "validate_site_cli": Budget(1.0, True),
    "loads_site_demo": Budget(6.0, False),
    "editor_pi_move_site": Budget(0.1, True, target=0.05),
    "validate_network_site_cli": Budget(2.5, True),
}


def benchmark(name: str) -> Callable[[Callable[[int], Result]], Callable[[int], Result]]:
    def register(fn: Callable[[int], Result]) -> Callable[[int], Result]:
        BENCHMARKS[name] = fn
        return fn

    return register


def median_time(
    fn: Callable[[], object], repeats: int, clock: Callable[[], float] = time.perf_counter
) -> float:
    """Median of ``repeats`` runs of ``fn`` by ``clock`` (wall time unless told; pass
    ``time.process_time`` for the process's CPU time, all its threads)."""
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return statistics.median(times)


def result(value: float, unit: str, baseline: float | None, note: str) -> Result:
    ratio = baseline / value if baseline is not None and value > 0 else None
    return {"value": value, "unit": unit, "baseline": baseline, "ratio": ratio, "note": note}


@benchmark("frames_1e6")
def frames_1e6(repeats: int) -> Result:
    """Frames and derivatives at 1,000,000 stations of the demo loop."""
    import numpy as np

    import atn_viz.geometry.guideway as gw
    from atn_viz.io.guideway_file import load_guideway

    g = load_guideway(GUIDEWAYS / "demo_loop.toml")
    s = np.linspace(0.0, g.length_m, 1_000_000)
    g.evaluate(s[:1000])  # warm the thread pool
    value = median_time(lambda: g.evaluate(s), repeats)
    # baseline: the same formulas as one whole-array numpy pass on one thread
    chunk = gw._CHUNK
    gw._CHUNK = s.size
    try:
        base = median_time(lambda: g.evaluate(s), repeats)
    finally:
        gw._CHUNK = chunk
    return result(
        value,
        "s",
        base,
        "baseline: one whole-array pass (no cache blocks, one thread)",
    )


@benchmark("validate_demo_cli")
def validate_demo_cli(repeats: int) -> Result:
    """``atn-viz validate`` on the demo loop, wall time including interpreter start-up."""
    value = median_time(_cli("validate", str(GUIDEWAYS / "demo_loop.toml")), repeats)
    base = median_time(_process([sys.executable, "-c", "import numpy, scipy"]), repeats)
    return result(
        value,
        "s",
        base,
        "baseline: bare `python -c 'import numpy, scipy'` start-up",
    )


@benchmark("export_csv_cli")
def export_csv_cli(repeats: int) -> Result:
    """``atn-viz export --csv`` of the demo loop's station table, whole process."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "stations.csv")
        value = median_time(
            _cli("export", str(GUIDEWAYS / "demo_loop.toml"), "--csv", out), repeats
        )
    base = median_time(_cli("--help"), repeats)
    return result(value, "s", base, "baseline: `atn-viz --help` (interpreter and parser)")


@benchmark("simulate_demo_cli")
def simulate_demo_cli(repeats: int) -> Result:
    """``atn-viz simulate scenarios/demo_controlled.toml`` with its CSV and recording, whole
    process, warm caches."""
    import tempfile

    scenario = str(ROOT / "scenarios" / "demo_controlled.toml")
    with tempfile.TemporaryDirectory() as tmp:
        out = ("--csv", f"{tmp}/run.csv", "--rrd", f"{tmp}/run.rrd")
        run = _cli("simulate", scenario, *out)
        run()  # the compiled engine in the disk cache, the bytecode in its own
        value, cpu = _cpu_per_run(run, repeats)
        base = median_time(_cli("simulate", scenario), repeats)
    return result(
        value,
        "s",
        base,
        f"CPU {cpu:.2f} s a run, both processes (the recording is written by a second one "
        "beside the run); "
        "baseline: the same run without CSV and recording",
    )


def _scenario(name: str) -> Any:
    from atn_viz.io.scenario_file import load_scenario

    return load_scenario(ROOT / "scenarios" / name)


@benchmark("open_loop_demo_80s")
def open_loop_demo_80s(repeats: int) -> Result:
    """An 80 s open-loop run on the demo loop: wall time of the run itself."""
    from dataclasses import replace

    from atn_viz.sim.runner import Simulation

    scn, _ = _scenario("demo_open_loop.toml")
    sims: list[Any] = []

    def run() -> None:
        sims.append(Simulation(scn).run())

    value = median_time(run, repeats)
    evals = sims[-1].rhs_evaluations
    sympy_scn = replace(scn, vehicle=scn.vehicle.replace(model="sympy"))
    Simulation(sympy_scn)  # derive and lambdify once, outside the timing
    base = median_time(lambda: Simulation(sympy_scn).run(), max(1, repeats // 2))
    return result(
        value,
        "s",
        base,
        f"{evals} RHS evaluations, DOP853 rtol = atol = {scn.solver.rtol:g}; baseline: the "
        "same run on the sympy-derived equations (lambdify)",
    )


@benchmark("rhs_eval")
def rhs_eval(repeats: int) -> Result:
    """One right-hand side (track lookup, controller, general model) in compiled code, µs."""
    import numpy as np

    from atn_viz.sim import compiled
    from atn_viz.sim.runner import Simulation

    scn, cg = _scenario("demo_controlled.toml")
    sim = Simulation(scn, cg, engine="compiled")
    model = compiled.model_of(sim)
    n = 20000
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 80.0, n)
    states = np.array(
        [
            np.linspace(0.0, 1900.0, n),
            rng.uniform(-0.3, 0.3, n),
            rng.uniform(0.0, 12.0, n),
            rng.uniform(-0.2, 0.2, n),
        ]
    )
    compiled.series_at(model, t[:10], states[:, :10])
    value = median_time(lambda: compiled.series_at(model, t, states), repeats) / n * 1e6
    reference = Simulation(scn, cg, engine="reference")
    rhs = reference._rhs(None, 0.0)
    ys = [states[:, i].copy() for i in range(0, n, 10)]

    def python() -> None:
        for y in ys:
            rhs(1.0, y)

    python_us = median_time(python, repeats) / len(ys) * 1e6
    from dataclasses import replace

    sym = Simulation(replace(scn, vehicle=scn.vehicle.replace(model="sympy")), cg)
    rhs_s = sym._rhs(None, 0.0)
    rhs_s(1.0, ys[0])

    def many_sympy() -> None:
        for y in ys:
            rhs_s(1.0, y)

    base = median_time(many_sympy, repeats) / len(ys) * 1e6
    return result(
        value,
        "us",
        base,
        "controlled demo loop (preview station, controller model, plant); the reference "
        f"Python path: {python_us:.1f} us; baseline: the plant through sympy lambdify",
    )


def _controlled_80s(name: str, repeats: int) -> Result:
    """A controlled 80 s run, compiled, against the sympy-lambdify + solve_ivp baseline."""
    from dataclasses import replace

    import numpy as np

    from atn_viz.sim.runner import Simulation, warm_up_compiled

    scn, cg = _scenario(name)
    warm_up_compiled()
    runs: list[Any] = []
    Simulation(scn, cg).run()  # the track is fitted once per guideway and kept

    def run() -> None:
        runs.append(Simulation(scn, cg).run())

    value = median_time(run, max(repeats, 7))
    fast = runs[-1]
    assert fast.engine == "compiled"
    reference = Simulation(scn, cg, engine="reference").run()
    sympy_scn = replace(scn, vehicle=scn.vehicle.replace(model="sympy"))
    Simulation(sympy_scn, cg)  # derive and lambdify once, outside the timing
    baselines: list[Any] = []
    base = median_time(
        lambda: baselines.append(Simulation(sympy_scn, cg).run()), max(1, repeats // 2)
    )
    ds_ref = float(np.max(np.abs(fast["s_m"] - reference["s_m"])))
    ds_base = float(np.max(np.abs(fast["s_m"] - baselines[-1]["s_m"])))
    return result(
        value,
        "s",
        base,
        f"{fast.rhs_evaluations} RHS evaluations, DOP853 rtol = "
        f"atol = {scn.solver.rtol:g}; max |Δs| {ds_ref:.1e} m against the reference Python "
        f"path ({reference.metrics['wall_s']:.2f} s), {ds_base:.1e} m against the baseline: "
        "the plant's sympy.physics.mechanics equations through lambdify, solve_ivp",
    )


@benchmark("controlled_circle_80s")
def controlled_circle_80s(repeats: int) -> Result:
    """Study 4 (poles [−4, −4]) on the general model on the 100-point table circle."""
    return _controlled_80s("controlled_table_circle_4.toml", repeats)


@benchmark("controlled_demo_80s")
def controlled_demo_80s(repeats: int) -> Result:
    """The controlled demo-loop trip (the default run)."""
    return _controlled_80s("demo_controlled.toml", repeats)


@benchmark("suspended_demo_80s")
def suspended_demo_80s(repeats: int) -> Result:
    """The default run with every passive joint (demo_suspended.toml), compiled, against
    the rigid default run in the same process (issue 24: at most twice its time)."""
    from atn_viz.sim.runner import Simulation, warm_up_compiled

    scn, cg = _scenario("demo_suspended.toml")
    rigid, rcg = _scenario("demo_controlled.toml")
    warm_up_compiled()
    runs: list[Any] = []
    Simulation(scn, cg).run()

    def run() -> None:
        runs.append(Simulation(scn, cg).run())

    value = median_time(run, max(repeats, 7))
    assert runs[-1].engine == "compiled"
    base = median_time(lambda: Simulation(rigid, rcg).run(), max(repeats, 7))
    return result(
        value,
        "s",
        base,
        f"{runs[-1].rhs_evaluations} RHS evaluations; the rigid run {base * 1e3:.0f} ms: "
        f"{value / base:.2f}× its time",
    )


@benchmark("sampled_demo_80s")
def sampled_demo_80s(repeats: int) -> Result:
    """The default run under the sampled controller (demo_sampled.toml: 100 Hz, 5 ms
    delay, noise, Kalman, limits), compiled, against the continuous default run."""
    from atn_viz.sim.runner import Simulation, warm_up_compiled

    scn, cg = _scenario("demo_sampled.toml")
    cont, ccg = _scenario("demo_controlled.toml")
    warm_up_compiled()
    runs: list[Any] = []
    Simulation(scn, cg).run()

    def run() -> None:
        runs.append(Simulation(scn, cg).run())

    value = median_time(run, max(repeats, 5))
    assert runs[-1].engine == "compiled"
    base = median_time(lambda: Simulation(cont, ccg).run(), max(repeats, 5))
    return result(
        value,
        "s",
        base,
        f"{runs[-1].rhs_evaluations} RHS evaluations over 8,000 samples and 8,000 "
        f"applications (a DOP853 step or more between breakpoints); the continuous run "
        f"{base * 1e3:.0f} ms",
    )


@benchmark("compiled_start")
def compiled_start(repeats: int) -> Result:
    """The compiled engine's start-up in a fresh process: with the disk cache, and cold."""
    import tempfile

    code = (
        "import time; t0 = time.perf_counter(); from atn_viz.sim import runner; "
        "assert runner.warm_up_compiled(); print(time.perf_counter() - t0)"
    )

    def start(cache: str) -> float:
        env = _child_env(ATN_VIZ_CACHE_DIR=cache)
        out = subprocess.run(
            [sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env
        )
        return float(out.stdout.split()[-1])

    with tempfile.TemporaryDirectory() as tmp:
        cold = start(tmp)  # compiles and fills the cache
        warm = statistics.median(start(tmp) for _ in range(max(1, repeats)))
    return result(
        warm,
        "s",
        cold,
        "import numba, load the compiled engine from the disk cache and run 0.05 s; "
        f"baseline: the same with an empty cache (compiling): {cold:.1f} s, once per machine "
        "and source version. The editor does this in the background at start",
    )


def long_alignment_toml(n_curves: int = 125, seed: int = 7, scale: float = 1.0) -> str:
    """A ~25 km open line of ``4 n_curves`` horizontal elements (straight, clothoid, arc,
    clothoid per curve; radii 150–600 m; element lengths times ``scale``), PVIs every 500 m
    with parabolic curves, and bank ramped along every spiral: a real alignment's size."""
    import math

    import numpy as np

    rng = np.random.default_rng(seed)
    lines = [
        'name = "Long line"',
        "start_station_m = 10000.0",
        "[start]",
        "position_m = [500000.0, 4000000.0, 50.0]",
        "heading_deg = 30.0",
    ]
    bank, u = [], 0.0

    def segment(kind: str, length: float, **keys: object) -> float:
        lines.extend(["[[segments]]", f'kind = "{kind}"', f"length_m = {length:.3f}"])
        lines.extend(
            f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v!r}" for k, v in keys.items()
        )
        return round(length, 3)

    for _ in range(n_curves):
        radius = float(rng.uniform(150.0, 600.0))
        side = 1.0 if rng.random() < 0.5 else -1.0
        k = side / radius
        spiral = scale * float(rng.uniform(30.0, 60.0))
        phi = side * min(20.0, math.degrees(math.atan(12.0**2 / (9.81 * radius))))
        u += segment("straight", scale * float(rng.uniform(20.0, 100.0)))
        bank.append((u, 0.0))
        u += segment("spiral", spiral, end_curvature_1pm=k)
        bank.append((u, phi))
        u += segment(
            "arc",
            scale * float(rng.uniform(20.0, 80.0)),
            radius_m=radius,
            turn="left" if side > 0 else "right",
        )
        bank.append((u, phi))
        u += segment("spiral", spiral, start_curvature_1pm=k)
        bank.append((u, 0.0))
    z = 50.0
    for s in np.arange(500.0, u - 400.0, 500.0):
        z += float(rng.uniform(-0.03, 0.03)) * 500.0
        lines += ["[[pvi]]", f"station_m = {10000.0 + float(s)!r}", f"elevation_m = {z:.3f}"]
        lines += ["curve_m = 150.0", 'kind = "parabolic"']
    for s, phi in bank:
        lines += ["[[bank]]", f"station_m = {10000.0 + s:.3f}", f"bank_deg = {phi:.4f}"]
    return "\n".join(lines) + "\n"


def _long_files(tmp: Path) -> tuple[Path, Path]:
    """The long line as TOML and as LandXML (written by ``atn-viz convert``)."""
    toml, xml = tmp / "long_line.toml", tmp / "long_line.xml"
    toml.write_text(long_alignment_toml())
    _cli("convert", str(toml), str(xml))()
    return toml, xml


_PYCACHE: list[str] = []


def _child_env(**extra: str) -> dict[str, str]:
    """The environment of a whole-process benchmark's interpreter: it keeps its bytecode in
    one folder for the whole run (written on the first start, read after), as an installed
    package has it, whatever ``PYTHONDONTWRITEBYTECODE`` says here (where it is set, every
    module of atn_viz is compiled from source at each start: 0.15-0.2 s of ``validate``)."""
    import atexit
    import os
    import shutil
    import tempfile

    if not _PYCACHE:
        _PYCACHE.append(tempfile.mkdtemp(prefix="atn-viz-bench-pycache-"))
        atexit.register(shutil.rmtree, _PYCACHE[0], True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = _PYCACHE[0]
    return {**env, **extra}


def _cli(*args: str, check: bool = True) -> Callable[[], None]:
    """A run of ``atn-viz ARGS`` in a fresh interpreter (``check``: exit 0 expected)."""
    return _process([sys.executable, "-m", "atn_viz.cli", *args], check)


def _process(cmd: list[str], check: bool = True) -> Callable[[], None]:
    """A run of ``cmd`` (a Python interpreter) in :func:`_child_env`."""
    env = _child_env()

    def run() -> None:
        subprocess.run(cmd, check=check, capture_output=True, env=env)

    return run


def _children_cpu_s() -> float:
    """CPU time of the finished child processes so far (user + system), s."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _cpu_per_run(run: Callable[[], None], repeats: int) -> tuple[float, float]:
    """Median wall time of ``run`` and its mean CPU time a run (the process and the
    children it waited for): on a loaded machine the CPU time says more than the wall."""
    cpu0 = _children_cpu_s()
    value = median_time(run, repeats)
    return value, (_children_cpu_s() - cpu0) / repeats


@benchmark("convert_landxml_25km")
def convert_landxml_25km(repeats: int) -> Result:
    """``atn-viz convert`` of a 500-element, 25 km LandXML alignment to IFC, whole process."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        _, xml = _long_files(Path(tmp))
        out = str(Path(tmp) / "long_line.ifc")
        value = median_time(_cli("convert", str(xml), out), repeats)
        # baseline: the same, with IfcOpenShell's create_representation adding the
        # representation segment by segment (what atn_viz.io.ifc._represent does in one pass)
        code = (
            "import sys, ifcopenshell.api.alignment as al, atn_viz.io.ifc as ifc; "
            "ifc._represent = lambda f, a, _: al.create_representation(f, a); "
            "from atn_viz.cli import main; sys.exit(main(sys.argv[1:]))"
        )
        base = median_time(
            _process([sys.executable, "-c", code, "convert", str(xml), out]), repeats
        )
    return result(
        value,
        "s",
        base,
        "baseline: IfcOpenShell's create_representation, segment by segment",
    )


@benchmark("validate_landxml_25km")
def validate_landxml_25km(repeats: int) -> Result:
    """``atn-viz validate`` of the same LandXML alignment, whole process."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        toml, xml = _long_files(Path(tmp))

        # exit 1: the parabolic vertical curves' curvature jumps are reported as FAIL rows
        value = median_time(_cli("validate", str(xml), check=False), repeats)
        base = median_time(_cli("validate", str(toml), check=False), repeats)
    return result(value, "s", base, "baseline: `atn-viz validate` of the same line as TOML")


def _plan_benchmark(guideway: Any, repeats: int, target: str) -> Result:
    """A plan's wall time in process, against the jerk-free bound alone (the ceiling and
    the forward–backward pass: what the jerk-limited programmes add is the ratio)."""
    from atn_viz.geometry.criteria import Criteria
    from atn_viz.planning.speed import (
        jerk_free_bound,
        leg_stations,
        limit_values,
        plan_trip,
        trip_of,
    )

    trip = trip_of(guideway)
    plan_trip(guideway, trip)  # compile the kernels (or load them from the disk cache)
    value = median_time(lambda: plan_trip(guideway, trip), repeats)
    L = limit_values(guideway.criteria or Criteria())

    def bound() -> None:
        d, _, C = leg_stations(guideway, trip.from_s_m, 0.0, trip.distance_m)
        jerk_free_bound(C, L, float(d[1] - d[0]))

    base = median_time(bound, repeats)
    plan = plan_trip(guideway, trip)
    return result(
        value,
        "s",
        base,
        f"{target}; {len(plan.d_m)} stations, trip {plan.trip_time_s:.1f} s; baseline: the "
        "jerk-free bound alone",
    )


@benchmark("plan_demo")
def plan_demo(repeats: int) -> Result:
    """``plan`` of one lap of the 2 km demo loop, in process."""
    from atn_viz.io.guideway_file import load_guideway

    return _plan_benchmark(load_guideway(GUIDEWAYS / "demo_loop.toml"), repeats, "in process")


@benchmark("plan_25km")
def plan_25km(repeats: int) -> Result:
    """``plan`` of a 25 km line with 300 curves, in process."""
    from atn_viz.io.fields import parse_toml
    from atn_viz.io.guideway_file import guideway_from_dict

    text = long_alignment_toml(n_curves=300, scale=0.4)
    g = guideway_from_dict(parse_toml(text, "long line"), "long line")
    return _plan_benchmark(g, repeats, f"{g.length_m / 1000:.1f} km")


@benchmark("plan_25km_cli")
def plan_25km_cli(repeats: int) -> Result:
    """``atn-viz plan`` of the 25 km, 300-curve line, whole process."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        toml = Path(tmp) / "long_line.toml"
        toml.write_text(long_alignment_toml())
        run = _cli("plan", str(toml))
        run()
        value, cpu = _cpu_per_run(run, repeats)
    return result(
        value, "s", None, f"CPU {cpu:.2f} s a run; from rest to rest over the whole line, 1 m grid"
    )


@benchmark("operate_40")
def operate_40(repeats: int) -> Result:
    """One hour of 40 vehicles on the demo network (4 stations), 400 random trips an hour
    ."""
    from atn_viz.network.file import load_network
    from atn_viz.network.operate import Operation, operate, random_trips

    net = load_network(GUIDEWAYS / "network_demo.toml")
    trips = random_trips(net, 400.0, 3600.0, 1)
    out: dict[str, Any] = {}

    def run(engine: str) -> dict[str, Any]:
        net.plans.clear()  # every run looks up its own route plans (on disk after the first)
        return operate(net, Operation(40, 3600.0), trips, engine=engine)

    run("compiled")  # loaded from numba's cache (or compiled) outside the timing
    value = median_time(lambda: out.update(run("compiled")), max(1, repeats // 2))
    base = median_time(lambda: run("reference"), max(1, repeats // 2))
    return result(
        value,
        "s",
        base,
        f"{out['trips_completed']} of {out['trips_requested']} trips, smallest "
        f"gap {out['min_gap_ratio']:.3f} × the safe one; baseline: the reference Python "
        "motion loop, the same run",
    )


@benchmark("operate_40_cli")
def operate_40_cli(repeats: int) -> Result:
    """``atn-viz operate guideways/network_demo.toml --vehicles 40`` (one hour), whole process."""
    run = _cli("operate", str(GUIDEWAYS / "network_demo.toml"), "--vehicles", "40")
    run()  # the motion loop in numba's cache, the route plans in the plans' disk cache
    value, cpu = _cpu_per_run(run, max(1, repeats // 2))
    return result(
        value,
        "s",
        None,
        f"CPU {cpu:.2f} s a run; 120 random trips an hour, the route plans read from the disk "
        "cache (ATN_VIZ_CACHE_DIR/plans, made by the first run)",
    )


@benchmark("operate_300")
def operate_300(repeats: int) -> Result:
    """One hour of 300 vehicles on a 20-station, 12 km network, 1,500 random trips an hour
    ; one measurement."""
    import tempfile

    from atn_viz.network.demo import TWENTY_STATIONS, write
    from atn_viz.network.file import load_network
    from atn_viz.network.operate import Operation, operate, random_trips

    with tempfile.TemporaryDirectory() as tmp:
        net = load_network(write(TWENTY_STATIONS, Path(tmp), "twenty_stations.toml"))
    trips = random_trips(net, 1500.0, 3600.0, 1)
    t0 = time.perf_counter()
    out = operate(net, Operation(vehicles=300, duration_s=3600.0), trips)
    value = time.perf_counter() - t0
    net.plans.clear()  # the baseline makes its own route plans too
    t0 = time.perf_counter()
    operate(net, Operation(vehicles=40, duration_s=3600.0), trips)
    base = time.perf_counter() - t0
    return result(
        value,
        "s",
        base,
        f"{len(net.stations)} stations, {net.length_m / 1000:.1f} km; "
        f"{out['trips_completed']} of {out['trips_requested']} trips, smallest gap "
        f"{out['min_gap_ratio']:.3f} × the safe one; baseline: 40 vehicles, the same trips",
    )


_RECORDING: dict[str, float] = {}


@benchmark("recording_80s")
def recording_80s(repeats: int) -> Result:
    """Writing the recording of the 80 s controlled demo run at 100 Hz."""
    import tempfile

    from atn_viz.sim.runner import Simulation
    from atn_viz.viz.recording import write_recording_file

    scn, cg = _scenario("demo_controlled.toml")
    result_ = Simulation(scn, cg).run()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "demo.rrd"
        write_recording_file(result_, scn, path)  # imports rerun, builds meshes once
        value = median_time(lambda: write_recording_file(result_, scn, path), repeats)
        _RECORDING["bytes"] = float(path.stat().st_size)
    return result(
        value,
        "s",
        None,
        f"{len(result_.t_s)} samples, {len(result_.series)} series",
    )


@benchmark("recording_80s_bytes")
def recording_80s_bytes(repeats: int) -> Result:
    """Size of that recording."""
    if "bytes" not in _RECORDING:
        recording_80s(1)
    return result(_RECORDING["bytes"], "bytes", None, "the recording file's size")


def _editor_loop(tmp: Path) -> Any:
    """A 20-PI closed loop of about 5 km in the editor (no browser; the server runs)."""
    import math

    from apps.editor import EditorApp
    from atn_viz.viz.editor_state import EditorState

    pts = []
    for i in range(20):
        a = 2 * math.pi * i / 20
        pts.append(
            {
                "position_m": [800 * math.cos(a), 800 * math.sin(a), 8 + 5 * math.sin(3 * a)],
                "radius_m": 300.0,
                "spiral_m": 40.0,
                "vertical_curve_m": 60.0,
            }
        )
    doc = {
        "name": "20-PI benchmark loop",
        "closed": True,
        "pi": pts,
        "criteria": {"design_speed_mps": 12.0},
    }
    state = EditorState(doc, None, tmp, autosave_enabled=False)
    state._rebuild()
    return EditorApp(state, port=0, out_dir=tmp, background=False)


@benchmark("editor_pi_move")
def editor_pi_move(repeats: int) -> Result:
    """A PI dragged: geometry and scene updated (20 PIs, ~5 km); the drag's validation
    follows when the moves pause (or every 0.25 s while they keep coming), timed apart."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        app = _editor_loop(Path(tmp))
        try:
            x0, y0, z0 = app.state.points[3]["position_m"]
            step = [0]

            def drag() -> None:
                step[0] += 1
                app.dragging = True
                app.request_move(3, (x0 + 0.5 * step[0], y0, z0))
                app.process_pending()

            drag()
            value = median_time(drag, max(repeats, 9))
            cpu = median_time(drag, max(repeats, 9), time.process_time)
            assert app.state.problem is None

            def drag_and_check() -> None:
                drag()
                app.process_pending()  # no new move: the drag's validation follows

            checked = median_time(drag_and_check, max(repeats, 9))

            def release() -> None:
                app.end_drag()
                app.process_pending()

            def move_and_release() -> None:
                drag()
                release()

            full = median_time(move_and_release, repeats)
            length = app.state.guideway.length_m
        finally:
            app.stop()
    return result(
        value,
        "s",
        None,
        f"{length:.0f} m loop; a move's CPU time {cpu * 1000:.1f} ms (median, the process's "
        f"threads); a move and the validation that follows it (every 1 m, joints both sides): "
        f"{checked * 1000:.0f} ms; a move plus the full 0.25 m validation on release: "
        f"{full * 1000:.0f} ms",
    )


@benchmark("editor_simulate")
def editor_simulate(repeats: int) -> Result:
    """The controlled 80 s run started from the editor's Simulate button, to the recording
    on disk."""
    import tempfile

    from apps.editor import EditorApp
    from atn_viz.resources import default_guideway
    from atn_viz.viz.editor_state import EditorState

    with tempfile.TemporaryDirectory() as tmp:
        state = EditorState.open(default_guideway(), workdir=Path(tmp), autosave_enabled=False)
        state.path = None
        app = EditorApp(state, port=0, out_dir=Path(tmp), background=False)
        try:
            app.simulate(wait=True)  # warm up
            value = median_time(lambda: app.simulate(wait=True), repeats)
            assert app.result is not None and app.result.t_s[-1] == 80.0
            evals = app.result.rhs_evaluations
        finally:
            app.stop()
    return result(
        value,
        "s",
        None,
        f"demo loop, general model, compiled engine, rtol 1e-10, {evals} RHS evaluations, "
        "recording written",
    )


@benchmark("sweep_1000")
def sweep_1000(repeats: int) -> Result:
    """1,000 runs of the controlled demo trip (80 s each) with --workers 2."""
    import tempfile

    from atn_viz.sim.sweep import Sweep, load_sweep, run_sweep

    sweep = load_sweep(ROOT / "scenarios" / "sweep_1000.toml")
    assert sweep.size == 1000
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_sweep(sweep, Path(tmp) / "rows.csv", workers=2)
        value = time.perf_counter() - t0
        # baseline: the first 20 runs on the reference Python engine, scaled to 1,000
        part = Sweep(
            sweep.base,
            {
                "bogie_poles": sweep.values["bogie_poles"][:4],
                "tilt_poles": sweep.values["tilt_poles"],
            },
        )
        t0 = time.perf_counter()
        run_sweep(part, Path(tmp) / "reference.csv", workers=2, engine="reference")
        base = (time.perf_counter() - t0) * sweep.size / part.size
    return result(
        value,
        "s",
        base,
        "one measurement (it is long); baseline: the reference Python engine "
        f"on {part.size} of the runs, scaled to {sweep.size} (estimated, not run in full)",
    )


@benchmark("terrain_samples_1e6")
def terrain_samples_1e6(repeats: int) -> Result:
    """1,000,000 bilinear samples of the demo site's GeoTIFF (docs/site.md, "Terrain")."""
    import numpy as np

    from atn_viz.io.guideway_file import load_guideway

    site: Any = load_guideway(GUIDEWAYS / "demo_site.toml").site
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-200.0, 800.0, 1_000_000), rng.uniform(-150.0, 600.0, 1_000_000)
    value = median_time(lambda: site.terrain.elevation_m(x, y), repeats)
    base = median_time(lambda: np.interp(x, [-250.0, 850.0], [0.0, 1.0]), repeats)
    return result(value, "s", base, "baseline: one np.interp over the same points")


@benchmark("validate_site_cli")
def validate_site_cli(repeats: int) -> Result:
    """``atn-viz validate`` on the demo loop over its site (terrain, zones, 67 columns),
    whole process."""
    value = median_time(_cli("validate", str(GUIDEWAYS / "demo_site.toml")), repeats)
    base = median_time(_cli("validate", str(GUIDEWAYS / "demo_loop.toml")), repeats)
    return result(value, "s", base, "baseline: the same loop without its site")


@benchmark("validate_network_site_cli")
def validate_network_site_cli(repeats: int) -> Result:
    """``atn-viz validate`` on the demo network over its site (15 links, 6.6 km, 225
    columns, the six site checks per link), whole process."""
    value = median_time(_cli("validate", str(GUIDEWAYS / "network_demo_site.toml")), repeats)
    base = median_time(_cli("validate", str(GUIDEWAYS / "network_demo.toml")), repeats)
    return result(value, "s", base, "baseline: the same network without its site")


@benchmark("loads_site_demo")
def loads_site_demo(repeats: int) -> Result:
    """The column loads of the demo trip over its site (the run done once before): the
    PyNiteFEA influence lines of the spans the vehicle passes and the reactions."""
    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.sim.loads import column_loads_of
    from atn_viz.sim.runner import Simulation

    scenario, controller = load_scenario(ROOT / "scenarios" / "demo_site_loads.toml")
    run = Simulation(scenario, controller).run()
    site: Any = scenario.guideway.site
    value = median_time(lambda: column_loads_of(run, scenario, site, "pynite"), repeats)
    base = median_time(lambda: column_loads_of(run, scenario, site, "three_moment"), repeats)
    return result(value, "s", base, "baseline: the three-moment equation (the same reactions)")


@benchmark("editor_pi_move_site")
def editor_pi_move_site(repeats: int) -> Result:
    """A PI of the demo loop on its site dragged: geometry and the scene updated, the
    drag's validation with the site's checks (envelope, columns, zones) timed apart
    (docs/site.md, "The editor")."""
    import tempfile

    from apps.editor import EditorApp
    from atn_viz.viz.editor_state import EditorState

    with tempfile.TemporaryDirectory() as tmp:
        state = EditorState.open(GUIDEWAYS / "demo_site.toml", autosave_enabled=False)
        app = EditorApp(state, port=0, out_dir=Path(tmp), background=False)
        try:
            x0, y0, z0 = app.state.points[1]["position_m"]
            step = [0]

            def drag() -> None:
                step[0] += 1
                app.dragging = True
                app.request_move(1, (x0 + 0.5 * step[0], y0, z0))
                app.process_pending()

            drag()
            value = median_time(drag, max(repeats, 9))
            cpu = median_time(drag, max(repeats, 9), time.process_time)

            def drag_and_check() -> None:
                drag()
                app.process_pending()  # no new move: the drag's validation follows

            checked = median_time(drag_and_check, max(repeats, 9))
            assert app.state.problem is None and app.state.site_report is not None
        finally:
            app.stop()
    return result(
        value,
        "s",
        None,
        f"1961 m loop, 67 columns, 3 zones; a move's CPU time {cpu * 1000:.1f} ms (median, the "
        f"process's threads); a move and the validation that follows it (the site checked at "
        f"1 m): {checked * 1000:.0f} ms",
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument(
        "names", nargs="*", help=f"benchmarks to run (default all): {', '.join(BENCHMARKS)}"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--repeats", type=int, default=5, help="runs per benchmark (median reported)")
    p.add_argument("--check", action="store_true", help="exit 1 when a value is over budget")
    p.add_argument("--quick", action="store_true", help="only the short benchmarks (CI's)")
    p.add_argument("--slack", type=float, default=1.0, help="budgets times this (CI: 3)")
    args = p.parse_args(argv)
    unknown = [n for n in args.names if n not in BENCHMARKS]
    if unknown:
        print(
            f"run.py: error: unknown benchmark {unknown[0]!r}; known: {', '.join(BENCHMARKS)}",
            file=sys.stderr,
        )
        return 2
    names = args.names or [n for n in BENCHMARKS if BUDGETS[n].quick or not args.quick]
    out: dict[str, Result] = {}
    for name in names:
        if not args.json:
            print(f"running {name} …", file=sys.stderr, flush=True)
        r = out[name] = BENCHMARKS[name](args.repeats)
        budget = BUDGETS[name]
        r["budget"], r["target"] = budget.limit, budget.target
        r["over"] = r["value"] > budget.limit * args.slack
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(
            f"{'benchmark':<22}{'value':>11} {'unit':<6}{'budget':>9}{'':<5}{'target':>9}"
            f"{'baseline':>11}{'ratio':>7}  note"
        )
        for name, r in out.items():
            base = "-" if r["baseline"] is None else f"{r['baseline']:.4g}"
            ratio = "-" if r["ratio"] is None else f"{r['ratio']:.2f}"
            target = "-" if r["target"] is None else f"{r['target']:.4g}"
            state = "OVER" if r["over"] else "ok"
            print(
                f"{name:<22}{r['value']:>11.4g} {r['unit']:<6}{r['budget']:>9.4g} {state:<4}"
                f"{target:>9}{base:>11}{ratio:>7}  {r['note']}"
            )
        if args.slack != 1.0:
            print(f"(budgets × {args.slack:g})")
    over = [name for name, r in out.items() if r["over"]]
    if args.check and over:
        print(f"run.py: over budget: {', '.join(over)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
