"""Reading scenario TOML files (docs/formats.md, "Scenario file") into :class:`Scenario`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from atn_viz import limits
from atn_viz.control.settings import (
    CONTROLLER_KINDS,
    CONTROLLER_MODELS,
    ESTIMATORS,
    PROFILE_KINDS,
    SENSOR_NOISE,
    Actuators,
    Controller,
    OpenLoop,
    PlannedProfile,
    Profile,
    Sensors,
)
from atn_viz.dynamics.forces import WindGust
from atn_viz.dynamics.vehicle import MODELS, SUSPENSION_RANGES, Suspension, Vehicle
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Guideway
from atn_viz.io.fields import Fields, file_problem, parse_toml, read_input_text
from atn_viz.io.guideway_file import load_guideway
from atn_viz.scenario import SOLVER_METHODS, Initial, Scenario, Solver

_VEHICLE_FLOATS = (
    "bogie_mass_kg",
    "cabin_mass_kg",
    "arm_length_m",
    "davis_c0_N",
    "davis_c1_Ns_per_m",
    "davis_c2_Ns2_per_m2",
    "arm_damping_Nms",
    "gravity_mps2",
)


def load_scenario(path: str | Path) -> tuple[Scenario, Guideway | None]:
    """Read a scenario file; returns it and the controller's guideway if it names its own."""
    path = Path(path)
    source = str(path)
    text = read_input_text(path)  # read once: parsed, and kept for the recording
    data = parse_toml(text, source)
    try:
        return scenario_from_dict(data, source, path.parent, text)
    except InputError as exc:
        if exc.source:
            raise
        raise exc.located(source) from None


def load_vehicle(path: str | Path) -> Vehicle:
    """A scenario file's ``[vehicle]``, read and checked as :func:`load_scenario` reads it,
    without the rest (its guideway, a planned profile: a plan of the whole trip)."""
    path = Path(path)
    source = str(path)
    data = parse_toml(read_input_text(path), source)
    try:
        return _vehicle(Fields(data, source).take_table("vehicle"))
    except InputError as exc:
        if exc.source:
            raise
        raise exc.located(source) from None


def _guideway(f: Fields, key: str, base: Path) -> Guideway:
    """The guideway a ``guideway =`` key names; ``alignment =`` beside it picks one of an
    IFC or LandXML file's alignments."""
    name = f.take_str(key)
    gpath = base / name
    why = file_problem(gpath)
    if why:
        raise f.error(key, f"guideway file {why}: {gpath}")
    alignment = f.take_str("alignment") if f.has("alignment") else None
    return load_guideway(gpath, alignment)


def _check_model_guideway(ctrl: Fields, model: Guideway, plant: Guideway) -> None:
    """The controller's own guideway must cover every station the plant's reaches, and
    wrap (closed) exactly when the plant's does; its shape may differ (model mismatch)."""
    kinds = {True: "closed", False: "open"}
    if model.closed != plant.closed:
        raise ctrl.error(
            "guideway",
            f"is {kinds[model.closed]} where the plant's guideway is {kinds[plant.closed]}: "
            "the controller's model would not follow the vehicle's stations",
        )
    if model.length_m < plant.length_m - limits.MIN_LENGTH_M:
        raise ctrl.error(
            "guideway",
            f"is {model.length_m:.6g} m long, shorter than the plant's guideway "
            f"({plant.length_m:.6g} m): the controller's model would run off its end",
        )


def _planned(pf: Fields, guideway: Guideway, start_s: float, source: str) -> PlannedProfile:
    """``[profile] kind = "planned"``: the minimum-time plan from ``initial.s_m`` to
    ``to_s_m`` (docs/planning.md) within the guideway's ``[criteria]``, any of whose keys
    the table may set for this ride."""
    from dataclasses import fields, replace

    from atn_viz.geometry.criteria import Criteria
    from atn_viz.planning.speed import SCENARIO_KEYS, plan_trip, profile_of, trip_of

    to_s = pf.take_float("to_s_m", None)
    stops: tuple[float, ...] = ()
    if pf.has("stops_s_m"):
        raw = pf.data.get("stops_s_m")
        stops = pf.take_vector("stops_s_m", len(raw) if isinstance(raw, list) else -1)
    dwell = pf.take_float("dwell_s", None, nonnegative=True)
    criteria = guideway.criteria if isinstance(guideway.criteria, Criteria) else Criteria()
    changes = {}
    for f in fields(Criteria):
        if f.name != "design_speed_mps" and pf.has(f.name):
            changes[f.name] = pf.take_float(f.name, positive=True)
    try:
        criteria = replace(criteria, **changes)
        trip = trip_of(guideway, start_s, to_s, stops, dwell, SCENARIO_KEYS)
        return profile_of(plan_trip(guideway, trip, criteria))
    except InputError as exc:
        key = (
            exc.key
            if exc.key and "." in exc.key
            else f"profile.{exc.key}"
            if exc.key
            else "profile"
        )
        raise InputError(exc.message, source, key) from None


