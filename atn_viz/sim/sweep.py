"""Design sweeps: every combination of varied parameters of a base scenario, run in parallel.

A sweep file (TOML) names a base scenario and the parameters to vary (lists, or ranges
``{from, to, steps}``). Runs go to a local process pool or to a Dask distributed cluster;
each finished run is appended to the output as one row, so an interrupted sweep keeps its
rows and ``--resume`` skips them. A run that fails is a row with its reason.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

from atn_viz import limits
from atn_viz.control.settings import PlannedProfile
from atn_viz.errors import InputError
from atn_viz.io.fields import Fields, file_problem, read_toml
from atn_viz.sim.result import ROW_METRIC_KEYS, flat_metrics

#: the parameters a sweep may vary, and what each value must be
PARAMETERS = {
    "bogie_poles": "the bogie's pole pair [p, p], p < 0 (or p alone), as in a scenario file",
    "tilt_poles": "the tilt pole pair [p, p], p < 0 (or p alone; 0: tilt control off)",
    "bogie_mass_kg": "plant bogie mass > 0",
    "cabin_mass_kg": "plant cabin mass > 0",
    "cruise_speed_mps": "profile cruise speed > 0",
    "gust_peak_N": "peak of the scenario's first gust (or of a new one, 20 s to 40 s); 0: none",
    "gust_direction": "direction [x, y, z] of that gust",
    "guideway": "guideway file, relative to the sweep file",
    "max_accel_mps2": "a planned profile's acceleration limit > 0 (re-planned per run)",
    "max_decel_mps2": "a planned profile's braking limit > 0 (re-planned per run)",
    "max_jerk_mps3": "a planned profile's jerk limit > 0 (re-planned per run)",
    "line_speed_mps": "a planned profile's line speed > 0 (re-planned per run)",
}
#: the parameters that change a planned profile's limits
PLAN_LIMITS = ("max_accel_mps2", "max_decel_mps2", "max_jerk_mps3", "line_speed_mps")


@dataclass(frozen=True)
class Sweep:
    """A base scenario and the values each varied parameter takes."""

    base: Path
    values: dict[str, list[Any]]
    source: str = ""

    def runs(self) -> Iterator[tuple[int, dict[str, Any]]]:
        """``(run_id, parameters)`` for every combination, in a fixed order."""
        names = list(self.values)
        for i, combo in enumerate(itertools.product(*(self.values[n] for n in names))):
            yield i, dict(zip(names, combo, strict=True))

    @property
    def size(self) -> int:
        return math.prod(len(v) for v in self.values.values())

    @property
    def columns(self) -> list[str]:
        return ["run_id", *self.values, *ROW_METRIC_KEYS]


def load_sweep(path: Path) -> Sweep:
    """Read a sweep file and its base scenario; every error names the file and the key."""
    path = Path(path)
    top = Fields(read_toml(path), str(path))
    base = path.parent / top.take_str("base")
    why = file_problem(base)
    if why:
        raise top.error("base", f"base scenario {why}: {base}")
    if base.resolve() == path.resolve():
        raise top.error("base", "names the sweep file itself; it must name a scenario file")
    if "guideway" not in read_toml(base):  # a guideway file, say: the sweep's key is wrong
        raise top.error(
            "base", f"names {base}, which has no guideway = key; it must name a scenario file"
        )
    _base(str(base))  # a broken base (or a guideway file) is an error now, not 1,000 failed rows
    vary = top.take_table("vary", required=True)
    assert vary is not None
    values: dict[str, list[Any]] = {}
    for name in list(vary.data):
        if name not in PARAMETERS:
            raise vary.error(name, f"cannot vary this; known: {', '.join(PARAMETERS)}")
        values[name] = _values(vary, name, path.parent)
    vary.done()
    top.done()
    if not values:
        raise top.error("vary", "nothing to vary")
    sweep = Sweep(base, values, str(path))
    if sweep.size > limits.MAX_SWEEP_RUNS:
        raise top.error(
            "vary", f"{sweep.size} runs is too many (at most {limits.MAX_SWEEP_RUNS:,})"
        )
    for _, params in itertools.islice(sweep.runs(), 1):
        try:  # the first combination applies to the base: the parameters fit the scenario
            scenario_for(str(base), params)
        except InputError as exc:
            raise exc.located(str(path), "vary") from None
    return sweep


def _values(vary: Fields, name: str, base_dir: Path) -> list[Any]:
    raw = vary._raw(name, None)
    ends: dict[int, str] = {}  # a range's values named by the ends they come from
    if isinstance(raw, dict):
        r = Fields(raw, vary.source, vary.path(name))
        lo, hi = r.take_float("from"), r.take_float("to")
        steps_raw = r.take_float("steps", minimum=1.0, maximum=10000.0)
        if steps_raw != int(steps_raw):
            raise r.error("steps", f"expected a whole number, got {r.data['steps']!r}")
        steps = int(steps_raw)
        r.done()
        inner = [lo + (hi - lo) * k / (steps - 1) for k in range(1, steps - 1)]
        raw = [lo, *inner, hi] if steps > 1 else [lo]  # the ends exactly as written
        ends = {len(raw) - 1: f"{name}.to", 0: f"{name}.from"}  # one step: from
    if not isinstance(raw, list) or not raw:
        raise vary.error(name, "expected a non-empty list or a range {from, to, steps}")
    if ends:  # the ends first: a value between them is fine when both are
        _value(vary, name, ends[0], raw[0], base_dir)
        _value(vary, name, ends[len(raw) - 1], raw[-1], base_dir)
    return [_value(vary, name, ends.get(k, f"{name}[{k}]"), v, base_dir) for k, v in enumerate(raw)]


def _value(vary: Fields, name: str, key: str, v: Any, base_dir: Path) -> Any:
    """One value of a varied parameter, checked; ``key`` names it in a message."""
    if name == "guideway":
        if not isinstance(v, str):
            raise vary.error(key, "expected a guideway file name")
        why = file_problem(base_dir / v)
        if why:
            raise vary.error(key, f"guideway file {why}: {base_dir / v}")
        return str(base_dir / v)
    if name == "gust_direction":
        if not (isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v)):
            raise vary.error(key, "expected [x, y, z], three numbers")
        xyz = [vary._check_number(f"{key}[{j}]", x) for j, x in enumerate(v)]
        if not any(xyz):
            raise vary.error(key, "expected a finite non-zero direction")
        return xyz
    if name in ("bogie_poles", "tilt_poles"):
        return _pole(vary, key, name, v)
    x = vary._check_number(key, v)
    if not (x > 0 or name == "gust_peak_N"):
        raise vary.error(key, f"must be > 0 ({PARAMETERS[name]}), got {x:g}")
    return x


def _shown(v: Any) -> str:
    """A value as a message shows it: short, whatever it holds."""
    text = repr(v)
    return text if len(text) <= 40 else text[:39] + "…"


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _pole(vary: Fields, key: str, name: str, v: Any) -> float:
    """A pole value: ``[p, p]`` or ``p``, negative as in a scenario file (0: tilt off)."""
    if isinstance(v, list):
        if len(v) != 2 or not all(_is_number(x) for x in v):
            raise vary.error(key, f"expected a repeated pair [p, p], got {_shown(v)}")
        first, second = (vary._check_number(f"{key}[{j}]", x) for j, x in enumerate(v))
        if first != second:
            raise vary.error(key, f"expected a repeated pair [p, p], got {_shown(v)}")
        v = first
    if not _is_number(v):
        raise vary.error(key, f"expected a pole p < 0 or a pair [p, p], got {_shown(v)}")
    v = vary._check_number(key, v)
    if v == 0 and name == "tilt_poles":
        return 0.0
    if v >= 0:
        raise vary.error(
            key, f"poles must be negative, as in a scenario file ({name} = [{-abs(v):g}, ...])"
        )
    return float(v)


@lru_cache(maxsize=64)
def _base(path: str) -> Any:
    from atn_viz.io.scenario_file import load_scenario

    return load_scenario(Path(path))


@lru_cache(maxsize=64)
def _guideway(path: str) -> Any:
    from atn_viz.io.guideway_file import load_guideway

    return load_guideway(Path(path))


def scenario_for(base_path: str, params: dict[str, Any]) -> tuple[Any, Any]:
    """The base scenario with ``params`` applied (a fresh object; the cache is not touched)."""
    from atn_viz.dynamics.forces import WindGust

    scn, cg = _base(base_path)
    vehicle = scn.vehicle
    if "bogie_mass_kg" in params:
        vehicle = vehicle.replace(bogie_mass_kg=params["bogie_mass_kg"])
    if "cabin_mass_kg" in params:
        vehicle = vehicle.replace(cabin_mass_kg=params["cabin_mass_kg"])
    changes: dict[str, Any] = {"vehicle": vehicle}
    ctrl = scn.controller
    if ctrl is not None:
        if "bogie_poles" in params:
            p = params["bogie_poles"]
            ctrl = replace(ctrl, bogie_poles=(p, p))
        if "tilt_poles" in params:
            p = params["tilt_poles"]
            tilt = None if p == 0 else (p, p)
            ctrl = replace(
                ctrl, tilt_poles=tilt, tilt_preview_s=ctrl.tilt_preview_s if tilt else 0.0
            )
        changes["controller"] = ctrl
    elif "bogie_poles" in params or "tilt_poles" in params:
        raise InputError(
            "the base scenario is open loop: it has no poles to vary", base_path, "vary"
        )
    if "cruise_speed_mps" in params and isinstance(scn.profile, PlannedProfile):
        raise InputError(
            "the base scenario's profile is planned: vary its line_speed_mps instead",
            base_path,
            "vary.cruise_speed_mps",
        )
    if "cruise_speed_mps" in params:
        if scn.profile is None:
            raise InputError(
                "the base scenario has no [profile]", base_path, "vary.cruise_speed_mps"
            )
        changes["profile"] = replace(scn.profile, cruise_speed_mps=params["cruise_speed_mps"])
    if "gust_peak_N" in params or "gust_direction" in params:
        first = scn.winds[0] if scn.winds else WindGust(0.0, 20.0, 40.0, (0.0, 1.0, 0.0))
        peak = params.get("gust_peak_N", first.peak_N)
        direction = tuple(params.get("gust_direction", first.direction))
        changes["winds"] = (WindGust(peak, first.start_s, first.end_s, direction), *scn.winds[1:])
    if "guideway" in params:
        changes["guideway"] = _guideway(params["guideway"])
        cg = None
    limits = {k: params[k] for k in PLAN_LIMITS if k in params}
    if limits or ("guideway" in params and isinstance(scn.profile, PlannedProfile)):
        old = scn.profile
        new = _replanned(scn, changes.get("guideway", scn.guideway), limits, base_path)
        changes["profile"] = new
        if isinstance(old, PlannedProfile) and scn.duration_s == old.duration_s + old.settle_s:
            changes["duration_s"] = new.duration_s + new.settle_s  # the base rides it whole
    return replace(scn, **changes), cg


def _replanned(scn: Any, guideway: Any, limits: dict[str, float], base_path: str) -> Any:
    """The base scenario's planned profile planned again with ``limits`` on ``guideway``."""
    from atn_viz.planning.speed import SCENARIO_KEYS, plan_trip, profile_of, trip_of

    profile = scn.profile
    if not isinstance(profile, PlannedProfile):
        key = next(iter(limits), "guideway")
        raise InputError(
            'the base scenario has no [profile] kind = "planned" to plan again',
            base_path,
            f"vary.{key}",
        )
    trip = profile.trip
    criteria = replace(profile.criteria, **limits)
    to_s = (
        (trip.from_s_m + trip.distance_m) % guideway.length_m
        if guideway.closed
        else trip.from_s_m + trip.distance_m
    )
    stops = tuple(trip.from_s_m + d for d in trip.stops_m)
    new_trip = trip_of(
        guideway,
        trip.from_s_m,
        None if guideway.closed and trip.distance_m >= guideway.length_m - 1e-9 else to_s,
        stops,
        trip.dwell_s if stops else None,
        SCENARIO_KEYS,
    )
    return profile_of(plan_trip(guideway, new_trip, criteria))


