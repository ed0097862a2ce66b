"""A simulation result as a rerun recording (``.rrd``) that explains itself.

3D under ``world/`` (+z up): the guideway centreline and beam, station labels, the vehicle
posed each sample (``world/vehicle`` follows the guideway frame, ``world/vehicle/cabin``
swings by the tilt angle, and with a suspension by the cabin's own roll and pitch, its body
moving down the hanger by the bounce), force arrows and the reference position. Time series under
``plots/`` on the ``sim_time`` timeline, the metrics and the scenario file as text under
``run/``, and a blueprint that opens on the 3D view following the vehicle. Everything
time-varying goes in with ``send_columns``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.frames import quaternions_xyzw
from atn_viz.geometry.stations import wrap_station, wrap_stations
from atn_viz.io.mesh import BeamSection, beam_arrays, box_arrays, vertex_normals
from atn_viz.io.stations import station_grid
from atn_viz.scenario import Scenario
from atn_viz.sim.result import SimulationResult, flat_metrics
from atn_viz.viz.scene import cabin_quaternions_xyzw

if TYPE_CHECKING:
    from atn_viz.dynamics.vehicle import Suspension
    from atn_viz.geometry.guideway import Guideway

Array = NDArray[np.float64]

APPLICATION_ID = "atn-viz"
TIMELINE = "sim_time"

#: (entity path, series key, scale, name, colour) of every time series in ``plots/``
SERIES: tuple[tuple[str, str, float, str, tuple[int, int, int]], ...] = (
    ("plots/bogie/s", "s_m", 1.0, "s [m]", (31, 119, 180)),
    ("plots/bogie/s_ref", "s_ref_m", 1.0, "s_ref [m]", (160, 160, 160)),
    ("plots/bogie/tracking_error", "tracking_error_m", 1.0, "s_ref − s [m]", (214, 39, 40)),
    ("plots/bogie/s_dot", "s_dot_mps", 1.0, "ṡ [m/s]", (44, 160, 44)),
    ("plots/bogie/s_dot_ref", "s_dot_ref_mps", 1.0, "ṡ_ref (plan) [m/s]", (160, 160, 160)),
    ("plots/bogie/s_ddot", "s_ddot_mps2", 1.0, "s̈ [m/s²]", (255, 127, 14)),
    ("plots/bogie/jerk", "jerk_mps3", 1.0, "jerk [m/s³]", (148, 103, 189)),
    ("plots/cabin/q", "q_rad", 180.0 / np.pi, "q [deg]", (31, 119, 180)),
    ("plots/cabin/q_ref", "q_ref_rad", 180.0 / np.pi, "q_ref [deg]", (160, 160, 160)),
    ("plots/cabin/q_dot", "q_dot_radps", 180.0 / np.pi, "q̇ [deg/s]", (44, 160, 44)),
    ("plots/forces/F_P", "F_P_N", 1.0, "F_P [N]", (31, 119, 180)),
    ("plots/forces/T_A", "T_A_Nm", 1.0, "T_A [N·m]", (214, 39, 40)),
    ("plots/forces/P_bogie", "P_bogie_W", 1e-3, "P_bogie [kW]", (255, 127, 14)),
    ("plots/forces/P_tilt", "P_tilt_W", 1.0, "P_tilt [W]", (148, 103, 189)),
    ("plots/comfort/lateral", "lateral_mps2", 1.0, "lateral [m/s²]", (214, 39, 40)),
    ("plots/comfort/vertical", "vertical_mps2", 1.0, "vertical [m/s²]", (31, 119, 180)),
    ("plots/comfort/longitudinal", "longitudinal_mps2", 1.0, "longitudinal [m/s²]", (44, 160, 44)),
    ("plots/comfort/iso2631/x_Wd", "weighted_x_Wd_mps2", 1.0, "x Wd [m/s²]", (44, 160, 44)),
    ("plots/comfort/iso2631/y_Wd", "weighted_y_Wd_mps2", 1.0, "y Wd [m/s²]", (214, 39, 40)),
    ("plots/comfort/iso2631/z_Wk", "weighted_z_Wk_mps2", 1.0, "z Wk [m/s²]", (31, 119, 180)),
    ("plots/comfort/iso2631/z_Wf", "weighted_z_Wf_mps2", 1.0, "z Wf [m/s²]", (148, 103, 189)),
    ("plots/energy/energy", "energy_J", 1e-3, "energy [kJ]", (127, 127, 127)),
)

_DEG = 180.0 / np.pi
#: the suspension's series (docs/model.md, "Suspension"), as :data:`SERIES`, each recorded
#: only when its joint is in the run's vehicle (named by :class:`Suspension`'s property)
SUSPENSION_SERIES: tuple[tuple[str, str, float, str, tuple[int, int, int], str], ...] = (
    ("plots/cabin/pitch", "pitch_rad", _DEG, "pitch θ [deg]", (214, 39, 40), "pitch"),
    ("plots/cabin/pitch_dot", "pitch_dot_radps", _DEG, "θ̇ [deg/s]", (255, 127, 14), "pitch"),
    ("plots/cabin/bounce", "bounce_m", 1e3, "bounce b [mm]", (148, 103, 189), "bounce"),
    ("plots/cabin/roll", "cabin_roll_rad", _DEG, "cabin roll φ [deg]", (23, 190, 207), "roll"),
)


#: what a sampled controller saw (docs/model.md, "Sampled-data control"), as :data:`SERIES`,
#: beside the true series in the same plots; recorded only for a sampled controller
CONTROLLER_SERIES: tuple[tuple[str, str, float, str, tuple[int, int, int]], ...] = (
    ("plots/bogie/s_measured", "measured_s_m", 1.0, "s measured [m]", (255, 152, 150)),
    ("plots/bogie/s_estimated", "estimated_s_m", 1.0, "s estimated [m]", (23, 190, 207)),
    ("plots/bogie/s_dot_measured", "measured_s_dot_mps", 1.0, "ṡ measured [m/s]", (255, 152, 150)),
    (
        "plots/bogie/s_dot_estimated",
        "estimated_s_dot_mps",
        1.0,
        "ṡ estimated [m/s]",
        (23, 190, 207),
    ),
    ("plots/cabin/q_measured", "measured_q_rad", _DEG, "q measured [deg]", (255, 152, 150)),
    ("plots/cabin/q_estimated", "estimated_q_rad", _DEG, "q estimated [deg]", (23, 190, 207)),
    (
        "plots/cabin/q_dot_measured",
        "measured_q_dot_radps",
        _DEG,
        "q̇ measured [deg/s]",
        (255, 152, 150),
    ),
    (
        "plots/cabin/q_dot_estimated",
        "estimated_q_dot_radps",
        _DEG,
        "q̇ estimated [deg/s]",
        (23, 190, 207),
    ),
)


def series_of(
    suspension: Suspension | None, sampled: bool = False
) -> list[tuple[str, str, float, str, Any]]:
    """Every time series a run with ``suspension`` records: :data:`SERIES`, then the
    suspension's joints' (a rigid run: :data:`SERIES` alone), then a sampled controller's
    readings and estimates (:data:`CONTROLLER_SERIES`)."""
    extra = [
        row[:5]
        for row in SUSPENSION_SERIES
        if suspension is not None and getattr(suspension, row[5])
    ]
    return [*SERIES, *extra, *(CONTROLLER_SERIES if sampled else ())]


#: arrow lengths per unit: metres per newton for forces, per m/s² for the specific force
FORCE_SCALE_M_PER_N = 1.0 / 200.0
SPECIFIC_FORCE_SCALE = 0.25
#: the 3D scene (vehicle, arrows, reference) is recorded at most this often; plots at every
#: sample of the run (docs/formats.md, "Recordings")
SCENE_RATE_HZ = 50.0


def blueprint(
    eye: tuple[Array, Array] | None = None,
    duration_s: float | None = None,
    suspension: Suspension | None = None,
    sampled: bool = False,
) -> Any:
    """The 3D view large, plot panels beside it, the camera following the vehicle.

    ``eye`` is the camera's first ``(position, look_target)`` in world coordinates; the
    plots' time axes open on ``[0, duration_s]`` (the whole run), not around the cursor.
    With a ``suspension`` the tilt's tabs gain its joints' series; ``sampled``: the
    position, speed, tilt and tilt-rate plots show what the controller measured and
    estimated beside the true series.
    """
    import rerun.blueprint as rrb

    axis = None
    if duration_s is not None:
        whole = rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
            end=rrb.TimeRangeBoundary.absolute(seconds=float(duration_s)),
        )
        axis = rrb.archetypes.TimeAxis(view_range=whole)

    def series(name: str, origin: str, *names: str) -> Any:
        return rrb.TimeSeriesView(
            origin=origin, name=name, contents=[f"+ $origin/{n}" for n in names], axis_x=axis
        )

    seen = ("_measured", "_estimated") if sampled else ()

    def beside(name: str) -> tuple[str, ...]:
        return (name, *(name + w for w in seen))

    plots = rrb.Vertical(
        rrb.Tabs(
            series("position s, s_ref", "plots/bogie", *beside("s"), "s_ref"),
            series("tracking error", "plots/bogie", "tracking_error"),
            *(
                [series("speed: true, measured, estimated", "plots/bogie", *beside("s_dot"))]
                if sampled
                else []
            ),
        ),
        series("speed, acceleration, jerk", "plots/bogie", "s_dot", "s_dot_ref", "s_ddot", "jerk"),
        rrb.Tabs(
            series("tilt q, q_ref [deg]", "plots/cabin", *beside("q"), "q_ref"),
            series("tilt rate", "plots/cabin", *beside("q_dot")),
            *_suspension_views(series, suspension),
        ),
        rrb.Tabs(
            series("passenger specific force", "plots/comfort", "lateral", "longitudinal"),
            series("vertical", "plots/comfort", "vertical"),
            series("ISO 2631 weighted", "plots/comfort/iso2631", "x_Wd", "y_Wd", "z_Wk", "z_Wf"),
        ),
        rrb.Tabs(
            series("propulsion force", "plots/forces", "F_P"),
            series("tilt torque", "plots/forces", "T_A"),
            series("power", "plots/forces", "P_bogie", "P_tilt"),
            rrb.TimeSeriesView(origin="plots/energy", name="energy", axis_x=axis),
        ),
        rrb.Tabs(
            rrb.TextDocumentView(origin="run/metrics", name="metrics"),
            rrb.TextDocumentView(origin="run/scenario", name="scenario"),
        ),
    )
    controls = rrb.EyeControls3D(tracking_entity="world/vehicle")
    if eye is not None:
        controls = rrb.EyeControls3D(
            position=eye[0], look_target=eye[1], tracking_entity="world/vehicle"
        )
    view3d = rrb.Spatial3DView(origin="world", name="guideway and vehicle", eye_controls=controls)
    return rrb.Blueprint(
        rrb.Horizontal(view3d, plots, column_shares=[3, 2]),
        rrb.TimePanel(state="expanded", timeline=TIMELINE, play_state="playing", loop_mode="all"),
        collapse_panels=True,
    )


def _suspension_views(series: Any, suspension: Suspension | None) -> list[Any]:
    """The suspension's plot tabs: pitch, bounce, the cabin's roll beside the actuator's."""
    if suspension is None:
        return []
    views = []
    if suspension.pitch:
        views.append(series("pitch θ [deg]", "plots/cabin", "pitch", "pitch_dot"))
    if suspension.bounce:
        views.append(series("bounce [mm]", "plots/cabin", "bounce"))
    if suspension.roll:
        views.append(series("cabin roll φ, actuator q [deg]", "plots/cabin", "roll", "q"))
    return views


