"""PNG figures of controlled runs in the manner of the thesis's Figures 44–50 (matplotlib)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from atn_viz.sim.result import SimulationResult

#: (series, scale, label) per panel; several series share a panel
PANELS = (
    ("tracking error s_ref − s [m]", (("tracking_error_m", 1.0, ""),)),
    (
        "tilt q (solid), setpoint q_ref (dotted) [deg]",
        (("q_rad", 180 / np.pi, ""), ("q_ref_rad", 180 / np.pi, ":")),
    ),
    ("bogie acceleration s̈ [m/s²]", (("s_ddot_mps2", 1.0, ""),)),
    ("bogie jerk [m/s³]", (("jerk_mps3", 1.0, ""),)),
    ("tilt acceleration l_c q̈ [m/s²]", (("tilt_accel_mps2", 1.0, ""),)),
    (
        "reactions RH (solid), RV − g (dotted) [m/s²]",
        (("horizontal_reaction_mps2", 1.0, ""), ("vertical_reaction_mps2", 1.0, ":")),
    ),
    ("bogie power [kW]", (("P_bogie_W", 1e-3, ""),)),
    ("tilt power [W]", (("P_tilt_W", 1.0, ""),)),
)


def controlled_figure(
    results: Sequence[SimulationResult], labels: Sequence[str], path: Path, title: str = ""
) -> Path:
    """States, errors, acceleration and jerk, reactions and power over time, all runs per axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 2, figsize=(12, 11), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (ylabel, series) in zip(axes.flat, PANELS, strict=True):
        for i, (r, label) in enumerate(zip(results, labels, strict=True)):
            for key, scale, style in series:
                y = r[key] * scale
                if key == "vertical_reaction_mps2":
                    y = y - 9.8
                ax.plot(
                    r.t_s,
                    y,
                    style or "-",
                    color=colours[i % len(colours)],
                    lw=0.9,
                    label=label if not style else None,
                )
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