def run_one(
    base_path: str, run_id: int, params: dict[str, Any], engine: str = "auto"
) -> dict[str, Any]:
    """One sweep run as a row; a run that fails (bad combination or diverged) is a row too."""
    from atn_viz.sim.runner import Simulation

    row: dict[str, Any] = {"run_id": run_id, **{k: _cell(v) for k, v in params.items()}}
    t0 = time.perf_counter()
    try:
        scn, cg = scenario_for(base_path, params)
        metrics = Simulation(scn, cg, engine=engine).run().metrics
    except InputError as exc:
        metrics = {"end_reason": f"failed: {exc.one_line()}"}
    except Exception as exc:  # one broken run must not end the sweep
        metrics = {"end_reason": f"failed: {type(exc).__name__}: {exc}"}
    flat = flat_metrics(metrics)
    for key in ROW_METRIC_KEYS:
        row[key] = flat.get(key)
    row["wall_s"] = time.perf_counter() - t0
    return row


def run_batch(
    base_path: str, runs: list[tuple[int, dict[str, Any]]], engine: str = "auto"
) -> list[dict[str, Any]]:
    """A batch of sweep runs as rows, in order: one task of a pool or of a Dask cluster.

    The runs share what does not change between them: the base scenario (read once per
    process), its guideway's tables (one :class:`~atn_viz.geometry.track.Track`, whose
    arrays every run's compiled model reads), the compiled code and the guideway's curve
    transitions; each run is integrated by ``engine`` (the compiled one where it applies)
    and its row made from the same outputs as a single run's (docs/scenarios.md,
    "Batches").
    """
    return [run_one(base_path, i, p, engine) for i, p in runs]


