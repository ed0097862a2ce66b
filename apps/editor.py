"""The guideway editor: a viser web app to lay out, check and ride a guideway.

Thin: the design lives in :class:`atn_viz.viz.editor_state.EditorState`, the scene pieces in
:mod:`atn_viz.viz.scene`, the simulation in :mod:`atn_viz.sim`. GUI callbacks change the
state and mark what needs redrawing; dragging and simulating run off the callback thread.
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import math
import re
import shutil
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from atn_viz.control.settings import ESTIMATORS, Controller, Profile, Sensors
from atn_viz.dynamics.forces import WindGust
from atn_viz.dynamics.vehicle import Suspension, Vehicle
from atn_viz.errors import InputError
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.frames import quaternions_xyzw
from atn_viz.geometry.stations import wrap_station
from atn_viz.io.mesh import beam_mesh
from atn_viz.scenario import Initial, Scenario, Solver
from atn_viz.sim.result import SimulationResult, flat_metrics, metric_label
from atn_viz.sim.runner import Simulation, warm_up_compiled
from atn_viz.site.model import Site
from atn_viz.viz import scene as scene_math
from atn_viz.viz import site_scene
from atn_viz.viz.editor_scene import SceneArrays, SceneBuilder
from atn_viz.viz.editor_state import (
    CRITERIA_KEYS,
    DRAG_VALIDATION_STEP_M,
    MAX_UPLOAD_BYTES,
    EditorState,
)

BEAM_COLOUR = (175, 180, 190)
PI_COLOUR_OK, PI_COLOUR_BAD = (30, 30, 30), (220, 40, 40)


#: while a drag goes on, its validation (the Check tab, the site's columns) waits for a
#: worker tick without a new move, or at most this long (s): the scene follows every move
DRAG_VALIDATION_INTERVAL_S = 0.25

#: how far below the pivot the drawn cabin's centre hangs, m (its body, 1.6 m tall)
CABIN_BODY_Z_M = 0.9

#: the Simulate tab's suspension (docs/model.md, "Suspension"): each joint's checkbox (its
#: name a :class:`Suspension` property, off by default: the rigid cabin) and its inputs
#: ``(key, label, initial value)``, the initial values scenarios/demo_suspended.toml's
SUSPENSION_JOINTS: tuple[tuple[str, str, tuple[tuple[str, str, float], ...]], ...] = (
    (
        "pitch",
        "Pitch hinge",
        (
            ("pitch_stiffness_Nm_per_rad", "Pitch stiffness [N·m/rad]", 2000.0),
            ("pitch_damping_Nms", "Pitch damping [N·m·s]", 200.0),
        ),
    ),
    (
        "roll",
        "Roll compliance",
        (
            ("roll_stiffness_Nm_per_rad", "Roll stiffness [N·m/rad]", 2.0e4),
            ("roll_damping_Nms", "Roll damping [N·m·s]", 200.0),
            ("actuator_inertia_kgm2", "Actuator inertia [kg·m²]", 10.0),
        ),
    ),
    (
        "bounce",
        "Sprung hanger",
        (
            ("hanger_stiffness_N_per_m", "Hanger stiffness [N/m]", 2.0e5),
            ("hanger_damping_Ns_per_m", "Hanger damping [N·s/m]", 2000.0),
        ),
    ),
)


#: the Simulate tab's sampled controller (docs/model.md, "Sampled-data control"; unticked,
#: the default, is the continuous controller): ``[controller]`` and ``[sensors]`` inputs
#: ``(key, label, initial value)``, the initial values scenarios/demo_sampled.toml's
CONTROLLER_INPUTS: tuple[tuple[str, str, float], ...] = (
    ("rate_hz", "Rate [Hz]", 100.0),
    ("delay_s", "Delay [s]", 0.005),
)
SENSOR_INPUTS: tuple[tuple[str, str, float], ...] = (
    ("s_m", "Noise on s [m]", 0.001),
    ("s_dot_mps", "Noise on ds/dt [m/s]", 0.01),
    ("q_rad", "Noise on q [rad]", 0.0005),
    ("q_dot_radps", "Noise on dq/dt [rad/s]", 0.005),
)
#: the run plot's series of what the controller saw, for a sampled run: (column, the true
#: column it is read against, label, colour); plotted as the difference, in mm or mrad
VIEW_SERIES: tuple[tuple[str, str, str, str], ...] = (
    ("measured_s_m", "s_m", "s measured − true [mm]", "#8c564b"),
    ("estimated_s_m", "s_m", "s estimated − true [mm]", "#e377c2"),
    ("measured_q_rad", "q_rad", "q measured − true [mrad]", "#7f7f7f"),
    ("estimated_q_rad", "q_rad", "q estimated − true [mrad]", "#bcbd22"),
)


def _wxyz_from_rows(R: np.ndarray) -> np.ndarray:
    """viser's ``wxyz`` of the rotation whose columns are the guideway axes (rows of ``R``)."""
    x, y, z, w = quaternions_xyzw(np.asarray(R)[None])[0]
    return np.array([w, x, y, z])


