"""Regenerate the README's figures: ``python docs/make_figures.py`` (needs matplotlib)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from atn_viz.geometry.comfort import tilt_setpoint
from atn_viz.io.guideway_file import load_guideway

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "images"


def demo_loop_figure() -> Path:
    g = load_guideway(ROOT / "guideways" / "demo_loop.toml")
    s = np.linspace(0.0, g.length_m, 8000)
    fr = g.evaluate(s)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.1, 1]})
    pts = fr.position_m
    sc = ax1.scatter(pts[:, 0], pts[:, 1], c=fr.curvature_1pm * 1000, s=2, cmap="viridis")
    xy = np.array([p.position_m[:2] for p in g.points])
    ax1.plot(*np.vstack([xy, xy[:1]]).T, "--", color="0.6", lw=0.8)
    for i, (x, y) in enumerate(xy):
        ax1.annotate(f"PI {i}", (x, y), fontsize=8, color="0.3")
    ax1.set_aspect("equal")
    ax1.set_xlabel("x [m]")
    ax1.set_ylabel("y [m]")
    ax1.set_title(f"{g.name}: plan, {g.length_m:.0f} m")
    fig.colorbar(sc, ax=ax1, label="curvature [1/1000 m]", shrink=0.8)
    ax2.plot(s, pts[:, 2], color="tab:blue")
    ax2.set_xlabel("s [m]")
    ax2.set_ylabel("elevation z [m]", color="tab:blue")
    ax3 = ax2.twinx()
    ax3.plot(s, np.degrees(tilt_setpoint(fr, 12.0, 9.8)), color="tab:red", lw=0.9)
    ax3.set_ylabel("tilt setpoint at 12 m/s [deg]", color="tab:red")
    ax2.set_title("profile and required cabin tilt")
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "demo_loop.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def demo_site_figure() -> Path:
    """The profile sheet of the demo loop on its site (docs/site.md)."""
    from atn_viz.site.checks import check_site, site_of
    from atn_viz.viz.profile_sheet import profile_sheet

    g = load_guideway(ROOT / "guideways" / "demo_site.toml")
    site = site_of(g)
    assert site is not None
    return profile_sheet(g, site, check_site(g, site), OUT / "demo_site_profile.png")


if __name__ == "__main__":
    print(demo_loop_figure())
    print(demo_site_figure())