def batch_size(runs: int, workers: int) -> int:
    """Runs per task: at most :data:`BATCH_RUNS`, and at least eight tasks per worker so
    that the workers finish together."""
    return max(1, min(BATCH_RUNS, runs // (8 * max(1, workers))))


#: the most runs one task carries (a 1,000-run sweep on 2 workers: 63 tasks, 16 runs each)
BATCH_RUNS = 16


def _batches(
    todo: Iterator[tuple[int, dict[str, Any]]], size: int
) -> Iterator[list[tuple[int, dict[str, Any]]]]:
    """``todo`` in lists of ``size`` runs, drawn as they go."""
    while batch := list(itertools.islice(todo, size)):
        yield batch


def _cell(v: Any) -> Any:
    if isinstance(v, list):
        return " ".join(f"{x:g}" for x in v)
    if isinstance(v, str) and os.sep in v:
        return Path(v).name
    return v


def completed_ids(path: Path) -> set[int]:
    """Run ids already in an output file (CSV rows, or a parquet file's journal)."""
    journal = _journal(path)
    if not journal.is_file():
        return set()
    with journal.open(newline="") as f:
        return {
            int(r["run_id"])
            for r in csv.DictReader(f)
            if r.get("run_id", "").isdigit() and None not in r.values() and None not in r
        }


def _drop_partial_row(journal: Path) -> None:
    """Cut a row a killed sweep left half-written, so the next row starts on its own line."""
    if not journal.is_file():
        return
    data = journal.read_bytes()
    if data and not data.endswith(b"\n"):
        with journal.open("r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)


def _journal(path: Path) -> Path:
    """Where rows are appended as they finish: the CSV itself, or ``F.parquet.rows.csv``
    beside a parquet file until it is written (the resume journal)."""
    return path if path.suffix.lower() == ".csv" else path.with_name(path.name + ".rows.csv")


def _check_resumable(journal: Path, columns: list[str], out: Path) -> None:
    """``--resume`` appends only to this sweep's own rows: the header must be its columns."""
    with journal.open(newline="") as f:
        header = next(csv.reader(f), [])
    if header != columns:
        raise InputError(
            "has other columns than this sweep's rows, so it is not this sweep's output; "
            "give another --out, or drop --resume to start afresh",
            str(out),
            "--resume",
        )


def _parquet_to_journal(out: Path, journal: Path) -> None:
    """A finished parquet sweep kept no journal: its rows become the journal again."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    pacsv.write_csv(pq.read_table(out), journal)


def run_sweep(
    sweep: Sweep,
    out: Path,
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "auto",
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> int:
    """Run every combination not yet in ``out``; returns how many ran now.

    ``on_row`` sees each row as it is written (a live viewer plots them as they come).

    ``scheduler`` is a Dask distributed address (``tcp://host:port``), or None for a local
    pool of ``workers`` processes; ``engine`` as :class:`~atn_viz.sim.runner.Simulation`'s.
    Nothing is written before the output and the scheduler are known to be usable.
    """
    from atn_viz.io.output import output_target

    if out.suffix.lower() not in (".csv", ".parquet"):
        raise InputError("output must end in .csv or .parquet", str(out), "--out")
    inputs = [Path(sweep.source), sweep.base]
    out = output_target(out, inputs, "--out")
    journal = output_target(_journal(out), inputs, "--out")
    client = dask_client(scheduler) if scheduler is not None else None
    try:
        if resume and not journal.exists() and out.suffix.lower() == ".parquet" and out.exists():
            _parquet_to_journal(out, journal)
        if resume and journal.exists():
            _check_resumable(journal, sweep.columns, out)
            _drop_partial_row(journal)
        done = completed_ids(out) if resume else set()
        if not resume and journal.is_file():  # a device or a pipe is written through, kept
            journal.unlink()
        count = _run(sweep, journal, done, workers, client, progress, engine, on_row)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", str(journal), "--out") from None
    finally:
        if client is not None:
            client.close()
    if out.suffix.lower() == ".parquet":
        _to_parquet(journal, out)
        journal.unlink()
    return count


def _run(
    sweep: Sweep,
    journal: Path,
    done: set[int],
    workers: int,
    client: Any,
    progress: Callable[[int, int], None] | None,
    engine: str,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> int:
    """Append a row to ``journal`` for every run not in ``done``; returns how many."""
    total = sweep.size
    base = str(sweep.base)
    new_file = not journal.exists()
    count = 0
    # opened first: an output that cannot be written is refused before any run (or compile);
    # the runs are drawn as they go, never a list of a million combinations at once
    with journal.open("a", newline="") as f:
        todo = ((i, p) for i, p in sweep.runs() if i not in done)
        if total > len(done) and engine != "reference":
            # once here: forked workers start with it, others load it from the disk cache
            from atn_viz.sim.runner import warm_up_compiled

            warm_up_compiled()
        writer = csv.DictWriter(f, fieldnames=sweep.columns)
        if new_file:
            writer.writeheader()
            f.flush()

        def write(row: dict[str, Any]) -> None:
            nonlocal count
            writer.writerow(row)
            f.flush()
            count += 1
            if progress is not None:
                progress(len(done) + count, total)
            if on_row is not None:
                on_row(row)

        if client is not None:
            size = batch_size(total - len(done), _dask_workers(client))
            _run_dask(client, base, _batches(todo, size), write, engine)
        elif workers <= 1:
            for i, p in todo:
                write(run_one(base, i, p, engine))
        else:
            size = batch_size(total - len(done), workers)
            _run_pool(workers, base, _batches(todo, size), write, engine)
    return count


def _run_pool(
    workers: int,
    base: str,
    batches: Iterator[list[tuple[int, dict[str, Any]]]],
    write: Callable[[dict[str, Any]], None],
    engine: str,
) -> None:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    with ProcessPoolExecutor(max_workers=workers) as pool:
        pending = {
            pool.submit(run_batch, base, b, engine) for b in itertools.islice(batches, 2 * workers)
        }
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                for row in fut.result():
                    write(row)
                nxt = next(batches, None)
                if nxt is not None:
                    pending.add(pool.submit(run_batch, base, nxt, engine))


def dask_client(address: str) -> Any:
    """A client of the Dask scheduler at ``address``, or one line saying why not."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError(
            "Dask is not installed: pip install 'dask[distributed]'", key="--scheduler"
        ) from None
    try:
        return Client(address, timeout=10)
    except Exception as exc:  # a malformed address raises anything from ValueError on
        reason = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
        raise InputError(
            f"cannot reach the Dask scheduler ({reason})", address, "--scheduler"
        ) from None


def _dask_workers(client: Any) -> int:
    """How many worker threads the cluster has now (at least one)."""
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # a scheduler that cannot say: batches as for one worker
        return 1


def _run_dask(
    client: Any,
    base: str,
    batches: Iterator[list[tuple[int, dict[str, Any]]]],
    write: Callable[[dict[str, Any]], None],
    engine: str,
) -> None:
    from dask.distributed import as_completed

    futures = [client.submit(run_batch, base, b, engine, pure=False) for b in batches]
    for fut in as_completed(futures):
        for row in fut.result():
            write(row)


def _to_parquet(journal: Path, out: Path) -> None:
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    from atn_viz.io.output import write_atomically

    table = pacsv.read_csv(journal).sort_by("run_id")
    write_atomically(out, lambda p: pq.write_table(table, p), key="--out")


#: the metrics sweep rows can be ranked by (numbers describing the run)
RANK_METRICS = tuple(k for k in ROW_METRIC_KEYS if k not in ("end_reason", "wall_s"))


def check_rank_metric(metric: str) -> None:
    """``metric`` must be one of :data:`RANK_METRICS` (checked before a sweep starts)."""
    if metric not in RANK_METRICS:
        raise InputError(f"not a metric; one of {', '.join(RANK_METRICS)}", key="--by")


def ranked_rows(out: Path, metric: str, keep: int) -> list[tuple[str, dict[str, str]]]:
    """The ``keep`` best and ``keep`` worst finished rows of a sweep's output by ``metric``
    (lower is better), as ``(label, row)``; failed runs and blanks are left out."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    check_rank_metric(metric)
    table = pq.read_table(out) if out.suffix.lower() == ".parquet" else pacsv.read_csv(out)
    rows = [r for r in table.to_pylist() if isinstance(r.get(metric), int | float)]
    rows = [r for r in rows if not str(r.get("end_reason", "")).startswith("failed")]
    rows.sort(key=lambda r: float(r[metric]))
    best = rows[:keep]
    worst = [r for r in rows[::-1][:keep] if r not in best]
    return [(f"best {i + 1}: run {r['run_id']}", r) for i, r in enumerate(best)] + [
        (f"worst {i + 1}: run {r['run_id']}", r) for i, r in enumerate(worst)
    ]