def log_result(rec: Any, result: SimulationResult, scenario: Scenario) -> None:
    """Log a run into ``rec`` (static guideway and vehicle shapes, then every sample)."""
    log_scene(rec, scenario)
    log_samples(rec, result, scenario)
    log_text(rec, result, scenario)


class GuidewayScene(NamedTuple):
    """The guideway's static shapes in a recording (world coordinates, metres)."""

    centreline_m: Array
    beam_vertices_m: Array
    beam_faces: NDArray[np.int64]
    beam_normals: Array
    labels_m: Array
    labels: list[str]


#: the shapes of the last few guideways recorded, with the layout, closure and frame they
#: were built from (layouts never change once built): a process that records runs on one
#: guideway again and again (the editor, a sweep keeping runs, a run streamed to a viewer
#: and a file at once) sweeps its beam once
_SCENES: list[tuple[object, bool, str, GuidewayScene]] = []
_SCENES_KEPT = 4


def guideway_scene(g: Guideway) -> GuidewayScene:
    """Centreline every metre and at the joints, the beam's mesh, a label every 50 m."""
    for k, (layout, closed, frame, scene) in enumerate(_SCENES):
        if layout is g.layout and closed == g.closed and frame == g.frame:
            _SCENES.insert(0, _SCENES.pop(k))  # the most recently used first
            return scene
    fr = g.evaluate(station_grid(g, 1.0))
    vertices, faces = beam_arrays(g, BeamSection())
    marks = np.arange(0.0, g.length_m + 1e-9, 50.0)
    mf = g.evaluate(marks)
    scene = GuidewayScene(
        fr.position_m,
        vertices,
        faces,
        vertex_normals(vertices, faces),
        mf.position_m + 1.4 * mf.R[:, 2],
        [f"{x:.0f} m" for x in marks],
    )
    for a in (scene.centreline_m, vertices, faces, scene.beam_normals, scene.labels_m):
        a.flags.writeable = False  # shared by every recording of this guideway
    _SCENES.insert(0, (g.layout, g.closed, g.frame, scene))
    del _SCENES[_SCENES_KEPT:]
    return scene