def _vehicle(f: Fields | None, base: Vehicle | None = None, allow_model: bool = True) -> Vehicle:
    defaults = base or Vehicle()
    if f is None:
        return defaults
    values: dict[str, Any] = {}
    for name in _VEHICLE_FLOATS:
        positive = name in ("bogie_mass_kg", "cabin_mass_kg", "arm_length_m", "gravity_mps2")
        values[name] = f.take_float(
            name, getattr(defaults, name), positive=positive, nonnegative=not positive
        )
    if allow_model:
        values["model"] = f.take_str("model", defaults.model, MODELS)
    if f.has("arm_friction"):
        values["arm_friction"] = f.take_vector("arm_friction", 6)
    if allow_model:
        values["suspension"] = _suspension(f.take_table("suspension"))
    else:  # a controller's model: the rigid one (docs/model.md, "Suspension")
        if f.has("suspension"):
            raise f.error("suspension", "the controller's model is rigid: no suspension here")
        values["suspension"] = None
    f.done()
    if values["suspension"] is not None and values.get("model") == "planar":
        raise f.error("model", 'the planar model is rigid: [vehicle.suspension] needs "general"')
    try:
        return defaults.replace(**values)
    except InputError as exc:
        raise exc.located(f.source, f.prefix) from None


def _suspension(f: Fields | None) -> Suspension | None:
    """``[vehicle.suspension]``: each key optional, checked against its range."""
    if f is None:
        return None
    values = {name: f.take_float(name, None) for name in SUSPENSION_RANGES}
    f.done()
    try:
        return Suspension(**values)
    except InputError as exc:
        raise exc.located(f.source, f.prefix) from None


def _sensors(f: Fields | None) -> Sensors | None:
    """``[sensors]``: a noise per measured column, the seed, the estimator."""
    if f is None:
        return None
    values: dict[str, Any] = {
        name: f.take_float(name, 0.0, nonnegative=True, maximum=top)
        for name, top in SENSOR_NOISE.items()
    }
    seed = f.take_float("seed", 0, nonnegative=True, maximum=2.0**53)
    if seed != int(seed):
        raise f.error("seed", f"expected an integer, got {seed:g}")
    values["seed"] = int(seed)
    values["estimator"] = f.take_str("estimator", "none", ESTIMATORS)
    for name in ("disturbance_accel_mps2", "disturbance_tilt_accel_radps2"):
        if f.has(name):
            values[name] = f.take_float(name, positive=True)
    f.done()
    try:
        return Sensors(**values)
    except InputError as exc:
        raise exc.located(f.source, f.prefix) from None


def _actuators(f: Fields | None) -> Actuators | None:
    """``[actuators]``: force and torque limits and their rate limits, each optional."""
    if f is None:
        return None
    names = (
        "max_propulsion_N",
        "max_tilt_torque_Nm",
        "max_propulsion_rate_Nps",
        "max_tilt_torque_rate_Nmps",
    )
    values = {name: f.take_float(name, None, positive=True) for name in names}
    f.done()
    try:
        return Actuators(**values)
    except InputError as exc:
        raise exc.located(f.source, f.prefix) from None


