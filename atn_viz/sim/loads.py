"""The loads a simulated vehicle puts on the beam, carried to the columns (``atn-viz loads``,
docs/site.md, "Loads"): the run's forces on the beam, then the site's influence lines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atn_viz.dynamics.forces import wind_series
from atn_viz.errors import InputError
from atn_viz.scenario import Scenario
from atn_viz.sim.result import SimulationResult
from atn_viz.site.columns import Column, columns_at, place_columns
from atn_viz.site.loads import ColumnLoads, column_loads, influence_lines
from atn_viz.site.model import Site

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BeamLoads:
    """The forces on the beam at the bogie, each shape (n,), N: ``vertical_N`` downward
    along ``−Sz``, ``lateral_N`` along ``Sy`` (left), and the vertical load of the vehicle
    standing still at the same place."""

    t_s: Array
    s_m: Array
    vertical_N: Array
    lateral_N: Array
    static_vertical_N: Array


def beam_loads(result: SimulationResult, scenario: Scenario) -> BeamLoads:
    """The vehicle's force on the beam, ``F_W − m_B f_B − m_C f_C`` with ``f = a − g⃗``
    (the specific forces of bogie and cabin) and ``F_W`` the wind on the cabin; the
    propulsion is along ``Sx`` and leaves the vertical and lateral loads alone.

    ``f_B = s̈ Sx + ṡ² (k × Sx) + g ẑ`` (``k × Sx = k_z Sy − k_y Sz``); the cabin's comes
    from the run's ``longitudinal/lateral/vertical_mps2`` in the arm's frame ``Ax, Ay, Az``.
    Standing still, ``f = g ẑ`` for both: ``(m_B + m_C) g Sz_z`` downward.
    """
    g = scenario.guideway
    v = scenario.vehicle
    series = result.series
    t = series["t_s"]
    s = series["s_m"]
    fr = g.evaluate(g.wrap(s) if g.closed else np.clip(s, 0.0, g.length_m))
    Sx, Sy, Sz = fr.R[:, 0], fr.R[:, 1], fr.R[:, 2]
    k = fr.k_1pm
    s_dot, s_dd = series["s_dot_mps"], series["s_ddot_mps2"]
    grav = v.gravity_mps2
    z = np.array([0.0, 0.0, 1.0])
    f_B = (
        s_dd[:, None] * Sx
        + (s_dot**2)[:, None] * (k[:, 2:3] * Sy - k[:, 1:2] * Sz)
        + grav * z[None, :]
    )
    q = series["q_rad"]
    Ay = np.cos(q)[:, None] * Sy + np.sin(q)[:, None] * Sz
    Az = -np.sin(q)[:, None] * Sy + np.cos(q)[:, None] * Sz
    f_C = (
        series["longitudinal_mps2"][:, None] * Sx
        + series["lateral_mps2"][:, None] * Ay
        + series["vertical_mps2"][:, None] * Az
    )
    wind = wind_series(scenario.winds, t).T  # (n, 3), world
    on_beam = wind - v.bogie_mass_kg * f_B - v.cabin_mass_kg * f_C
    vertical = -np.einsum("ni,ni->n", on_beam, Sz)
    lateral = np.einsum("ni,ni->n", on_beam, Sy)
    static = (v.bogie_mass_kg + v.cabin_mass_kg) * grav * Sz[:, 2]
    return BeamLoads(t, np.asarray(g.wrap(s) if g.closed else s), vertical, lateral, static)


@dataclass(frozen=True)
class LoadsReport:
    """What ``atn-viz loads`` prints: per column, and the histories behind it."""

    columns: list[Column]
    loads: list[ColumnLoads]
    beam: BeamLoads
    vertical_N: Array  # (columns, n) reaction histories
    lateral_N: Array
    solver: str


def column_loads_of(
    result: SimulationResult, scenario: Scenario, site: Site, solver: str = "pynite"
) -> LoadsReport:
    """The largest reactions at each column of ``site`` as the run's vehicle passes."""
    g = scenario.guideway
    spec = site.columns
    try:
        column_s = place_columns(g, spec, site.zones, site.terrain)
    except InputError as exc:
        raise exc.located(g.source) from None
    columns = columns_at(g, site.terrain, column_s, spec.beam_depth_m)
    beam = beam_loads(result, scenario)
    closed = g.length_m if g.closed else None
    starts = column_s
    span_of = np.searchsorted(starts, beam.s_m, "right") - 1
    if closed is not None:
        span_of = np.mod(span_of, len(starts))
    n_spans = len(starts) if closed is not None else len(starts) - 1
    loaded = np.unique(np.clip(span_of, 0, n_spans - 1))
    lines = influence_lines(column_s, spec, closed, loaded, solver)
    stations = np.array([c.station_m for c in columns])
    heights = np.array([c.height_m for c in columns])
    loads, vertical, lateral = column_loads(
        lines, beam.s_m, beam.vertical_N, beam.lateral_N, beam.static_vertical_N, stations, heights
    )
    return LoadsReport(columns, loads, beam, vertical, lateral, solver)
