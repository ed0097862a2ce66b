"""An outside witness: the same vehicle built in MuJoCo on the thesis circle, driven by the
same forces, agrees with atn-viz's general model (docs/studies.md, "An outside witness").

MuJoCo knows nothing of atn-viz's equations: the bogie is a particle at the end of a 100 m
rotating arm (the circle), the cabin a particle hanging 0.75 m below it on a hinge along
the tangent (the tilt), propulsion a motor on the arm's hinge (torque ``F_P r0``), the tilt
torque a motor on the tilt hinge, arm damping the hinge's own damping. Its RK4 at a
1 ms step. With the pitch joint (docs/model.md, "Suspension") the cabin hangs from a second
hinge inside the tilt hinge, along the tilted arm's lateral axis, with MuJoCo's own joint
stiffness and damping for the pitch spring, against atn-viz's suspended model run by the
simulator (the compiled engine, DOP853 at rtol 1e-10).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip(
    "mujoco", reason="the outside witness needs mujoco (pip install mujoco)"
)

from atn_viz.control.settings import OpenLoop  # noqa: E402
from atn_viz.io.scenario_file import load_scenario  # noqa: E402
from atn_viz.sim.runner import Simulation  # noqa: E402

STUDY_1 = Path(__file__).resolve().parent.parent / "scenarios" / "planar_comparison.toml"
#: MuJoCo's step (RK4) and the comparison's span
STEP_S, DURATION_S = 1e-3, 60.0
#: the issue's bound, m and rad
AGREE = 1e-6
#: MuJoCo bodies need an inertia; the particles get one this small (kg m²)
POINT = 1e-9


def _mujoco_model(
    r0: float, l_c: float, m_b: float, m_c: float, g: float, c_c: float, pitch: str = ""
) -> str:
    """The vehicle on its arm; ``pitch`` the pitch hinge's spring and damping attributes
    (a hinge about the arm's lateral axis, −x at the bogie, between tilt hinge and cabin)."""
    cabin = f'<inertial pos="0 0 {-l_c}" mass="{m_c}" diaginertia="{POINT} {POINT} {POINT}"/>'
    if pitch:
        cabin = f"""<inertial pos="0 0 0" mass="{POINT}" diaginertia="{POINT} {POINT} {POINT}"/>
          <body name="hanger">
            <joint name="pitch" type="hinge" axis="-1 0 0" {pitch}/>
            {cabin}
          </body>"""
    return f"""
<mujoco>
  <option timestep="{STEP_S}" integrator="RK4" gravity="0 0 {-g}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="arm">
      <joint name="around" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{POINT}" diaginertia="{POINT} {POINT} {POINT}"/>
      <body name="bogie" pos="{r0} 0 0">
        <inertial pos="0 0 0" mass="{m_b}" diaginertia="{POINT} {POINT} {POINT}"/>
        <body name="cabin">
          <joint name="tilt" type="hinge" axis="0 1 0" damping="{c_c}"/>
          {cabin}
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="propulsion" joint="around" gear="{r0}"/>
    <motor name="tilt_torque" joint="tilt"/>
  </actuator>
</mujoco>"""


def _witness(propulsion_N, tilt_torque_Nm, damping_Nms, suspension=None):
    """Study 1's first 60 s with these forces and arm damping (and a pitch hinge where
    ``suspension`` has one), run by atn-viz and by MuJoCo: atn-viz's result and MuJoCo's
    ``s``, ``q``, ``q̇`` and pitch (zero without the hinge) at its samples, (4, n)."""
    base, _ = load_scenario(STUDY_1)
    v = base.vehicle.replace(model="general", arm_damping_Nms=damping_Nms, suspension=suspension)
    scenario = replace(
        base,
        duration_s=DURATION_S,
        winds=(),
        vehicle=v,
        open_loop=OpenLoop(propulsion_N, tilt_torque_Nm),
    )
    ours = Simulation(scenario).run()
    r0 = 1.0 / abs(float(scenario.guideway.evaluate(np.array([0.0])).k_1pm[0, 2]))
    pitch = ""
    if suspension is not None:
        pitch = (
            f'stiffness="{suspension.pitch_stiffness_Nm_per_rad}" '
            f'damping="{suspension.pitch_damping_Nms}"'
        )
    model = mujoco.MjModel.from_xml_string(
        _mujoco_model(
            r0,
            v.arm_length_m,
            v.bogie_mass_kg,
            v.cabin_mass_kg,
            v.gravity_mps2,
            damping_Nms,
            pitch,
        )
    )
    data = mujoco.MjData(model)
    data.qvel[0] = scenario.initial.s_dot_mps / r0
    data.ctrl[:] = (propulsion_N, tilt_torque_Nm)
    per_sample = round(1.0 / (scenario.output_rate_hz * STEP_S))

    def now():
        theta = data.qpos[2] if pitch else 0.0
        return data.qpos[0] * r0, data.qpos[1], data.qvel[1], theta

    theirs = [now()]
    for _ in range(len(ours.t_s) - 1):
        mujoco.mj_step(model, data, nstep=per_sample)
        theirs.append(now())
    assert data.time == pytest.approx(DURATION_S, abs=1e-9)
    return ours, np.array(theirs).T


@pytest.mark.parametrize(
    "propulsion_N, tilt_torque_Nm, damping_Nms",
    [(0.0, 0.0, 0.0), (250.0, 20.0, 30.0)],
    ids=["study 1, free", "propelled, torqued, damped"],
)
def test_mujoco_rides_the_circle_as_atn_viz_does(propulsion_N, tilt_torque_Nm, damping_Nms):
    """Study 1's open-loop run (its first 60 s, before the gust) and a run driven by
    constant propulsion and tilt torque with arm damping: ``s``, ``q`` and ``q̇`` agree
    within 1e-6 (measured: about 4e-10 m, 5e-8 rad and 1e-9 rad)."""
    ours, (s, q, q_dot, _) = _witness(propulsion_N, tilt_torque_Nm, damping_Nms)
    assert np.ptp(ours["q_rad"]) > 0.5  # the cabin swings out and back: a real test
    assert np.max(np.abs(s - ours["s_m"])) < AGREE
    assert np.max(np.abs(q - ours["q_rad"])) < AGREE
    assert np.max(np.abs(q_dot - ours["q_dot_radps"])) < 10 * AGREE


@pytest.mark.parametrize(
    "propulsion_N, tilt_torque_Nm, damping_Nms, pitch_stiffness, pitch_damping",
    [(0.0, 0.0, 0.0, 2000.0, 0.0), (250.0, 20.0, 30.0, 500.0, 40.0)],
    ids=["study 1, pitch spring", "propelled, torqued, damped pitch"],
)
def test_mujoco_swings_the_pitch_hinge_as_atn_viz_does(
    propulsion_N, tilt_torque_Nm, damping_Nms, pitch_stiffness, pitch_damping
):
    """The pitch joint with its spring (issue 24 part 4): study 1's open-loop run (its first
    60 s) with an undamped pitch spring, and a propelled, torqued run with a damped one:
    ``s``, ``q`` and the pitch angle agree within 1e-6 (m, rad) (measured: 1.7e-9 m,
    2.8e-8 rad, 9.1e-9 rad with the pitch swinging 0.43 rad; 3.8e-10 m, 4.0e-10 rad,
    1.4e-10 rad swinging 0.18 rad)."""
    from atn_viz.dynamics.vehicle import Suspension

    susp = Suspension(pitch_stiffness_Nm_per_rad=pitch_stiffness, pitch_damping_Nms=pitch_damping)
    ours, (s, q, _, theta) = _witness(propulsion_N, tilt_torque_Nm, damping_Nms, susp)
    assert np.ptp(ours["pitch_rad"]) > 5e-3 and np.ptp(ours["q_rad"]) > 0.5  # a real swing
    errors = (
        np.max(np.abs(s - ours["s_m"])),
        np.max(np.abs(q - ours["q_rad"])),
        np.max(np.abs(theta - ours["pitch_rad"])),
    )
    assert max(errors) < AGREE