def log_scene(rec: Any, scenario: Scenario) -> None:
    """The static part: guideway centreline, beam, station labels, the vehicle's shapes."""
    import rerun as rr

    l_c = scenario.vehicle.arm_length_m
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    # the guideway: centreline, beam, station labels every 50 m
    scene = guideway_scene(scenario.guideway)
    rec.log(
        "world/guideway/centreline",
        rr.LineStrips3D([scene.centreline_m], colors=[(90, 90, 90)]),
        static=True,
    )
    rec.log(
        "world/guideway/beam",
        rr.Mesh3D(
            vertex_positions=scene.beam_vertices_m,
            triangle_indices=scene.beam_faces,
            vertex_normals=scene.beam_normals,
            albedo_factor=(170, 175, 185),
        ),
        static=True,
    )
    rec.log(
        "world/guideway/stations",
        rr.Points3D(scene.labels_m, radii=0.25, labels=scene.labels, colors=[(60, 60, 60)]),
        static=True,
    )
    # the vehicle's shapes, in their own frames: bogie orange, cabin blue
    for path, size, centre, colour in (
        ("world/vehicle/bogie", (1.6, 0.9, 0.6), (0.0, 0.0, 0.45), (230, 120, 30)),
        ("world/vehicle/cabin/body", (2.2, 1.4, 1.6), (0.0, 0.0, -l_c - 0.15), (40, 110, 200)),
    ):
        vertices, faces = box_arrays(size, centre)
        rec.log(
            path,
            rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces, albedo_factor=colour),
            static=True,
        )
    rec.log(
        "world/vehicle/cabin/arm",
        rr.LineStrips3D(
            np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, -l_c]]]), radii=0.05, colors=[(40, 40, 40)]
        ),
        static=True,
    )


