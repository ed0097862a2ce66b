"""A plan as text, as the ``plan --csv`` table and as the ``plan --plot`` figure
(docs/formats.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from atn_viz.planning.kernel import CEILINGS
from atn_viz.planning.speed import Plan

#: ``plan --csv`` columns, in order
PLAN_CSV_COLUMNS = ("s_m", "t_s", "v_mps", "a_mps2", "jerk_mps3", "binding")
#: a colour per limit in the figure
COLOURS = {
    "line_speed": "0.55",
    "tilt": "tab:blue",
    "lateral_accel": "tab:cyan",
    "vertical_accel": "tab:green",
    "lateral_jerk": "tab:orange",
    "roll_rate": "tab:purple",
    "max_accel": "tab:red",
    "max_decel": "tab:brown",
    "max_jerk": "tab:pink",
}


def format_plan(plan: Plan) -> str:
    """What ``atn-viz plan`` prints: the trip, its time against the bounds, the losses."""
    d = plan.as_dict()
    single = d["single_speed"]
    lines = [
        f"{plan.guideway.name}: {plan.trip.distance_m:.1f} m from s = {plan.trip.from_s_m:g} m"
        + (
            f", {len(plan.trip.stops_m)} stop(s) of {plan.trip.dwell_s:g} s"
            if plan.trip.stops_m
            else ""
        ),
        f"trip time {d['trip_time_s']:.2f} s (jerk-free bound {d['jerk_free_time_s']:.2f} s, "
        f"+{d['jerk_cost_pct']:.2f} % for the jerk limit); top speed {d['max_speed_mps']:.2f} m/s",
        f"one cruise speed for the same limits: {single['speed_mps']:.2f} m/s, "
        f"{single['trip_time_s']:.2f} s ({d['speedup_pct']:.1f} % slower)",
    ]
    losses = sorted(d["losses"], key=lambda x: -x["time_lost_s"])
    if losses:
        lines.append("time lost against line speed, largest first:")
        lines.append(
            f"  {'from s [m]':>11} {'to s [m]':>10} {'lost [s]':>9} {'min v [m/s]':>12}  limits"
        )
        for x in losses[:12]:
            lines.append(
                f"  {x['from_s_m']:11.1f} {x['to_s_m']:10.1f} {x['time_lost_s']:9.2f} "
                f"{x['min_speed_mps']:12.2f}  {', '.join(x['limits']) or '-'}"
            )
        if len(losses) > 12:
            lines.append(f"  … {len(losses) - 12} more (--json lists all)")
    return "\n".join(lines)


def write_plan_csv(plan: Plan, path: Path) -> int:
    """The ``plan --csv`` table, one row per station; returns the row count."""
    rows = [",".join(PLAN_CSV_COLUMNS)]
    for s, t, v, a, j, b in zip(
        plan.s_m, plan.t_s, plan.v_mps, plan.a_mps2, plan.jerk_mps3, plan.binding, strict=True
    ):
        rows.append(f"{s:.6f},{t:.6f},{v:.6f},{a:.6f},{j:.6f},{b}")
    Path(path).write_text("\n".join(rows) + "\n", encoding="utf-8")
    return len(rows) - 1


def plot_plan(plan: Plan, path: Path) -> None:
    """Speed against distance along the trip, every limit's constant-speed ceiling drawn
    thin, the stretches where a limit binds drawn thick in its colour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d, v = plan.d_m, plan.v_mps
    line = plan.criteria.line_speed_mps
    fig, ax = plt.subplots(figsize=(11, 4.8), dpi=130)
    for name, ceiling in plan.ceilings().items():
        shown = (
            np.where(ceiling < line * (1 - 1e-6), ceiling, np.nan)
            if name != "line_speed"
            else ceiling
        )
        ax.plot(d, shown, color=COLOURS[name], lw=1.2, ls="--", zorder=4, label=f"{name} ceiling")
    ax.plot(d, v, color="black", lw=1.4, label="planned speed")
    names = np.array(plan.binding)
    for name in (*CEILINGS, "max_accel", "max_decel", "max_jerk"):
        mask = names == name
        if name == "line_speed" or not mask.any():
            continue
        ax.plot(d, np.where(mask, v, np.nan), color=COLOURS[name], lw=3.2, label=f"bound by {name}")
    for stop in plan.trip.stops_m:
        ax.axvline(stop, color="0.3", lw=0.8, ls=":")
    ax.set_xlim(0, plan.trip.distance_m)
    ax.set_ylim(0, line * 1.25)
    ax.set_xlabel(f"distance along the trip [m] (from station {plan.trip.from_s_m:g} m)")
    ax.set_ylabel("speed [m/s]")
    ax.set_title(
        f"{plan.guideway.name}: planned speed, {plan.trip_time_s:.1f} s "
        f"(one cruise speed: {plan.single_speed()['trip_time_s']:.1f} s)"
    )
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", ncol=4, fontsize=7, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(Path(path), format="png")
    plt.close(fig)
