"""Riding a plan: the controlled vehicle on the planned profile (a reference, as the control
profile is), and how close the ride keeps to the planned limits (docs/planning.md, "Ride it")."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from atn_viz.planning.speed import Plan, profile_of

#: the shipped scenario whose vehicle, controller and gust ride a plan
RIDE_TEMPLATE = "planned_demo.toml"


def ride_scenario(plan: Plan) -> Any:
    """:data:`RIDE_TEMPLATE` on the plan's guideway, riding the plan from its start."""
    return ride_scenario_for(
        plan.guideway, profile_of(plan), f"{plan.guideway.name}, planned ride", plan.trip.from_s_m
    )


def ride_vehicle() -> Any:
    """:data:`RIDE_TEMPLATE`'s vehicle (what a fleet's trips are scored for; its ``[vehicle]``
    alone: the template's planned profile, a plan of the demo loop, is not made for it)."""
    from atn_viz.io.scenario_file import load_vehicle
    from atn_viz.resources import scenarios_dir

    return load_vehicle(scenarios_dir() / RIDE_TEMPLATE)


def ride_scenario_for(guideway: Any, profile: Any, name: str, from_s_m: float = 0.0) -> Any:
    """:data:`RIDE_TEMPLATE`'s vehicle, controller and gust on ``guideway``, riding
    ``profile`` (a :class:`~atn_viz.control.settings.PlannedProfile`) from ``from_s_m``."""
    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.resources import scenarios_dir
    from atn_viz.scenario import Initial

    template, _ = load_scenario(scenarios_dir() / RIDE_TEMPLATE)
    return replace(
        template,
        name=name,
        guideway=guideway,
        initial=Initial(s_m=from_s_m),
        profile=profile,
        duration_s=profile.duration_s + profile.settle_s,
        source="",
        text="",
    )


def ride_ratios(result: Any, plan: Plan) -> dict[str, float]:
    """The planned limits measured on the ride, each as its largest value / limit.

    From the simulated bogie and cabin: speed, acceleration ``s̈`` and jerk, the tilt ``q``
    and roll rate ``q̇`` of the cabin, the lateral specific force the passenger feels in
    the cabin, lateral jerk ``d(ṡ² k_z)/dt`` and vertical acceleration ``ṡ² |k_y|`` on the
    guideway the vehicle actually rode.
    """
    c = plan.criteria
    g = plan.guideway
    t = result.t_s
    s = np.mod(result["s_m"], g.length_m) if g.closed else np.clip(result["s_m"], 0, g.length_m)
    fr = g.evaluate(s)
    v = result["s_dot_mps"]
    lateral_accel = v * v * fr.k_1pm[:, 2]
    lateral_jerk = np.gradient(lateral_accel, t)
    a = result["s_ddot_mps2"]
    return {
        "line_speed": float(np.max(v)) / c.line_speed_mps,
        "tilt": float(np.max(np.abs(result["q_rad"]))) / math.radians(c.max_tilt_deg),
        "lateral_accel": float(np.max(np.abs(result["lateral_mps2"]))) / c.max_lateral_accel_mps2,
        "vertical_accel": float(np.max(v * v * np.abs(fr.k_1pm[:, 1]))) / c.max_vertical_accel_mps2,
        "lateral_jerk": float(np.max(np.abs(lateral_jerk))) / c.max_lateral_jerk_mps3,
        "roll_rate": float(np.max(np.abs(result["q_dot_radps"])))
        / math.radians(c.max_roll_rate_degps),
        "max_accel": float(np.max(a)) / c.max_accel_mps2,
        "max_decel": float(np.max(-a)) / c.max_decel_mps2,
        "max_jerk": float(np.max(np.abs(result["jerk_mps3"]))) / c.max_jerk_mps3,
    }


def ride(plan: Plan, engine: str = "auto", progress: Any = None) -> tuple[Any, Any]:
    """Simulate the plan; returns the result and the scenario it ran."""
    from atn_viz.sim.runner import Simulation

    scenario = ride_scenario(plan)
    result = Simulation(scenario, engine=engine).run(progress)
    return result, scenario
