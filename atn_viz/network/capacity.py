"""What a network can carry: ``atn-viz sweep`` over demand levels and fleet sizes on a network
(docs/network.md, "Capacity"). One ``operate`` run per combination, on local processes; each
finished run is one row of the output; ``--plot`` draws the capacity curve."""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from atn_viz.io.fields import Fields

#: the columns of a capacity sweep's rows
CAPACITY_COLUMNS = (
    "run_id",
    "vehicles",
    "trips_per_hour",
    "trips_requested",
    "trips_completed",
    "completed_per_hour",
    "wait_time_mean_s",
    "wait_time_p95_s",
    "trip_time_ratio_mean",
    "min_gap_ratio",
    "merge_delay_mean_s",
    "busiest_link_vehicles_per_hour",
    "vehicle_utilisation",
    "n_mv_mean",
    "bound_trips_per_hour",
    "served_share_of_bound",
    "emergency_brakings",
    "merge_stops",
    "dispatch",
    "wall_s",
)
MAX_RUNS = 400
#: below this share of requested trips served, the network is saturated
SERVED = 0.85


@dataclass(frozen=True)
class CapacitySweep:
    network: Path
    vehicles: list[int]
    rates: list[float]
    duration_s: float
    seed: int
    dispatch: str = "nearest"

    @property
    def runs(self) -> list[tuple[int, int, float]]:
        return [(i, n, r) for i, (n, r) in enumerate(itertools.product(self.vehicles, self.rates))]


def load_capacity_sweep(top: Fields, base: Path) -> CapacitySweep:
    """A sweep file whose ``base`` is a network: ``[vary] vehicles``, ``trips_per_hour``."""
    duration = top.take_float("duration_s", 3600.0, positive=True, maximum=86400.0)
    seed = top.take_float("seed", 1.0, nonnegative=True)
    from atn_viz.network.dispatch import POLICIES

    dispatch = top.take_str("dispatch", "nearest", choices=tuple(POLICIES))
    vary = top.take_table("vary", required=True)
    assert vary is not None
    vehicles = _list(vary, "vehicles", [10.0], whole=True)
    rates = _list(vary, "trips_per_hour", [120.0], whole=False)
    vary.done()
    top.done()
    sweep = CapacitySweep(base, [int(v) for v in vehicles], rates, duration, int(seed), dispatch)
    if len(sweep.runs) > MAX_RUNS:
        raise top.error("vary", f"{len(sweep.runs)} runs; at most {MAX_RUNS}")
    return sweep


def _list(vary: Fields, key: str, default: list[float], whole: bool) -> list[float]:
    raw = vary.data.get(key, default)
    vary._used.add(key)
    names: dict[int, str] = {}  # a range's values named by the ends they come from
    if isinstance(raw, dict):  # a range {from, to, steps}
        r = Fields(raw, vary.source, vary.path(key))
        lo, hi = r.take_float("from"), r.take_float("to")
        steps_raw = r.take_float("steps", minimum=1.0, maximum=100.0)
        if steps_raw != int(steps_raw):
            raise r.error("steps", f"expected a whole number, got {steps_raw:g}")
        steps = int(steps_raw)
        r.done()
        inner = [lo + (hi - lo) * k / (steps - 1) for k in range(1, steps - 1)]
        raw = [lo, *inner, hi] if steps > 1 else [lo]
        if whole:  # the ends as written, so a fraction there is refused, not rounded away
            raw = [raw[0], *(round(x) for x in raw[1:-1]), raw[-1]] if steps > 1 else raw
        names = {len(raw) - 1: f"{key}.to", 0: f"{key}.from"}  # one step: from
    if not isinstance(raw, list) or not raw:
        raise vary.error(key, "expected a non-empty list or a range {from, to, steps}")
    out = []
    for k, v in enumerate(raw):
        name = names.get(k, f"{key}[{k}]")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise vary.error(name, f"expected a number, got {v!r}")
        v = vary._check_number(name, v)  # NaN, infinite, beyond any float
        if whole and (v != int(v) or not 1 <= v <= 2000):
            raise vary.error(name, f"expected a whole number 1..2000, got {v!r}")
        if not whole and not 0 <= v <= 1e5:
            raise vary.error(name, f"expected 0 to 100000 trips an hour, got {v!r}")
        out.append(float(v))
    return out


def run_one(
    network: str,
    run_id: int,
    vehicles: int,
    rate: float,
    duration: float,
    seed: int,
    engine: str = "compiled",
    dispatch: str = "nearest",
) -> dict[str, Any]:
    """One combination (in a worker process); its ``bound`` for uniform demand."""
    from atn_viz.network.demand import shares
    from atn_viz.network.file import load_network
    from atn_viz.network.operate import Operation, operate, random_trips

    net = load_network(Path(network))
    out = operate(
        net,
        Operation.of(net, vehicles, duration, dispatch),
        random_trips(net, rate, duration, seed),
        engine=engine,
        pattern=shares(list(net.stations), None),
    )
    bound = out["bound"]["trips_per_hour"]
    served = out["trips_completed"] * 3600.0 / duration
    busiest = max((v["vehicles_per_hour"] for v in out["links"].values()), default=0.0)
    return {
        "run_id": run_id,
        "vehicles": vehicles,
        "trips_per_hour": rate,
        "trips_requested": out["trips_requested"],
        "trips_completed": out["trips_completed"],
        "completed_per_hour": served,
        "wait_time_mean_s": out["wait_time_mean_s"],
        "wait_time_p95_s": out["wait_time_p95_s"],
        "trip_time_ratio_mean": out["trip_time_ratio_mean"],
        "min_gap_ratio": out["min_gap_ratio"],
        "merge_delay_mean_s": out["merge_delay_mean_s"],
        "busiest_link_vehicles_per_hour": busiest,
        "vehicle_utilisation": out["vehicle_utilisation"],
        "n_mv_mean": (out["comfort"]["n_mv"] or {}).get("mean"),
        "bound_trips_per_hour": bound,
        "served_share_of_bound": served / bound if bound > 0 else None,
        "emergency_brakings": out["emergency_brakings"],
        "merge_stops": out["merge_stops"],
        "dispatch": dispatch,
        "wall_s": out["wall_s"],
    }