class EditorApp:
    """One editor server.

    Parameters
    ----------
    state : EditorState
    host, port : str, int
        Where viser listens (127.0.0.1 unless told otherwise; port 0 picks a free one).
    out_dir : Path
        Where each run's recording is written.
    """

    def __init__(
        self,
        state: EditorState,
        host: str = "127.0.0.1",
        port: int = 8080,
        out_dir: Path | None = None,
        background: bool = True,
    ):
        import viser

        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner; we print our URL
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.state = state
        # run recordings (for download) and uploaded tables: a folder of the app's own,
        # removed when it stops, so the editor writes nothing the README does not name
        self._own_dir = None if out_dir is not None else tempfile.mkdtemp(prefix="atn-viz-editor-")
        self.out_dir = out_dir or Path(self._own_dir or ".")
        self.lock = threading.RLock()
        self.quantity = "curvature"
        self.selected = 0
        self.result: SimulationResult | None = None
        self.run_scenario: Scenario | None = None
        self.rrd_path: Path | None = None
        self.runs = 0
        self.playing = False
        self.play_time = 0.0
        self.message = ""
        self._pending_move: tuple[int, tuple[float, float, float]] | None = None
        self._drawn_version = -1
        self.scene_builder = SceneBuilder()
        self.scene_arrays: SceneArrays | None = None
        self._scene_drawn: Any = None  # the guideway, colouring and plan on screen
        self._supports_drawn: Any = None
        self._checks_drawn: Any = None  # the report the Check tab shows
        self._ground_drawn: Any = None
        self._beam_faces: tuple[Any, np.ndarray] | None = None
        self._beam: Any = None  # the scene's handles, updated in place
        self._centreline: Any = None
        self._supports: Any = None
        self._supports_n = 0
        self._validated_at = 0.0
        self._camera_set = False
        self._pi_handles: list[Any] = []
        self._check_buttons: list[Any] = []
        self.site_plot: Any = None
        self.site_failures: Any = None
        self._site_drawn: Any = None  # which terrain and zones are on screen
        self._sim_thread: threading.Thread | None = None
        self.warm_up_thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._build_gui()
        self._build_scene_static()
        self.redraw()
        self._offer_restore()
        if background:
            threading.Thread(target=self._worker, daemon=True, name="editor-worker").start()
            # compile the simulator (or load it from disk) before the first Simulate
            self.warm_up_thread = threading.Thread(
                target=warm_up_compiled, daemon=True, name="editor-warm-up"
            )
            self.warm_up_thread.start()

    # -- lifecycle ------------------------------------------------------------------------
    @property
    def port(self) -> int:
        return int(self.server.get_port())

    def stop(self) -> None:
        self._stop.set()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()
        if self._own_dir is not None:
            shutil.rmtree(self._own_dir, ignore_errors=True)

    def _worker(self) -> None:
        """Coalesce drags (only the latest position matters) and advance the playback."""
        last = time.monotonic()
        while not self._stop.is_set():
            self.process_pending()
            now = time.monotonic()
            if self.playing and self.result is not None:
                self.advance(now - last)
            last = now
            time.sleep(0.03)

    def process_pending(self) -> None:
        """Apply the latest requested point move (the worker calls this; tests may too).

        While a drag is on, the scene follows every move and validation (every 1 m, joints
        always, both sides) follows at the next call without a new move, or with one at
        most every :data:`DRAG_VALIDATION_INTERVAL_S`; when the drag ends, the full 0.25 m
        validation runs.
        """
        with self.lock:
            move, self._pending_move = self._pending_move, None
            released, self._drag_released = self._drag_released, False
        st = self.state
        if move is not None:
            with self.lock:
                st.validate_step_m = DRAG_VALIDATION_STEP_M if self.dragging else None
                st.defer_validation = self.dragging
                try:
                    st.move_point(*move)
                finally:
                    st.defer_validation = False
                due = time.monotonic() - self._validated_at > DRAG_VALIDATION_INTERVAL_S
                if st.report_stale and due:
                    self._revalidate()
                self.redraw()
        elif st.report_stale and not released:
            with self.lock:
                self._revalidate()
                self.redraw()
        if released:
            with self.lock:
                st.end_gesture()  # the whole drag: one undo step, one autosave
                st.validate_step_m = None
                self._revalidate()
                self.redraw()

    def _revalidate(self) -> None:
        self.state.revalidate()
        self._validated_at = time.monotonic()

    dragging = False
    _drag_released = False

    def begin_drag(self) -> None:
        with self.lock:
            self.dragging = True
            self.state.begin_gesture()

    def end_drag(self) -> None:
        with self.lock:
            self.dragging = False
            self._drag_released = True

    # -- GUI ------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        self.status = gui.add_markdown("")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Design"):
            self.colour_by = gui.add_dropdown(
                "Colour by",
                (*scene_math.QUANTITIES, *scene_math.PLAN_QUANTITIES),
                initial_value=self.quantity,
            )
            self.colour_by.on_update(lambda _: self._set_quantity(self.colour_by.value))
            self.point_pick = gui.add_dropdown("Point", self._point_names() or ("–",))
            self.point_pick.on_update(lambda _: self._select(self.point_pick.value))
            self.radius = gui.add_number("Radius [m]", 100.0, min=1.0, step=1.0)
            self.spiral = gui.add_number("Spiral [m]", 40.0, min=0.0, step=1.0)
            self.vcurve = gui.add_number("Vertical curve [m]", 40.0, min=0.0, step=1.0)
            for handle, key in (
                (self.radius, "radius_m"),
                (self.spiral, "spiral_m"),
                (self.vcurve, "vertical_curve_m"),
            ):
                handle.on_update(lambda _, h=handle, k=key: self._set_field(k, h.value))
            self.add_btn = gui.add_button("Add point after")
            self.add_btn.on_click(lambda _: self.add_point())
            self.del_btn = gui.add_button("Delete point")
            self.del_btn.on_click(lambda _: self.delete_point())
            self.undo_btn = gui.add_button("Undo")
            self.undo_btn.on_click(lambda _: self._history(self.state.undo))
            self.redo_btn = gui.add_button("Redo")
            self.redo_btn.on_click(lambda _: self._history(self.state.redo))
            self.end_note = gui.add_markdown("An end point: the route has no curve here.")
            with gui.add_folder("Design criteria", expand_by_default=False):
                self.criteria_inputs = {}
                for key in CRITERIA_KEYS:
                    label = f"{key} (0: none)" if key == "design_speed_mps" else key
                    h = gui.add_number(label, 0.0, min=0.0)
                    h.on_update(lambda _, k=key, hh=h: self._set_criterion(k, hh.value))
                    self.criteria_inputs[key] = h
                self._sync_criteria()
        self.check_tab = tabs.add_tab("Check")
        with self.check_tab:
            self.checks_md = gui.add_markdown("")
            self.checks_folder = gui.add_folder("Failing checks: click to show")
            self.profile_plot: Any = None
            self._profile_labels: tuple[Any, ...] = ()
        self.simulate_tab = tabs.add_tab("Simulate")
        with self.simulate_tab:
            self.sim_inputs = {
                "bogie_pole": gui.add_number("Bogie pole λ [1/s]", 4.0, min=0.05),
                "tilt_pole": gui.add_number("Tilt pole λ [1/s]", 6.0, min=0.05),
                "cruise": gui.add_number("Cruise speed [m/s]", 12.0, min=0.5),
                "accel": gui.add_number("Max acceleration [m/s²]", 1.2, min=0.05),
                "dwell": gui.add_number("Dwell [s]", 0.0, min=0.0),
                "distance": gui.add_number("Trip distance [m]", 700.0, min=1.0),
                "duration": gui.add_number("Duration [s]", 80.0, min=1.0),
                "wind_peak": gui.add_number("Gust peak [N]", 300.0),
                "wind_start": gui.add_number("Gust start [s]", 30.0, min=0.0),
                "wind_end": gui.add_number("Gust end [s]", 50.0, min=0.0),
                "bogie_mass": gui.add_number("Bogie mass [kg]", 1400.0, min=1.0),
                "cabin_mass": gui.add_number("Cabin mass [kg]", 100.0, min=1.0),
            }
            with gui.add_folder("Suspension (none ticked: a rigid cabin)", expand_by_default=False):
                self.susp_joints: dict[str, Any] = {}
                self.susp_inputs: dict[str, Any] = {}
                for joint, label, inputs in SUSPENSION_JOINTS:
                    self.susp_joints[joint] = gui.add_checkbox(label, False)
                    for key, name, initial in inputs:
                        self.susp_inputs[key] = gui.add_number(name, initial, min=0.0)
            with gui.add_folder("Controller (unticked: continuous)", expand_by_default=False):
                self.ctrl_sampled = gui.add_checkbox("Sampled (digital) controller", False)
                self.ctrl_inputs: dict[str, Any] = {
                    key: gui.add_number(name, initial, min=0.0)
                    for key, name, initial in CONTROLLER_INPUTS
                }
                self.sensor_inputs: dict[str, Any] = {
                    key: gui.add_number(name, initial, min=0.0)
                    for key, name, initial in SENSOR_INPUTS
                }
                self.sensor_seed = gui.add_number("Noise seed", 1, min=0, step=1)
                self.estimator = gui.add_dropdown("Estimator", ESTIMATORS, initial_value="kalman")
            self.sim_btn = gui.add_button("Simulate")
            self.sim_btn.on_click(lambda _: self.simulate())
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.play_box = gui.add_checkbox("Play", False)
            self.play_box.on_update(lambda _: setattr(self, "playing", bool(self.play_box.value)))
            self.speed = gui.add_slider(
                "Playback speed", min=0.25, max=8.0, step=0.25, initial_value=1.0
            )
            self.time_slider = gui.add_slider(
                "Time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0
            )
            self.time_slider.on_update(lambda _: self._seek(self.time_slider.value))
            self.run_plot: Any = None
            self.metrics_md = gui.add_markdown("")
            self.rrd_btn = gui.add_button("Download recording (.rrd)", visible=False)
            self.rrd_btn.on_click(lambda e: self._download_rrd(e.client))
        self.plan_tab = tabs.add_tab("Plan")
        with self.plan_tab:
            self.plan_btn = gui.add_button("Plan the fastest comfortable ride")
            self.plan_btn.on_click(lambda _: self._clicked(self.replan))
            self.plan_md = gui.add_markdown(
                "The minimum-time ride within every limit of the design criteria "
                "(docs/planning.md). Colour the centreline by planned speed or binding limit "
                "in the Design tab."
            )
            self.ride_btn = gui.add_button("Ride the plan")
            self.ride_btn.on_click(lambda _: self.ride_plan())
            self.plan_plot: Any = None
            with gui.add_folder("Advice per curve"):
                self.advice_md = gui.add_markdown("")
                self.advice_folder = gui.add_folder("Apply a suggestion (one undo step)")
            self._advice_buttons: list[Any] = []
        with tabs.add_tab("Files"):
            self.upload = gui.add_upload_button(
                "Open TOML / IFC / LandXML / CSV",
                mime_type=".toml,.ifc,.xml,.csv,text/plain,text/csv,application/xml",
            )
            self.upload.on_upload(lambda e: self._on_upload(self.upload.value))
            self.save_btn = gui.add_button("Download guideway (.toml)")
            self.save_btn.on_click(
                lambda e: self._send(
                    e.client, self._file_stem() + ".toml", self.state.to_toml().encode()
                )
            )
            self.ifc_btn = gui.add_button("Download as IFC 4.3 (.ifc)")
            self.ifc_btn.on_click(
                lambda e: self._clicked(self.download_alignment, e.client, ".ifc")
            )
            self.xml_btn = gui.add_button("Download as LandXML 1.2 (.xml)")
            self.xml_btn.on_click(
                lambda e: self._clicked(self.download_alignment, e.client, ".xml")
            )
            self.mesh_btn = gui.add_button("Download beam mesh (.glb)")
            self.mesh_btn.on_click(
                lambda e: self._send(e.client, self._file_stem() + ".glb", self.mesh_bytes())
            )
            self.files_md = gui.add_markdown("")
            self.restore_btn = gui.add_button("Restore autosaved design", visible=False)
            self.restore_btn.on_click(lambda _: self.restore())

    def _point_names(self) -> tuple[str, ...]:
        return tuple(f"PI {i}" for i in range(len(self.state.points)))

    def _file_stem(self) -> str:
        return self.state.path.stem if self.state.path else "design"

    # -- actions (the GUI's callbacks end here; tests call them directly too) -------------
    def _gizmo_moved(self, i: int, ctl: Any, phase: str) -> None:
        """A PI's gizmo moved: ``phase`` is ``"start"``, ``"update"`` or ``"end"`` (release)."""
        if phase == "start":
            self.begin_drag()
        self.request_move(i, tuple(ctl.position))
        if phase == "end":
            self.end_drag()

    def request_move(self, i: int, position: tuple[float, float, float]) -> None:
        """A gizmo moved: remember the latest position; the worker rebuilds."""
        with self.lock:
            self._pending_move = (i, (float(position[0]), float(position[1]), float(position[2])))

    def _select(self, name: str) -> None:
        m = re.match(r"PI (\d+)", name or "")
        if not m:
            return
        with self.lock:
            self.selected = int(m.group(1))
            n = len(self.state.points)
            pt = self.state.points[self.selected] if self.selected < n else {}
            # an open layout's first and last points are its ends: no curve to set there
            end = not self.state.doc.get("closed", False) and self.selected in (0, n - 1)
            for h in (self.radius, self.spiral, self.vcurve):
                h.visible = not end
            self.end_note.visible = end
            self._quiet = True
            self.radius.value = float(pt.get("radius_m", 100.0))
            self.spiral.value = float(pt.get("spiral_m", 0.0))
            self.vcurve.value = float(pt.get("vertical_curve_m", 0.0))
            self._quiet = False

    _quiet = False

    def _set_field(self, key: str, value: float) -> None:
        if self._quiet or not self.state.editable:
            return
        with self.lock:
            current = self.state.points[self.selected].get(key)
            if current is not None and float(current) == float(value):
                return
            self.state.set_point(self.selected, **{key: float(value)})
            self.redraw()

    def _set_criterion(self, key: str, value: float) -> None:
        if self._quiet:
            return
        with self.lock:
            if float(value) == self._criterion_shown(key):
                return
            # 0 is "none" for the design speed (its limits are then skipped)
            none = key == "design_speed_mps" and float(value) == 0.0
            self.state.set_criteria(**{key: None if none else float(value)})
            self.redraw()

    def _criterion_shown(self, key: str) -> float:
        value = getattr(self.state.criteria(), key)
        return 0.0 if value is None else float(value)

    def _sync_criteria(self) -> None:
        """The criteria inputs show the open document's (after an upload, undo, restore)."""
        self._quiet = True
        try:
            for key, h in self.criteria_inputs.items():
                shown = self._criterion_shown(key)
                if float(h.value) != shown:
                    h.value = shown
        finally:
            self._quiet = False

    def _set_quantity(self, q: str) -> None:
        with self.lock:
            self.quantity = q
            self._drawn_version = -1
            self.redraw()

    def add_point(self) -> None:
        with self.lock:
            self.state.add_point_after(self.selected)
            self.redraw()

    def delete_point(self) -> None:
        with self.lock:
            self.state.delete_point(self.selected)
            self.selected = min(self.selected, len(self.state.points) - 1)
            self.redraw()

    def _history(self, step: Any) -> None:
        with self.lock:
            step()
            self.redraw()

    def restore(self) -> None:
        with self.lock:
            self.state.restore()
            self.restore_btn.visible = False
            self.redraw()

    def _offer_restore(self) -> None:
        pending = self.state.pending_restore()
        self.restore_btn.visible = pending is not None
        self._show_notes()
        if pending is not None:
            self.files_md.content = (
                f"An autosaved design `{self.state.autosave_path.name}` differs from the "
                "opened file: **Restore** takes it back (undo returns to the file)."
            )

    def _on_upload(self, uploaded: Any) -> None:
        name, content = uploaded.name, uploaded.content
        try:
            with self.lock:
                self.load_upload(name, content)
        except InputError as exc:
            self.message = f"⚠ rejected: {exc.one_line()}"
            self._show_status()

    def load_upload(self, name: str, content: bytes) -> None:
        """Open an uploaded TOML guideway, or a CSV point table as a read-only guideway."""
        if len(content) > MAX_UPLOAD_BYTES:
            raise InputError(f"upload of {len(content) / 1e6:.1f} MB refused (limit 5 MB)", name)
        safe = re.sub(r"[^A-Za-z0-9._-]", "_", Path(name).name) or "upload"
        if safe.lower().endswith(".csv"):
            from atn_viz.io.guideway_file import read_point_csv

            target = self.out_dir / safe
            target.write_bytes(content)
            try:
                read_point_csv(target)
            except InputError:
                target.unlink(missing_ok=True)
                raise
            toml = f'name = "{Path(safe).stem}"\nclosed = false\n\n[points]\ncsv = "{safe}"\n'
            self.state.path = self.out_dir / (Path(safe).stem + ".toml")
            self.state.load_bytes(Path(safe).stem + ".toml", toml.encode(), frozenset({target}))
        else:
            self.state.load_bytes(safe, content)
        self.message = f"opened {safe}"
        self.selected = 0
        self._show_notes()
        self.redraw()

    def _show_notes(self, notes: list[str] | None = None, what: str = "Read") -> None:
        """What the open (or just downloaded) IFC / LandXML design could not say exactly."""
        notes = self.state.notes if notes is None else notes
        self.files_md.content = (
            f"**{what} inexactly:**\n\n" + "\n".join(f"- {n}" for n in notes) if notes else ""
        )

    @staticmethod
    def _clicked(action: Any, *args: Any) -> None:
        """A button's callback: the action, its answer (for tests) dropped."""
        action(*args)

    def download_alignment(self, client: Any, suffix: str) -> bytes | None:
        """Send the design as IFC 4.3 or LandXML 1.2; the notes say what was approximated."""
        try:
            with self.lock:
                content, notes = self.state.export_bytes(suffix)
        except InputError as exc:
            self.message = f"⚠ cannot download {suffix}: {exc.one_line()}"
            self._show_status()
            return None
        self._send(client, self._file_stem() + suffix, content)
        self._show_notes(notes, "Written")
        self.message = f"downloaded {self._file_stem()}{suffix}" + (
            f" ({len(notes)} inexact, see Files)" if notes else " (exact)"
        )
        self._show_status()
        return content

    # -- simulation -------------------------------------------------------------------------
    def scenario(self) -> Scenario:
        """The controlled run the Simulate tab describes, on the guideway on screen."""
        g = self.state.guideway
        assert g is not None
        v = {k: float(h.value) for k, h in self.sim_inputs.items()}
        joints = self.suspension_values()
        try:
            suspension = Suspension(**joints) if joints else None
        except InputError as exc:
            raise exc.located(key_prefix="vehicle.suspension") from None
        vehicle = Vehicle(
            bogie_mass_kg=v["bogie_mass"],
            cabin_mass_kg=v["cabin_mass"],
            model="general",
            suspension=suspension,
        )
        lam_q = v["tilt_pole"]
        sampled, sensed = self.controller_values()
        try:
            controller = Controller(
                model="general",
                bogie_poles=(-v["bogie_pole"], -v["bogie_pole"]),
                tilt_poles=(-lam_q, -lam_q),
                feedforward=True,
                tilt_preview_s=min(2.0 / lam_q, 10.0),
                rate_hz=sampled.get("rate_hz"),
                delay_s=sampled.get("delay_s", 0.0),
            )
        except InputError as exc:
            raise exc.located(key_prefix="controller") from None
        try:
            sensors = Sensors(**sensed) if sensed else None  # type: ignore[arg-type]
        except InputError as exc:
            raise exc.located(key_prefix="sensors") from None
        distance = v["distance"] if g.closed else min(v["distance"], g.length_m - 1e-6)
        profile = Profile(v["accel"], v["cruise"], distance, v["dwell"])
        winds: tuple[WindGust, ...] = ()
        if v["wind_peak"] != 0 and v["wind_end"] > v["wind_start"]:
            winds = (WindGust(v["wind_peak"], v["wind_start"], v["wind_end"], (0.0, 1.0, 0.0)),)
        return Scenario(
            solver=Solver(),  # DOP853 at 1e-10, as the scenario files: the compiled engine is quick
            guideway=g,
            duration_s=v["duration"],
            vehicle=vehicle,
            initial=Initial(),
            open_loop=None,
            controller=controller,
            profile=profile,
            winds=winds,
            sensors=sensors,
            name=f"{g.name}: editor run {self.runs + 1}",
            text=self._scenario_text(v, joints, sampled, sensed),
        )

    def controller_values(self) -> tuple[dict[str, float], dict[str, object]]:
        """The sampled controller's ``[controller]`` and ``[sensors]`` keys and values (both
        empty when unticked: the continuous controller)."""
        if not self.ctrl_sampled.value:
            return {}, {}
        sampled = {key: float(h.value) for key, h in self.ctrl_inputs.items()}
        sensed: dict[str, object] = {k: float(h.value) for k, h in self.sensor_inputs.items()}
        seed = float(self.sensor_seed.value)
        sensed["seed"] = int(seed) if seed.is_integer() else seed  # Sensors refuses a fraction
        sensed["estimator"] = str(self.estimator.value)
        return sampled, sensed

    def suspension_values(self) -> dict[str, float]:
        """The ticked joints' ``[vehicle.suspension]`` keys and values (none: rigid)."""
        return {
            key: float(self.susp_inputs[key].value)
            for joint, _, inputs in SUSPENSION_JOINTS
            if self.susp_joints[joint].value
            for key, _, _ in inputs
        }

    def _scenario_text(
        self,
        v: dict[str, float],
        suspension: dict[str, float],
        sampled: dict[str, float] | None = None,
        sensed: dict[str, object] | None = None,
    ) -> str:
        lines = ["# the editor's Simulate tab"] + [f"# {k} = {x:g}" for k, x in v.items()]
        if suspension:
            lines += ["# [vehicle.suspension]"] + [f"# {k} = {x:g}" for k, x in suspension.items()]
        if sampled:
            lines += ["# [controller]"] + [f"# {k} = {x:g}" for k, x in sampled.items()]
        if sensed:
            lines += ["# [sensors]"] + [
                f'# {k} = "{x}"' if isinstance(x, str) else f"# {k} = {x:g}"
                for k, x in sensed.items()
            ]
        return "\n".join(lines)

    def simulate(self, wait: bool = False, scenario: Scenario | None = None) -> None:
        """Run the controlled simulation (the Simulate tab's, or ``scenario``) in the
        background; ``wait`` blocks (tests)."""
        if self._sim_thread is not None and self._sim_thread.is_alive():
            return
        try:
            scn = scenario or self.scenario()
        except InputError as exc:
            self.message = f"⚠ cannot simulate: {exc.one_line()}"
            self._show_status()
            return
        self.sim_btn.disabled = True
        self.progress.visible = True
        self.progress.value = 0.0
        if self.warm_up_thread is not None and self.warm_up_thread.is_alive():
            self.message = "the simulator is still compiling (first start); the run follows"
            self._show_status()

        def run() -> None:
            try:
                result = Simulation(scn).run(
                    progress=lambda f: setattr(self.progress, "value", 100.0 * f)
                )
                from atn_viz.viz.recording import write_recording_file

                self.runs += 1
                self.out_dir.mkdir(parents=True, exist_ok=True)
                path = write_recording_file(
                    result, scn, self.out_dir / f"{self._file_stem()}_run{self.runs}.rrd"
                )
                with self.lock:
                    self.result, self.run_scenario, self.rrd_path = result, scn, path
                    self.message = (
                        f"simulated {result.t_s[-1]:.1f} s in {result.metrics['wall_s']:.2f} s "
                        f"({result.end_reason}, {result.engine} engine); recording {path.name}"
                    )
                    self._show_run()
            except InputError as exc:
                self.message = f"⚠ cannot simulate: {exc.one_line()}"
            except Exception as exc:  # a failed run must not take the editor down
                self.message = f"⚠ simulation failed: {type(exc).__name__}: {exc}"
            finally:
                self.sim_btn.disabled = False
                self.progress.visible = False
                self._show_status()

        self._sim_thread = threading.Thread(target=run, daemon=True, name="editor-sim")
        self._sim_thread.start()
        if wait:
            self._sim_thread.join()

    # -- planning -----------------------------------------------------------------------
    plan: Any = None
    advice: Any = None
    _plan_version = -1

    def replan(self) -> bool:
        """Plan the guideway on screen and advise on its curves (the Plan tab)."""
        from atn_viz.planning.advice import advise
        from atn_viz.planning.speed import plan_trip, trip_of

        with self.lock:
            g = self.state.guideway
            if g is None:
                return False
            try:
                plan = plan_trip(g, trip_of(g))
                advice = advise(g, self.state.doc if self.state.editable else None)
            except InputError as exc:
                self.message = f"⚠ cannot plan: {exc.one_line()}"
                self._show_status()
                return False
            self.plan, self.advice, self._plan_version = plan, advice, self.state.version
            self._show_plan()
            if self.quantity in scene_math.PLAN_QUANTITIES:
                self._drawn_version = -1
                self.redraw()
        return True

    def _show_plan(self) -> None:
        import viser.uplot as up

        p, d = self.plan, self.plan.as_dict()
        single = d["single_speed"]
        held = sorted({b["limit"] for b in d["binding"]})
        self.plan_md.content = "\n".join(
            [
                f"**Trip time {d['trip_time_s']:.1f} s** over {p.trip.distance_m:.0f} m, "
                f"top speed {d['max_speed_mps']:.1f} m/s "
                f"(jerk-free bound {d['jerk_free_time_s']:.1f} s).",
                "",
                f"One cruise speed for the same limits: {single['speed_mps']:.2f} m/s, "
                f"{single['trip_time_s']:.1f} s ({d['speedup_pct']:.1f} % slower).",
                "",
                f"Held below line speed by: {', '.join(held) or 'nothing'}.",
            ]
        )
        if self.plan_plot is not None:
            self.plan_plot.remove()
        line = np.full_like(p.d_m, p.criteria.line_speed_mps)
        with self.plan_tab:  # the plot belongs in its tab, below the Ride button
            self.plan_plot = self.server.gui.add_uplot(
                (p.d_m, p.v_mps, line),
                (
                    up.Series(label="distance [m]"),
                    up.Series(label="planned speed [m/s]", stroke="black", width=2),
                    up.Series(label="line speed [m/s]", stroke="gray", width=1),
                ),
                title="planned speed",
                aspect=1.6,
                scales={"x": up.Scale(time=False)},
                order=self.ride_btn.order + 0.5,
            )
        rows = [
            "| curve | R [m] | Ls [m] | R min | Ls min | costs [s] | binding |",
            "|---|---|---|---|---|---|---|",
        ]
        for c in self.advice["curves"]:
            name = f"pi[{c['pi']}]" if c["pi"] is not None else f"seg[{c['segment']}]"
            rows.append(
                f"| {name} | {c['radius_m']:.1f} | {c['spiral_m']:.1f} | {c['min_radius_m']:.1f} "
                f"| {c['min_spiral_m']:.1f} | {c['time_cost_s']:.2f} | {c['binding']} |"
            )
        self.advice_md.content = (
            f"At {self.advice['speed_mps']:.1f} m/s (line speed):\n\n" + "\n".join(rows)
        )
        for b in self._advice_buttons:
            b.remove()
        self._advice_buttons = []
        with self.advice_folder:
            for c in self.advice["curves"]:
                s = c["suggestion"]
                if s is None or not s["fits"]:
                    continue
                b = self.server.gui.add_button(
                    f"pi[{s['pi']}]: R {s['radius_m']:g} m, Ls {s['spiral_m']:g} m "
                    f"(saves {s['saves_s']:.2f} s)"
                )
                b.on_click(lambda _, s=s: self._clicked(self.apply_advice, s))
                self._advice_buttons.append(b)

    def apply_advice(self, suggestion: dict[str, Any]) -> bool:
        """Make one suggested change (one undo step) and plan again."""
        with self.lock:
            ok = self.state.set_point(
                int(suggestion["pi"]),
                radius_m=float(suggestion["radius_m"]),
                spiral_m=float(suggestion["spiral_m"]),
            )
            self.redraw()
            if ok:
                self.message = (
                    f"applied pi[{suggestion['pi']}]: radius {suggestion['radius_m']:g} m, "
                    f"spiral {suggestion['spiral_m']:g} m"
                )
                self.replan()
            self._show_status()
            return ok

    def ride_plan(self, wait: bool = False) -> None:
        """Simulate the plan (docs/planning.md, "Ride it") and play it back."""
        from atn_viz.sim.ride import ride_scenario

        if (self.plan is None or self._plan_version != self.state.version) and not self.replan():
            return
        self.simulate(wait, ride_scenario(self.plan))

    def _show_run(self) -> None:
        r = self.result
        assert r is not None
        self.time_slider.max = float(r.t_s[-1])
        self.play_time = 0.0
        self.time_slider.value = 0.0
        rows = ["| metric | value |", "|---|---|"]
        for k, v in flat_metrics(r.metrics).items():
            shown = f"{v:.4g}" if isinstance(v, float) else "-" if v is None else str(v)
            rows.append(f"| {metric_label(k)} | {shown} |")
        self.metrics_md.content = "\n".join(rows)
        import viser.uplot as up

        from atn_viz.viz.recording import SUSPENSION_SERIES

        data = [r.t_s, r["tracking_error_m"], np.degrees(r["q_rad"]), r["lateral_mps2"]]
        series = [
            up.Series(label="t [s]"),
            up.Series(label="tracking error [m]", stroke="#d62728"),
            up.Series(label="tilt [deg]", stroke="#1f77b4"),
            up.Series(label="lateral [m/s²]", stroke="#2ca02c"),
        ]
        # the suspension's joints, as the recording plots them (pitch, bounce, cabin roll)
        susp = self.run_scenario.vehicle.suspension if self.run_scenario else None
        for _path, key, scale, label, colour, joint in SUSPENSION_SERIES:
            if susp is not None and getattr(susp, joint) and key != "pitch_dot_radps":
                data.append(r[key] * scale)
                series.append(up.Series(label=label, stroke="#{:02x}{:02x}{:02x}".format(*colour)))
        # a sampled controller: what it read and believed against what happened
        if self.run_scenario is not None and self.run_scenario.sampled:
            for key, true, label, stroke in VIEW_SERIES:
                data.append(1000.0 * (r[key] - r[true]))
                series.append(up.Series(label=label, stroke=stroke))
        if self.run_plot is not None:
            self.run_plot.remove()
        with self.simulate_tab:
            self.run_plot = self.server.gui.add_uplot(
                tuple(data),
                tuple(series),
                title="run",
                aspect=1.6,
                scales={"x": up.Scale(time=False)},
                order=self.metrics_md.order - 0.5,
            )
        self.rrd_btn.visible = True
        self.vehicle_frame.visible = True
        self.estimate_frame.visible = self.run_scenario is not None and self.run_scenario.sampled
        self._pose(0.0)

    def advance(self, dt: float) -> None:
        r = self.result
        if r is None:
            return
        self.play_time += dt * float(self.speed.value)
        if self.play_time > r.t_s[-1]:
            self.play_time = 0.0
        self._pose(self.play_time)

    def _seek(self, t: float) -> None:
        if self.result is not None and abs(t - self.play_time) > 1e-6:
            self.play_time = float(t)
            self._pose(self.play_time)

    def _pose(self, t: float) -> None:
        r, scn = self.result, self.run_scenario
        if r is None or scn is None:
            return
        i = int(np.clip(np.searchsorted(r.t_s, t), 0, len(r.t_s) - 1))
        g = scn.guideway
        s = float(r["s_m"][i])
        fr = g.at(wrap_station(s, g.length_m, g.closed))
        self.vehicle_frame.position = fr.position_m[0]
        self.vehicle_frame.wxyz = _wxyz_from_rows(fr.R[0])
        # the cabin's own roll φ and pitch θ, its body down the hanger by the bounce
        # (docs/model.md, "Suspension"; a rigid cabin: φ = q, θ = b = 0)
        x, y, z, w = scene_math.cabin_quaternions_xyzw(
            r["cabin_roll_rad"][i : i + 1], r["pitch_rad"][i : i + 1]
        )[0]
        self.cabin_frame.wxyz = np.array([w, x, y, z])
        self.cabin_body.position = (0.0, 0.0, -CABIN_BODY_Z_M - float(r["bounce_m"][i]))
        if scn.sampled:  # the controller's estimate: its s along the guideway, its tilt q
            est = g.at(wrap_station(float(r["estimated_s_m"][i]), g.length_m, g.closed))
            self.estimate_frame.position = est.position_m[0]
            self.estimate_frame.wxyz = _wxyz_from_rows(est.R[0])
            q = float(r["estimated_q_rad"][i])
            self.estimate_cabin_frame.wxyz = np.array([np.cos(q / 2), np.sin(q / 2), 0.0, 0.0])
        if abs(self.time_slider.value - r.t_s[i]) > 0.05:
            self.time_slider.value = float(r.t_s[i])

    def _download_rrd(self, client: Any) -> None:
        if self.rrd_path is not None and self.rrd_path.exists():
            self._send(client, self.rrd_path.name, self.rrd_path.read_bytes())

    def _send(self, client: Any, name: str, content: bytes) -> None:
        target = client if client is not None else self.server
        target.send_file_download(name, content)

    def mesh_bytes(self) -> bytes:
        assert self.state.guideway is not None
        data = beam_mesh(self.state.guideway).export(file_type="glb")
        assert isinstance(data, bytes)
        return data

    # -- drawing ----------------------------------------------------------------------------
    def _build_scene_static(self) -> None:
        sc = self.server.scene
        self.vehicle_frame = sc.add_frame("/vehicle", show_axes=False, visible=False)
        sc.add_box(
            "/vehicle/bogie",
            color=(230, 120, 30),
            dimensions=(1.6, 0.9, 0.6),
            position=(0.0, 0.0, 0.45),
        )
        self.cabin_frame = sc.add_frame("/vehicle/cabin", show_axes=False)
        self.cabin_body = sc.add_box(
            "/vehicle/cabin/body",
            color=(40, 110, 200),
            dimensions=(2.2, 1.4, 1.6),
            position=(0.0, 0.0, -CABIN_BODY_Z_M),
        )
        # where the sampled controller believes the cabin is (its estimate of s and q)
        self.estimate_frame = sc.add_frame("/estimate", show_axes=False, visible=False)
        self.estimate_cabin_frame = sc.add_frame("/estimate/cabin", show_axes=False)
        self.estimate_cabin = sc.add_box(
            "/estimate/cabin/body",
            color=(250, 200, 60),
            dimensions=(2.2, 1.4, 1.6),
            position=(0.0, 0.0, -CABIN_BODY_Z_M),
            opacity=0.35,
        )
        self.problem_marker = sc.add_icosphere(
            "/problem", radius=4.0, color=PI_COLOUR_BAD, visible=False
        )
        self.check_marker = sc.add_icosphere(
            "/check_marker", radius=2.5, color=(255, 0, 200), visible=False
        )

    def redraw(self) -> None:
        """Bring the scene and panels up to date with the state (cheap when nothing changed),
        as one batch of messages (the server's loop woken once, not once a message)."""
        if self.state.version == self._drawn_version:
            return
        with self.server.atomic():
            self._redraw()

    def _redraw(self) -> None:
        st = self.state
        self._drawn_version = st.version
        g = st.guideway
        if g is not None:
            crit = g.criteria if isinstance(g.criteria, Criteria) else Criteria()
            drawn = (g, self.quantity, self.plan)
            before = self._scene_drawn
            if (
                before is None
                or before[0] is not g
                or before[1] != drawn[1]
                or before[2] is not drawn[2]
            ):  # the guideway or its colouring changed (not only the checks)
                self._scene_drawn = drawn
                arrays = self.scene_builder.build(g, crit)
                self.scene_arrays = arrays
                self._draw_guideway(g, arrays)
                self._draw_profile(arrays)
            self._draw_supports(g)
            self._draw_points()
            if self._checks_drawn is not st.report:  # the site's pieces go with its report
                self._checks_drawn = st.report
                self._draw_checks()
                self._draw_site_profile()
                self._draw_site_failures()
            self._sync_criteria()
        self._show_status()
        names = self._point_names()
        if names and tuple(self.point_pick.options) != names:
            self.point_pick.options = names
        if names:
            self.point_pick.value = names[min(self.selected, len(names) - 1)]
            self._select(self.point_pick.value)
        editable = st.editable
        for h in (self.radius, self.spiral, self.vcurve, self.add_btn, self.del_btn):
            h.disabled = not editable

    def _draw_guideway(self, g: Any, arrays: SceneArrays) -> None:
        """The beam, the coloured centreline and the ground from the scene's arrays."""
        sc = self.server.scene
        vertices = np.asarray(arrays.beam_vertices(), dtype=np.float32)
        key = (len(vertices), arrays.closed)
        faces_changed = self._beam_faces is None or self._beam_faces[0] != key
        if faces_changed:  # the triangles depend on the number of stations only
            self._beam_faces = (key, np.asarray(arrays.beam_faces(), dtype=np.uint32))
        assert self._beam_faces is not None
        p = arrays.position_m + 1.2 * arrays.Sz
        if self.quantity in scene_math.PLAN_QUANTITIES:
            if self.plan is None or self._plan_version != self.state.version:
                if self.dragging or not self.replan():
                    self.plan = None
            c = (
                scene_math.plan_colours(self.plan, arrays.s_m, self.quantity)
                if self.plan is not None
                else np.full((len(arrays.s_m), 3), scene_math.FREE_COLOUR, dtype=np.uint8)
            )
        elif self.quantity == "comfort margin":  # red where the margin runs out
            c = scene_math.colours(-arrays.values[self.quantity], -1.0, 0.2)
        else:
            c = scene_math.colours(arrays.values[self.quantity])
        segs = np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)
        cols = np.stack([c[:-1], c[1:]], axis=1)
        # an update of the nodes on screen is one message a property (adding one again is
        # four), and the client applies the beam's together
        with self.server.atomic():
            if self._beam is None:
                self._beam = sc.add_mesh_simple(
                    "/guideway/beam", vertices, self._beam_faces[1], color=BEAM_COLOUR
                )
            else:
                self._beam.vertices = vertices
                if faces_changed:
                    self._beam.faces = self._beam_faces[1]
            if self._centreline is None:
                self._centreline = sc.add_line_segments(
                    "/guideway/centreline", segs, cols, thickness=0.5
                )
            else:
                self._centreline.points = segs
                self._centreline.colors = cols
        lo_xy, hi_xy = arrays.position_m[:, :2].min(0), arrays.position_m[:, :2].max(0)
        # the grid's centre on its 100 m sections and its size in whole 200 m: its lines
        # stay where they are while a drag moves the guideway's extent a little
        centre = 100.0 * np.round(0.5 * (lo_xy + hi_xy) / 100.0)
        size = 200.0 * math.ceil((float(max(hi_xy - lo_xy)) + 200.0) / 200.0)
        if g.site is None:
            ground = (float(centre[0]), float(centre[1]), size)
            if self._ground_drawn != ground:
                self._ground_drawn = ground
                sc.add_grid(
                    "/ground",
                    width=size,
                    height=size,
                    position=(float(centre[0]), float(centre[1]), 0.0),
                    cell_size=10.0,
                    section_size=100.0,
                )
        else:
            self._draw_site(g.site, lo_xy - 100.0, hi_xy + 100.0)
        if not self._camera_set:  # the first view: the whole guideway from the south-west, above
            self._camera_set = True
            z = float(arrays.position_m[:, 2].mean())
            look = np.array([centre[0], centre[1], z])
            cam = self.server.initial_camera
            cam.look_at = look
            cam.position = look + np.array([-0.25, -0.6, 0.45]) * size
            cam.up = (0.0, 0.0, 1.0)
            cam.far = 20.0 * size
            cam.near = 0.5

    def _draw_supports(self, g: Any) -> None:
        """The site's columns (as its report placed them), else one every 30 m."""
        report, arrays = self.state.site_report, self.scene_arrays
        key = report if report is not None else arrays
        if self._supports_drawn is key or arrays is None:
            return
        self._supports_drawn = key
        supports = (
            site_scene.column_segments(report)
            if report is not None
            else scene_math.support_columns(arrays.s_m, arrays.position_m, g.length_m)
        )
        if len(supports) and self._supports is not None and len(supports) == self._supports_n:
            self._supports.points = supports.astype(np.float32)
        elif len(supports):
            self._supports = self.server.scene.add_line_segments(
                "/guideway/supports", supports.astype(np.float32), (120, 120, 120), thickness=0.35
            )
            self._supports_n = len(supports)

    def _draw_site(self, site: Any, xy_min: np.ndarray, xy_max: np.ndarray) -> None:
        """The terrain as a surface and the zones as outlines (docs/site.md, "The editor"):
        drawn again only when the site itself changed (a new file), not on every drag."""
        key = site_scene.drawn_key(site)
        if self._site_drawn == key:
            return
        self._site_drawn = key
        sc = self.server.scene
        with contextlib.suppress(KeyError):
            sc.remove_by_name("/ground")
        surface = site_scene.terrain_surface(site, xy_min, xy_max)
        for i, (faces, colour) in enumerate(site_scene.height_bands(surface)):
            sc.add_mesh_simple(
                f"/site/terrain/band{i}",
                surface.vertices,
                faces,
                color=colour,
                opacity=0.9,
                flat_shading=False,
            )
        segments, colours = site_scene.zone_outlines(site)
        if len(segments):
            sc.add_line_segments("/site/zones", segments.astype(np.float32), colours, thickness=2.0)

    def _draw_points(self) -> None:
        """PI gizmos, labels and dots; reused while the count is unchanged, so a drag in
        progress is never interrupted by its own gizmo being replaced."""
        sc = self.server.scene
        pts = self.state.points
        bad = self.state.problem.point if self.state.problem else None
        if len(self._pi_handles) != len(pts):
            for ctl, _, _ in self._pi_handles:
                ctl.remove()  # its label and dot are its children and go with it
            self._pi_handles = []
            for i in range(len(pts)):
                ctl = sc.add_transform_controls(
                    f"/pi/{i}",
                    scale=12.0,
                    disable_rotations=True,
                    translation_limits=((-1e5, 1e5), (-1e5, 1e5), (-100.0, 500.0)),
                )
                ctl.on_update(lambda event, i=i, c=ctl: self._gizmo_moved(i, c, event.phase))
                label = sc.add_label(f"/pi/{i}/label", f"PI {i}", position=(0.0, 0.0, 4.0))
                dot = sc.add_icosphere(f"/pi/{i}/dot", radius=1.5, color=PI_COLOUR_OK)
                self._pi_handles.append((ctl, label, dot))
        for i, (pt, (ctl, label, dot)) in enumerate(zip(pts, self._pi_handles, strict=True)):
            pos = np.asarray(pt["position_m"], dtype=float)
            if np.linalg.norm(np.asarray(ctl.position) - pos) > 1e-9:
                ctl.position = pos
            ctl.visible = self.state.editable
            text = (
                f"PI {i}"
                + (f"  R {pt['radius_m']:g} m" if "radius_m" in pt else "")
                + ("  ⚠" if i == bad else "")
            )
            if label.text != text:
                label.text = text
            colour = PI_COLOUR_BAD if i == bad else PI_COLOUR_OK
            if tuple(dot.color) != colour:
                dot.color = colour
        if bad is not None and bad < len(pts):
            self.problem_marker.position = np.asarray(pts[bad]["position_m"], dtype=float)
            self.problem_marker.visible = True
        else:
            self.problem_marker.visible = False

    def _draw_checks(self) -> None:
        rep = self.state.report
        if rep is None:
            return
        rows = ["| check | result | worst | limit | at s [m] |", "|---|---|---|---|---|"]
        for c in rep.checks:
            # ✓ and ✗ are in DejaVu Sans, which every Debian browser has (no emoji font needed)
            result = "skip" if c.skipped else ("✓ pass" if c.passed else "✗ **FAIL**")
            val, lim, at = c.cells(digits=3, none="–")
            rows.append(f"| {c.name} | {result} | {val} | {lim} | {at} |")
        self.checks_md.content = "\n".join(rows)
        for b in self._check_buttons:
            b.remove()
        self._check_buttons = []
        with self.checks_folder:
            for c in rep.checks:
                if not c.passed and c.at_s_m is not None:
                    b = self.server.gui.add_button(
                        f"Show {c.name} at s = {c.at_s_m:.1f} m", color="red"
                    )
                    b.on_click(lambda e, s=c.at_s_m: self._show_station_clicked(s, e.client))
                    self._check_buttons.append(b)

    def _show_station_clicked(self, s_m: float, client: Any) -> None:
        self.show_station(s_m, client)

    def show_station(self, s_m: float, client: Any = None) -> np.ndarray:
        """Mark station ``s_m`` and move the camera(s) there; returns the marked point."""
        g = self.state.guideway
        assert g is not None
        fr = g.at(wrap_station(s_m, g.length_m, g.closed))
        p = fr.position_m[0]
        self.check_marker.position = p
        self.check_marker.visible = True
        clients = [client] if client is not None else list(self.server.get_clients().values())
        for cl in clients:
            cl.camera.look_at = p
            cl.camera.position = (
                p - 40.0 * fr.R[0, 0] + 25.0 * fr.R[0, 1] + 25.0 * np.array([0, 0, 1.0])
            )
        return np.asarray(p)

    def _draw_profile(self, arrays: SceneArrays) -> None:
        import viser.uplot as up

        data: tuple[Any, ...] = (arrays.s_m, arrays.values["curvature"])
        series = [up.Series(label="s [m]"), up.Series(label="curvature [1/km]", stroke="#1f77b4")]
        if self.quantity in arrays.values and self.quantity != "curvature":  # once each
            data = (*data, arrays.values[self.quantity])
            label = f"{self.quantity} [{scene_math.UNITS[self.quantity]}]"
            series.append(up.Series(label=label, stroke="#d62728"))
        labels = tuple(s["label"] for s in series)
        if self.profile_plot is not None and labels == self._profile_labels:
            self.profile_plot.data = data  # the same series: their data, one message
            return
        self._profile_labels = labels
        if self.profile_plot is not None:
            self.profile_plot.remove()
        with self.check_tab:
            self.profile_plot = self.server.gui.add_uplot(
                data,
                tuple(series),
                title="along the guideway",
                aspect=1.6,
                scales={"x": up.Scale(time=False)},
                order=self.checks_md.order + 0.5,
            )

    def _draw_site_failures(self) -> None:
        """The site's failing stretches in red along the beam (none: nothing drawn)."""
        g, report = self.state.guideway, self.state.site_report
        segments = (
            site_scene.failing_segments(g, g.site, report)  # type: ignore[arg-type]
            if g is not None and report is not None
            else np.zeros((0, 2, 3))
        )
        if len(segments):
            self.site_failures = self.server.scene.add_line_segments(
                "/site/failures", segments.astype(np.float32), (230, 30, 30), thickness=6.0
            )
        elif self.site_failures is not None:
            self.site_failures.remove()
            self.site_failures = None

    def _draw_site_profile(self) -> None:
        """The beam's underside, the cabin's envelope and the ground along the guideway."""
        import viser.uplot as up

        g, report = self.state.guideway, self.state.site_report
        if self.site_plot is not None:
            self.site_plot.remove()
            self.site_plot = None
        if g is None or report is None:
            return
        s = np.linspace(0.0, g.length_m, 1200)
        assert isinstance(g.site, Site)
        lines = site_scene.profile_lines(g, g.site, report, s)
        with self.check_tab:
            self.site_plot = self.server.gui.add_uplot(
                (s, lines["underside_m"], lines["envelope_m"], lines["ground_m"]),
                (
                    up.Series(label="s [m]"),
                    up.Series(label="beam underside [m]", stroke="#4d4d4d"),
                    up.Series(label="cabin envelope [m]", stroke="#b07f00"),
                    up.Series(label="ground [m]", stroke="#2e6b2e"),
                ),
                title="profile on the site",
                aspect=1.6,
                scales={"x": up.Scale(time=False)},
                order=self.checks_md.order + 0.6,
            )

    def _show_status(self) -> None:
        st = self.state
        lines = []
        g = st.guideway
        if g is not None:
            passed = st.report.passed if st.report else None
            verdict = "all checks pass" if passed else "some checks fail (see Check)"
            if st.report_stale:
                verdict += " (checking the drag…)"
            ro = "" if st.editable else " — read-only layout (view, validate, simulate)"
            lines.append(f"**{g.name}**: {g.length_m:.1f} m, {len(st.points)} PIs, {verdict}{ro}")
        if st.problem is not None:
            lines.append(f"⚠ {st.problem.message} — the last valid guideway stays on screen")
        if self.message:
            lines.append(self.message)
        if st.autosave_enabled:
            lines.append(f"autosave: `{st.autosave_path}`")
        self.status.content = "  \n".join(lines)


def _is_wildcard(host: str) -> bool:
    """``0.0.0.0``, ``::`` or empty: every interface."""
    try:
        return not host or ipaddress.ip_address(host).is_unspecified
    except ValueError:  # a host name
        return False


def run_editor(
    path: Path | None, host: str = "127.0.0.1", port: int = 8080, alignment: str | None = None
) -> None:
    """``atn-viz editor``: open ``path`` (default: the demo loop; ``alignment`` of an IFC or
    LandXML file) and serve until Ctrl-C."""
    from atn_viz.resources import default_guideway

    target = path or default_guideway()
    state = EditorState.open(target, alignment, workdir=Path.cwd())
    if path is None:  # the shipped file stays untouched: autosave into the working directory
        state.path = None
    app = EditorApp(state, host=host, port=port)
    shown = "127.0.0.1" if _is_wildcard(host) else host  # a browser cannot open 0.0.0.0
    print(f"atn-viz editor: http://{shown}:{app.port}  (Ctrl-C to stop)", flush=True)
    app.simulate()
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        app.stop()


__all__ = ["EditorApp", "run_editor"]
