"""The sampled-data study's figure (docs/studies.md, "Sampled-data control"), matplotlib:
Table 16's rows against the controller's rate and the sensors' noise, relative to the
continuous run's, and the noisiest Kalman run's tilt beside the continuous one."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from atn_viz.sim.result import SimulationResult

#: what is drawn against rate and noise, relative to the continuous run's
PANELS = (
    ("max bogie jerk", "max_bogie_jerk_mps3"),
    ("max tilt jerk", "max_tilt_jerk_mps3"),
    ("max passenger lateral", "max_lateral_mps2"),
    ("max tilt error", "max_tilt_error_rad"),
    ("max bogie acceleration", "max_bogie_accel_mps2"),
    ("EN 12299 N_MV", "n_mv"),
)


def sampled_figure(
    data: dict[str, Any], runs: list[SimulationResult], path: Path, title: str = ""
) -> Path:
    """``data`` and ``runs`` from :func:`~atn_viz.sim.sampled_study.sampled_study`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    styles = ("o-", "s--")
    for st, style in zip(data["studies"], styles, strict=False):
        base = st["continuous"]
        poles = f"λ = {-st['bogie_poles'][0]:g}"
        rates = [r["rate_hz"] for r in st["rates"]]
        for label, key in PANELS:
            y = [_ratio(r[key], base[key]) for r in st["rates"]]
            axes[0, 0].plot(rates, y, style, label=f"{label}, {poles}")
        for est, ax in (("none", axes[0, 1]), ("kalman", axes[1, 0])):
            rows = [r for r in st["noise"] if r["estimator"] == est]
            levels = [r["noise_level"] for r in rows]
            for label, key in PANELS:
                ax.plot(
                    levels,
                    [_ratio(r[key], base[key]) for r in rows],
                    style,
                    label=f"{label}, {poles}",
                )
    axes[0, 0].set_xlabel("controller rate [Hz] (exact sensors, no delay)")
    axes[0, 1].set_xlabel("sensor noise [× encoder], 100 Hz, no estimator")
    axes[1, 0].set_xlabel("sensor noise [× encoder], 100 Hz, Kalman filter")
    for ax in (axes[0, 0], axes[0, 1], axes[1, 0]):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.axhline(1.0 + data["holds_within"], color="k", lw=0.7, ls="--")
        ax.set_ylabel("value / continuous run's")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=6, ncol=2)
    ax = axes[1, 1]
    if len(runs) >= 2:
        cont, noisy = runs[0], runs[1]
        ax.plot(cont.t_s, np.degrees(cont["q_rad"]), label="q, continuous")
        ax.plot(noisy.t_s, np.degrees(noisy["q_rad"]), lw=0.8, label="q, noisiest Kalman run")
        ax.plot(
            noisy.t_s, np.degrees(noisy["measured_q_rad"]), lw=0.4, alpha=0.5, label="q measured"
        )
        ax.plot(noisy.t_s, np.degrees(noisy["q_ref_rad"]), ":", color="0.3", label="q_ref")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("tilt [deg]")
        ax.legend(fontsize=8)
        ax.set_title(f"{data['studies'][0]['base']}: the tilt", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _ratio(value: float | None, base: float | None) -> float:
    if value is None or not base:
        return float("nan")
    return float(value) / float(base)
