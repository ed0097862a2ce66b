"""The suspension study's figure (docs/studies.md, "Suspension"), matplotlib: the free pitch
hinge under the planned ride's braking, and what each joint's frequency does to the ride."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from atn_viz.sim.result import SimulationResult

#: the swept quantities drawn against frequency, relative to the rigid run's
PANELS = (
    ("max lateral force / rigid", "max_lateral_mps2"),
    ("max cabin tilt error / rigid", "max_tilt_error_rad"),
    ("max tracking error / rigid", "max_tracking_error_m"),
    ("ISO 2631 a_wk,z / rigid", "awk_z_mps2"),
    ("EN 12299 N_MV / rigid", "n_mv"),
)


def suspension_figure(
    data: dict[str, Any], braking: SimulationResult, path: Path, title: str = ""
) -> Path:
    """``data`` from :func:`~atn_viz.sim.suspension_study.suspension_study`; ``braking`` its
    free-pitch run, with the free-hanging angle as its series ``hanging_pitch_rad``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(12, 11))
    ax = axes[0, 0]
    t = braking.t_s
    ax.plot(t, np.degrees(braking["pitch_rad"]), label="pitch θ")
    ax.plot(
        t, np.degrees(braking["hanging_pitch_rad"]), ":", label="free hanging atan2(f_B·Sx, f_B·Az)"
    )
    ax.set_ylabel("pitch [deg]")
    ax.set_xlabel("t [s]")
    twin = ax.twinx()
    twin.plot(t, braking["s_ddot_mps2"], color="0.6", lw=0.8)
    twin.set_ylabel("s̈ [m/s²] (grey)")
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title("free pitch hinge, the planned ride", fontsize=10)
    rigid = data["rigid"]
    for ax, (label, key) in zip(axes.flat[1:], PANELS, strict=True):
        for joint, style in (("pitch", "o-"), ("roll", "s-"), ("bounce", "^-")):
            for ratio, alpha in ((0.02, 0.4), (0.7, 1.0)):
                rows = [
                    r for r in data["rows"] if r["joint"] == joint and r["damping_ratio"] == ratio
                ]
                f = [r["frequency_Hz"] for r in rows]
                y = [np.nan if r[key] is None else r[key] / rigid[key] for r in rows]
                ax.plot(f, y, style, alpha=alpha, label=f"{joint}, ζ = {ratio:g}")
        ax.axhline(1.1, color="k", lw=0.6, ls="--")
        ax.set_xscale("log")
        ax.set_xlabel("joint frequency [Hz]")
        ax.set_ylabel(label)
    axes[0, 1].legend(fontsize=7, ncol=2)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