def log_samples(
    rec: Any, result: SimulationResult, scenario: Scenario, run: tuple[str, Any] | None = None
) -> None:
    """Every sample of ``result`` (all of a run, or the chunk a long run has done so far).

    ``run = (label, colour)`` names and colours every series for a comparison of runs.
    """
    import rerun as rr

    g = scenario.guideway
    t_all = result.t_s
    susp = scenario.vehicle.suspension
    # the plots first: the file's writer encodes them (most of the bytes) on its own thread
    # while the scene below is computed
    times = [rr.TimeColumn(TIMELINE, duration=t_all)]
    for path, key, scale, label, colour in series_of(susp, scenario.sampled):
        values = result[key] * scale
        if not np.any(np.isfinite(values)):
            continue
        if run is not None:
            label, colour = f"{label} · {run[0]}", run[1]
        rec.log(path, rr.SeriesLines(names=label, colors=[colour], widths=1.5), static=True)
        rec.send_columns(path, times, rr.Scalars.columns(scalars=values))
    # the scene at SCENE_RATE_HZ: a sample where the scene's clock ticks (each chunk's first)
    tick = np.floor(t_all * SCENE_RATE_HZ + 1e-9)
    keep = np.flatnonzero(np.diff(tick, prepend=-np.inf) > 0)
    t = t_all[keep]
    times = [rr.TimeColumn(TIMELINE, duration=t)]
    L = g.length_m
    s = result["s_m"][keep]
    s_ref = result["s_ref_m"][keep]
    with_ref = bool(np.all(np.isfinite(s_ref)))
    # the vehicle's and the reference's stations in one evaluation
    both = g.evaluate(wrap_stations(np.concatenate([s, s_ref]) if with_ref else s, L, g.closed))
    fr, ref = both[: s.size], both[s.size :]
    # the vehicle frame maps local (Sx, Sy, Sz) to world: the matrix whose columns are R's rows
    quat_world = quaternions_xyzw(fr.R)
    rec.send_columns(
        "world/vehicle",
        times,
        rr.Transform3D.columns(translation=fr.position_m, quaternion=quat_world),
    )
    # the cabin: rolled by φ about Sx, pitched by θ about Ay (rigid: φ = q, θ = 0), its body
    # down the hanger by the bounce b (docs/model.md, "Suspension")
    phi = result["cabin_roll_rad"][keep]
    theta = result["pitch_rad"][keep]
    quat = cabin_quaternions_xyzw(phi, theta)
    rec.send_columns("world/vehicle/cabin", times, rr.Transform3D.columns(quaternion=quat))
    l_c = scenario.vehicle.arm_length_m
    b = result["bounce_m"][keep]
    if susp is not None and susp.bounce:
        down = np.column_stack([0 * b, 0 * b, -b])
        rec.send_columns(
            "world/vehicle/cabin/body", times, rr.Transform3D.columns(translation=down)
        )
        stretch = np.column_stack([1 + 0 * b, 1 + 0 * b, (l_c + b) / l_c])
        rec.send_columns("world/vehicle/cabin/arm", times, rr.Transform3D.columns(scale=stretch))
    # arrows in world coordinates: propulsion at the bogie, wind and specific force at the
    # cabin; the specific force along the cabin's own axes (Hx, Ay, Hz)
    Ay = np.cos(phi)[:, None] * fr.R[:, 1] + np.sin(phi)[:, None] * fr.R[:, 2]
    Az = -np.sin(phi)[:, None] * fr.R[:, 1] + np.cos(phi)[:, None] * fr.R[:, 2]
    Hx, Hz = fr.R[:, 0], Az
    if susp is not None and susp.pitch:
        Hx = np.cos(theta)[:, None] * fr.R[:, 0] - np.sin(theta)[:, None] * Az
        Hz = np.sin(theta)[:, None] * fr.R[:, 0] + np.cos(theta)[:, None] * Az
    cabin = fr.position_m - (l_c + b)[:, None] * Hz
    propulsion = result["F_P_N"][keep, None] * fr.R[:, 0] * FORCE_SCALE_M_PER_N
    rec.send_columns(
        "world/forces/propulsion",
        times,
        rr.Arrows3D.columns(vectors=propulsion, origins=fr.position_m + 0.9 * fr.R[:, 2]),
    )
    from atn_viz.dynamics.forces import wind_series

    wind = wind_series(scenario.winds, t).T
    rec.send_columns(
        "world/forces/wind",
        times,
        rr.Arrows3D.columns(
            vectors=wind * FORCE_SCALE_M_PER_N, origins=cabin - wind * FORCE_SCALE_M_PER_N
        ),
    )
    f = (
        result["longitudinal_mps2"][keep, None] * Hx
        + result["lateral_mps2"][keep, None] * Ay
        + result["vertical_mps2"][keep, None] * Hz
    )
    rec.send_columns(
        "world/forces/specific_force",
        times,
        rr.Arrows3D.columns(vectors=-f * SPECIFIC_FORCE_SCALE, origins=cabin),
    )
    if with_ref:
        rec.send_columns(
            "world/reference",
            times,
            rr.Points3D.columns(positions=ref.position_m + 0.45 * ref.R[:, 2]),
        )
        rec.log(
            "world/reference",
            rr.Points3D.from_fields(radii=0.5, colors=[(120, 200, 120, 110)]),
            static=True,
        )
    for entity, name in (
        ("propulsion", "F_P"),
        ("wind", "wind"),
        ("specific_force", "specific force"),
    ):
        colour = {
            "propulsion": (230, 120, 30),
            "wind": (90, 160, 230),
            "specific_force": (200, 40, 40),
        }[entity]
        rec.log(
            f"world/forces/{entity}",
            rr.Arrows3D.from_fields(colors=[colour], radii=0.04, labels=[name]),
            static=True,
        )


