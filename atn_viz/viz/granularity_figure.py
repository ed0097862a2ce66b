"""The granularity study's figure: each error against the survey spacing (matplotlib)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

#: (title, value of a case, tolerance key or None) per panel
PANELS = (
    ("position |Δr| [m]", lambda c, r0: c["max_position_error_m"], None),
    ("unit vectors 1 − |Ŝ·S|", lambda c, r0: c["max_unit_vector_error"], "unit_vector"),
    ("curvature |Δκ| [1/m]", lambda c, r0: c["max_curvature_error_1pm"], "curvature_1pm"),
    (
        "ride: |Δ tracking error| [m]",
        lambda c, r0: abs(c["max_tracking_error_m"] - r0["max_tracking_error_m"]),
        "tracking_m",
    ),
    (
        "ride: |Δ lateral| / lateral (exact)",
        lambda c, r0: abs(c["max_lateral_mps2"] - r0["max_lateral_mps2"]) / r0["max_lateral_mps2"],
        "comfort_share",
    ),
)
#: a line style per method
STYLES = {"quintic": "o-", "cubic": "s--", "fit": "^:"}


def granularity_figure(data: dict[str, Any], path: Path, title: str = "") -> Path:
    """Five panels (position, unit vectors, curvature, tracking, comfort) against spacing,
    log–log; colour by guideway, style by method; the tolerance dashed where there is one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(12, 11))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    guideways = list(dict.fromkeys(c["guideway"] for c in data["cases"]))
    floor = 1e-17  # an error of exactly 0 drawn at the foot of the log axis
    for ax, (label, value, tol) in zip(axes.flat, PANELS, strict=False):
        for i, g in enumerate(guideways):
            r0 = data["exact_rides"][g]
            for method, style in STYLES.items():
                mine = [c for c in data["cases"] if c["guideway"] == g and c["method"] == method]
                mine = [c for c in mine if "error" not in c]
                if not mine:
                    continue
                h = [c["spacing_m"] for c in mine]
                y = np.maximum([value(c, r0) for c in mine], floor)
                ax.loglog(
                    h,
                    y,
                    style,
                    color=colours[i % len(colours)],
                    ms=4,
                    lw=1,
                    label=f"{g}, {method}",
                )
        if tol is not None:
            ax.axhline(data["tolerances"][tol], color="k", ls="--", lw=0.8)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("survey spacing [m]", fontsize=8)
        ax.grid(alpha=0.3, which="both")
    legend_ax = axes.flat[-1]
    handles, labels = axes.flat[0].get_legend_handles_labels()
    legend_ax.axis("off")
    legend_ax.legend(handles, labels, fontsize=8, loc="center", ncol=2)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