def run_capacity_sweep(
    sweep: CapacitySweep,
    out: Path,
    workers: int,
    progress: Any = None,
    scheduler: str | None = None,
    engine: str = "compiled",
) -> list[dict[str, Any]]:
    """Every combination, rows written to ``out`` (CSV) as they finish, sorted at the end;
    on local processes, or on the Dask scheduler at ``scheduler``."""
    args = [
        (str(sweep.network), i, n, r, sweep.duration_s, sweep.seed, engine, sweep.dispatch)
        for i, n, r in sweep.runs
    ]
    rows: list[dict[str, Any]] = []
    with Path(out).open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, CAPACITY_COLUMNS)
        w.writeheader()
        for row in _finished(args, workers, scheduler):
            rows.append(row)
            w.writerow(row)
            f.flush()
            if progress:
                progress(len(rows), len(args))
    rows.sort(key=lambda r: r["run_id"])
    return rows


def _finished(
    args: list[tuple[Any, ...]], workers: int, scheduler: str | None
) -> Iterator[dict[str, Any]]:
    """Each run's row as it finishes: here, on local processes, or on Dask."""
    if scheduler is not None:
        from dask.distributed import as_completed as dask_completed

        from atn_viz.sim.sweep import dask_client

        client = dask_client(scheduler)
        try:
            futures = [client.submit(run_one, *a, pure=False) for a in args]
            for fut in dask_completed(futures):
                yield fut.result()
        finally:
            client.close()
    elif workers <= 1:
        for a in args:
            yield run_one(*a)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for fut in as_completed([pool.submit(run_one, *a) for a in args]):
                yield fut.result()


def knee(rows: list[dict[str, Any]], vehicles: int) -> float | None:
    """The demand where the network saturates for a fleet: the first rate at which fewer
    than :data:`SERVED` of the requested trips are completed (``None`` if none; trips
    requested in a run's last minutes cannot all finish, hence not 100 %)."""
    for r in sorted(
        (r for r in rows if r["vehicles"] == vehicles), key=lambda r: r["trips_per_hour"]
    ):
        if r["trips_requested"] and r["trips_completed"] < SERVED * r["trips_requested"]:
            return float(r["trips_per_hour"])
    return None


def plot_capacity(rows: list[dict[str, Any]], path: Path, title: str) -> None:
    """Wait time, trips carried and the busiest link's flow against demand, a curve per
    fleet size, with each fleet's knee (dotted) and its capacity bound (dashed) marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax3, ax2) = plt.subplots(1, 3, figsize=(15, 4.2), dpi=130)
    for n in sorted({r["vehicles"] for r in rows}):
        mine = sorted((r for r in rows if r["vehicles"] == n), key=lambda r: r["trips_per_hour"])
        x = [r["trips_per_hour"] for r in mine]
        wait = [
            r["wait_time_mean_s"] if r["wait_time_mean_s"] is not None else math.nan for r in mine
        ]
        flow = [r["busiest_link_vehicles_per_hour"] for r in mine]
        (line,) = ax1.plot(x, wait, marker="o", label=f"{n} vehicles")
        colour = line.get_color()
        ax2.plot(x, flow, marker="o", color=colour, label=f"{n} vehicles")
        ax3.plot(x, [r["completed_per_hour"] for r in mine], marker="o", color=colour)
        bound = mine[0].get("bound_trips_per_hour")
        if bound is not None:
            for ax in (ax1, ax3):
                ax.axvline(bound, color=colour, ls="--", lw=1)
            ax3.axhline(bound, color=colour, ls="--", lw=1, label=f"bound, {n} vehicles")
        k = knee(rows, n)
        if k is not None:
            ax1.axvline(k, color=colour, ls=":", lw=1)
    ax1.set_xlabel("demand [trips/h]")
    ax1.set_ylabel("mean wait [s]")
    ax1.set_title(f"wait (dotted: the knee, < {SERVED:.0%} served; dashed: the bound)")
    ax3.set_xlabel("demand [trips/h]")
    ax3.set_ylabel("carried [trips/h]")
    ax3.set_title("trips carried against the bound (dashed)")
    ax2.set_xlabel("demand [trips/h]")
    ax2.set_ylabel("busiest link [vehicles/h]")
    ax2.set_title("link flow")
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(Path(path), format="png")
    plt.close(fig)