def scenario_from_dict(
    data: dict[str, Any], source: str = "<scenario>", base: Path | None = None, text: str = ""
) -> tuple[Scenario, Guideway | None]:
    base = base or Path.cwd()
    top = Fields(data, source)
    guideway = _guideway(top, "guideway", base)
    name = top.take_str("name", Path(source).stem)
    duration = top.take_float("duration_s", None, positive=True)  # planned: the plan's own
    rate = top.take_float("output_rate_hz", 100.0, positive=True)
    vehicle = _vehicle(top.take_table("vehicle"))
    ini = top.take_table("initial")
    initial = Initial()
    if ini is not None:
        initial = Initial(
            ini.take_float("s_m", 0.0),
            ini.take_float("s_dot_mps", 0.0),
            ini.take_float("q_rad", 0.0),
            ini.take_float("q_dot_radps", 0.0),
        )
        ini.done()
    ctrl = top.take_table("controller")
    kind = "open_loop"
    controller = None
    controller_guideway = None
    if ctrl is not None:
        kind = ctrl.take_str("kind", "feedback_linearization", CONTROLLER_KINDS)
        if kind == "open_loop":
            for key in (
                "feedforward",
                "bogie_poles",
                "tilt_poles",
                "model",
                "vehicle",
                "rate_hz",
                "delay_s",
            ):
                if ctrl.has(key):
                    raise ctrl.error(
                        key, 'only for kind = "feedback_linearization", not "open_loop"'
                    )
        else:
            model = ctrl.take_str("model", "planar", CONTROLLER_MODELS)
            bogie = ctrl.take_vector("bogie_poles", 2, (-12.0, -12.0))
            tilt = ctrl.take_vector("tilt_poles", 2) if ctrl.has("tilt_poles") else None
            ff = ctrl.take_bool("feedforward", False)
            preview = ctrl.take_float("tilt_preview_s", 0.0, nonnegative=True)
            rate_hz = ctrl.take_float("rate_hz", None, positive=True)
            delay = ctrl.take_float("delay_s", 0.0, nonnegative=True)
            cv = ctrl.take_table("vehicle")
            model_vehicle = _vehicle(cv, vehicle, allow_model=False) if cv is not None else None
            if ctrl.has("guideway"):
                controller_guideway = _guideway(ctrl, "guideway", base)
                _check_model_guideway(ctrl, controller_guideway, guideway)
            try:
                controller = Controller(
                    model,
                    (bogie[0], bogie[1]),
                    None if tilt is None else (tilt[0], tilt[1]),
                    ff,
                    model_vehicle,
                    preview,
                    rate_hz,
                    delay,
                )
            except InputError as exc:
                raise exc.located(source, "controller") from None
        ctrl.done()
    ol = top.take_table("open_loop")
    open_loop = None
    if kind == "open_loop":
        open_loop = OpenLoop()
        if ol is not None:
            open_loop = OpenLoop(
                ol.take_float("propulsion_N", 0.0), ol.take_float("tilt_torque_Nm", 0.0)
            )
            ol.done()
    elif ol is not None:
        raise top.error("open_loop", 'only with [controller] kind = "open_loop"')
    pf = top.take_table("profile")
    profile: Profile | PlannedProfile | None = None
    if pf is not None and pf.take_str("kind", "ramp", PROFILE_KINDS) == "planned":
        profile = _planned(pf, guideway, initial.s_m, source)
        pf.done()
        if kind == "open_loop":
            raise top.error(
                "profile", 'a [profile] needs [controller] kind = "feedback_linearization"'
            )
    elif pf is not None:
        try:
            profile = Profile(
                pf.take_float("max_accel_mps2", positive=True),
                pf.take_float("cruise_speed_mps", positive=True),
                pf.take_float("distance_m", positive=True),
                pf.take_float("dwell_s", 0.0, nonnegative=True),
            )
        except InputError as exc:
            raise exc.located(source, "profile") from None
        pf.done()
        if kind == "open_loop":
            raise top.error(
                "profile", 'a [profile] needs [controller] kind = "feedback_linearization"'
            )
    winds = []
    for w in top.take_tables("wind"):
        d = w.take_vector("direction", 3, (0.0, 1.0, 0.0))
        try:
            winds.append(
                WindGust(
                    w.take_float("peak_N"),
                    w.take_float("start_s", nonnegative=True),
                    w.take_float("end_s", positive=True),
                    (d[0], d[1], d[2]),
                )
            )
        except InputError as exc:
            raise exc.located(source, w.prefix) from None
        w.done()
    sv = top.take_table("solver")
    solver = Solver()
    if sv is not None:
        try:
            solver = Solver(
                sv.take_str("method", "DOP853", SOLVER_METHODS),
                sv.take_float("rtol", 1e-10, positive=True),
                sv.take_float("atol", 1e-10, positive=True),
            )
        except InputError as exc:
            raise exc.located(source, "solver") from None
        sv.done()
    sensors = _sensors(top.take_table("sensors"))
    actuators = _actuators(top.take_table("actuators"))
    top.done()
    if duration is None:
        if not isinstance(profile, PlannedProfile):
            raise InputError("duration_s is missing", source, "duration_s")
        duration = profile.duration_s + profile.settle_s
    scenario = Scenario(
        guideway=guideway,
        duration_s=duration,
        output_rate_hz=rate,
        vehicle=vehicle,
        initial=initial,
        open_loop=open_loop,
        controller=controller,
        profile=profile,
        winds=tuple(winds),
        solver=solver,
        sensors=sensors,
        actuators=actuators,
        name=name,
        source=source,
        text=text,
    )
    return scenario, controller_guideway