def log_text(rec: Any, result: SimulationResult, scenario: Scenario) -> None:
    """The run's metrics and its scenario file, as text."""
    import rerun as rr

    lines = [
        f"# {scenario.name}",
        "",
        f"**end:** {result.end_reason}",
        "",
        f"guideway: {scenario.guideway.name} ({scenario.guideway.length_m:.1f} m)",
        "",
        "| metric | value |",
        "|---|---|",
    ]
    for key, value in flat_metrics(result.metrics).items():
        shown = (
            f"{value:.6g}" if isinstance(value, float) else ("–" if value is None else str(value))
        )
        lines.append(f"| {key} | {shown} |")
    if result.curvature_jumps:
        lines += ["", "The guideway has curvature jumps: the integrator stopped at each joint."]
    rec.log(
        "run/metrics",
        rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    body = scenario.text or "(scenario built in Python, no file)"
    rec.log(
        "run/scenario",
        rr.TextDocument(f"```toml\n{body}\n```", media_type=rr.MediaType.MARKDOWN),
        static=True,
    )


def run_blueprint(scenario: Scenario, duration_s: float | None = None) -> Any:
    """:func:`blueprint` for one run: the camera behind, left of and above its start."""
    g = scenario.guideway
    start = g.at(wrap_station(float(scenario.initial.s_m), g.length_m, g.closed))
    p0, R0 = start.position_m[0], start.R[0]
    eye = (p0 - 18.0 * R0[0] + 9.0 * R0[1] + 7.0 * R0[2], p0)  # behind, to the left, above
    duration = scenario.duration_s if duration_s is None else duration_s
    return blueprint(eye, duration, scenario.vehicle.suspension, scenario.sampled)


def write_recording(result: SimulationResult, scenario: Scenario, path: Path) -> None:
    """Write the recording of a run to ``path`` (complete, with its blueprint)."""
    import rerun as rr

    rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
    rec.save(str(path), default_blueprint=run_blueprint(scenario, float(result.t_s[-1])))
    rec.send_recording_name(scenario.name)
    log_result(rec, result, scenario)
    rec.flush()
    rec.disconnect()


def write_recording_file(result: SimulationResult, scenario: Scenario, path: Path) -> Path:
    """:func:`write_recording` through a temporary name, so no half file is ever left."""
    from atn_viz.io.output import write_atomically

    write_atomically(Path(path), lambda p: write_recording(result, scenario, p))
    return Path(path)


# -- several runs in one recording ----------------------------------------------------------
#: one colour per run in a comparison, in order (matplotlib's tab10)
RUN_COLOURS = (
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (255, 127, 14),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
)


class Prefixed:
    """A recording stream whose entity paths all start with ``prefix`` (one run's subtree)."""

    def __init__(self, rec: Any, prefix: str):
        self.rec, self.prefix = rec, prefix.rstrip("/") + "/"

    def log(self, path: str, *args: Any, **kwargs: Any) -> None:
        self.rec.log(self.prefix + path, *args, **kwargs)

    def send_columns(self, path: str, *args: Any, **kwargs: Any) -> None:
        self.rec.send_columns(self.prefix + path, *args, **kwargs)


def run_slugs(names: list[str]) -> list[str]:
    """Entity-path-safe, distinct names for runs (``runs/<slug>/…``)."""
    import re

    out: list[str] = []
    for name in names:
        base = re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_")[:40] or "run"
        slug, k = base, 2
        while slug in out:
            slug, k = f"{base}_{k}", k + 1
        out.append(slug)
    return out


def comparison_blueprint(
    slugs: list[str], duration_s: float, suspension_paths: tuple[str, ...] = ()
) -> Any:
    """Every run's vehicle in one 3D view; each plot overlays the runs, one colour each.

    ``suspension_paths`` are the :data:`SUSPENSION_SERIES` paths some run records: each
    overlaid in a tab beside the tilt's.
    """
    import rerun.blueprint as rrb

    whole = rrb.TimeRange(
        start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
        end=rrb.TimeRangeBoundary.absolute(seconds=float(duration_s)),
    )
    axis = rrb.archetypes.TimeAxis(view_range=whole)

    def overlay(name: str, *paths: str) -> Any:
        contents = [f"+ runs/{slug}/{p}" for slug in slugs for p in paths]
        return rrb.TimeSeriesView(origin="/", name=name, contents=contents, axis_x=axis)

    plots = rrb.Vertical(
        rrb.Tabs(
            overlay("tracking error", "plots/bogie/tracking_error"),
            overlay("position s", "plots/bogie/s"),
        ),
        overlay("speed", "plots/bogie/s_dot"),
        rrb.Tabs(
            overlay("tilt q [deg]", "plots/cabin/q"),
            overlay("tilt rate", "plots/cabin/q_dot"),
            *(
                overlay(label, path)
                for path, _key, _scale, label, _colour, _joint in SUSPENSION_SERIES
                if path in suspension_paths
            ),
        ),
        rrb.Tabs(
            overlay("lateral specific force", "plots/comfort/lateral"),
            overlay("vertical", "plots/comfort/vertical"),
        ),
        rrb.Tabs(
            overlay("propulsion force", "plots/forces/F_P"),
            overlay("power", "plots/forces/P_bogie"),
        ),
        rrb.Tabs(*(rrb.TextDocumentView(origin=f"runs/{s}/run/metrics", name=s) for s in slugs)),
    )
    view3d = rrb.Spatial3DView(origin="runs", name="every run on the guideway")
    return rrb.Blueprint(
        rrb.Horizontal(view3d, plots, column_shares=[3, 2]),
        rrb.TimePanel(state="expanded", timeline=TIMELINE, play_state="playing", loop_mode="all"),
        collapse_panels=True,
    )


def log_comparison(rec: Any, runs: list[tuple[str, SimulationResult, Scenario]]) -> list[str]:
    """Log ``(name, result, scenario)`` runs side by side under ``runs/<slug>/``; the slugs."""
    import rerun as rr

    slugs = run_slugs([name for name, _, _ in runs])
    rec.log("runs", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for i, ((name, result, scenario), slug) in enumerate(zip(runs, slugs, strict=True)):
        sub = Prefixed(rec, f"runs/{slug}")
        log_scene(sub, scenario)
        log_samples(sub, result, scenario, run=(name, RUN_COLOURS[i % len(RUN_COLOURS)]))
        log_text(sub, result, scenario)
    return slugs


def write_comparison(runs: list[tuple[str, SimulationResult, Scenario]], path: Path) -> None:
    """One recording of several runs: :func:`log_comparison` with its blueprint."""
    import rerun as rr

    rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
    duration = max(float(r.t_s[-1]) for _, r, _ in runs)
    slugs = run_slugs([name for name, _, _ in runs])
    recorded = {row[0] for _, _, scn in runs for row in series_of(scn.vehicle.suspension)}
    suspension = tuple(row[0] for row in SUSPENSION_SERIES if row[0] in recorded)
    rec.save(str(path), default_blueprint=comparison_blueprint(slugs, duration, suspension))
    rec.send_recording_name(" vs ".join(name for name, _, _ in runs))
    log_comparison(rec, runs)
    rec.flush()
    rec.disconnect()


def compare_recordings(paths: list[Path], out: Path) -> list[str]:
    """The recordings ``paths`` (atn-viz runs) side by side in one, written to ``out``.

    Each one's entities move under ``runs/<its file stem>/``; its series are renamed and
    recoloured so the overlaid plots tell the runs apart. Returns the slugs.
    """
    import rerun as rr
    from rerun.chunk import RrdReader

    slugs = run_slugs([p.stem for p in paths])
    stores = []
    duration = 0.0
    for path in paths:
        try:
            reader = RrdReader(str(path))
            chunks = list(reader.store().stream().to_chunks())
        except (OSError, ValueError, RuntimeError) as exc:
            raise InputError(
                f"not a readable rerun recording ({_first_line(exc)})", str(path)
            ) from None
        if not any(str(c.entity_path).startswith("/plots/") for c in chunks):
            raise InputError("not an atn-viz run recording (it has no plots/)", str(path))
        stores.append(chunks)
        duration = max(duration, recording_duration_s(chunks))
    present = {str(c.entity_path) for chunks in stores for c in chunks}
    suspension = tuple(row[0] for row in SUSPENSION_SERIES if f"/{row[0]}" in present)
    rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
    rec.save(str(out), default_blueprint=comparison_blueprint(slugs, duration, suspension))
    rec.send_recording_name(" vs ".join(slugs))
    rec.log("runs", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for i, (chunks, slug) in enumerate(zip(stores, slugs, strict=True)):
        moved = [
            c.with_entity_path(f"/runs/{slug}{c.entity_path}")
            for c in chunks
            if not str(c.entity_path).startswith("/__")  # recording properties stay behind
        ]
        rec.send_chunks(moved)
        colour = RUN_COLOURS[i % len(RUN_COLOURS)]
        present = {str(c.entity_path) for c in chunks}
        for path_, _key, _scale, label, _colour, *_joint in (*SERIES, *SUSPENSION_SERIES):
            if f"/{path_}" not in present:
                continue
            rec.log(
                f"runs/{slug}/{path_}",
                rr.SeriesLines(names=f"{label} · {slug}", colors=[colour], widths=1.5),
                static=True,
            )
    rec.flush()
    rec.disconnect()
    return slugs


def recording_duration_s(chunks: list[Any]) -> float:
    """The last ``sim_time`` in a recording's chunks, seconds."""
    last = 0.0
    for c in chunks:
        if TIMELINE in c.timeline_names:
            col = c.to_record_batch().column(TIMELINE)
            values = col.cast("int64").to_pylist()
            if values:
                last = max(last, max(v for v in values if v is not None) / 1e9)
    return last


def _first_line(exc: BaseException) -> str:
    return (str(exc).splitlines() or [type(exc).__name__])[0][:120]


def log_sweep_row(rec: Any, row: dict[str, Any], metric: str) -> None:
    """One finished sweep run: every numeric metric at its ``run_id`` (``sweep/<metric>``)."""
    import rerun as rr

    rec.set_time("run_id", sequence=int(row["run_id"]))
    for key, value in row.items():
        if (
            key in ("run_id", "wall_s")
            or not isinstance(value, int | float)
            or isinstance(value, bool)
        ):
            continue
        if not np.isfinite(value):
            continue
        rec.log(f"sweep/{key}", rr.Scalars(float(value)))
    rec.log("sweep/ranked_by", rr.TextLog(f"run {row['run_id']}: {metric} = {row.get(metric)}"))
