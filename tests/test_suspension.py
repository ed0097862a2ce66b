"""The suspended model (docs/model.md, "Suspension"): the closed form agrees with the
KanesMethod derivation, reduces to the rigid model, conserves energy, and a free pitch
hinge settles where a pendulum on an accelerating support does."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from dynamics_support import frame_rows, random_inputs

from atn_viz.dynamics.derivation import sympy_suspended_accelerations
from atn_viz.dynamics.forces import WindGust
from atn_viz.dynamics.general import (
    cabin_kinematics,
    general_mass_forcing,
    solve_2x2,
    vehicle_mass_forcing,
)
from atn_viz.dynamics.suspended import (
    rigid_projection,
    solve_arrow,
    state_rate,
    suspended_accelerations,
    suspended_cabin,
    suspended_energy,
    suspended_mass_forcing,
)
from atn_viz.dynamics.vehicle import Suspension, Vehicle
from atn_viz.errors import InputError
from atn_viz.geometry.stations import wrap_station
from atn_viz.geometry.track import Track
from atn_viz.io.scenario_file import load_scenario
from atn_viz.sim.runner import Simulation

#: closed form against sympy, relative to the size of each equation's terms (the issue's;
#: measured at most 3.8e-14 over the ten cases below)
AGREEMENT = 1e-10
#: closed form against itself where the reduction is exact (rounding of the same sums)
EXACT = 1e-12
#: (roll compliance, pitch, bounce): every joint, each alone, and pitch with bounce
COMBINATIONS = [
    (True, True, True),
    (True, False, False),
    (False, True, False),
    (False, False, True),
    (False, True, True),
]


def _suspension(roll: bool, pitch: bool, bounce: bool, rng, n):
    """Random joint numbers (arrays) and the flags as ``Suspension.parameters`` orders them."""
    return (
        float(roll),
        rng.uniform(500, 5e4, n) * roll,
        rng.uniform(0, 500, n) * roll,
        rng.uniform(0.5, 30, n) * roll,
        float(pitch),
        rng.uniform(0, 2e4, n) * pitch,
        rng.uniform(0, 300, n) * pitch,
        float(bounce),
        rng.uniform(1e4, 1e6, n) * bounce,
        rng.uniform(0, 3e3, n) * bounce,
    )


def _closed_form(fr, x, susp, roll):
    rows, k, dk = frame_rows(fr)
    phi = x["phi"] if roll else x["q"]
    phi_dot = x["phi_dot"] if roll else x["q_dot"]
    theta = x["theta"] * (susp[4] > 0)
    theta_dot = x["theta_dot"] * (susp[4] > 0)
    b, b_dot = x["b"] * (susp[7] > 0), x["b_dot"] * (susp[7] > 0)
    mf = suspended_mass_forcing(
        rows,
        k,
        dk,
        x["s_dot"],
        x["q"],
        x["q_dot"],
        phi,
        np.cos(phi),
        np.sin(phi),
        phi_dot,
        theta,
        np.cos(theta),
        np.sin(theta),
        theta_dot,
        b,
        b_dot,
        x["m_B"],
        x["m_C"],
        x["l_c"],
        x["g"],
        x["F_R"],
        x["T_arm"],
        list(x["wind"]),
        susp,
    )
    return np.array(solve_arrow(mf, x["F_P"], x["T_A"], susp)), mf


def _scale(mf, acc):
    """Each equation's size over its inertia: ``1 + |ü| + (|f| + |c s̈|) / D``."""
    s_dd = np.abs(acc[0])
    return np.array(
        [
            1 + s_dd + np.abs(mf.f_s) / mf.M_ss,
            1
            + np.abs(acc[1])
            + (np.abs(mf.f_q) + np.abs(mf.c_q) * s_dd) / np.maximum(mf.D_q, 1e-300),
            1 + np.abs(acc[2]) + (np.abs(mf.f_phi) + np.abs(mf.c_phi) * s_dd) / mf.D_phi,
            1 + np.abs(acc[3]) + (np.abs(mf.f_theta) + np.abs(mf.c_theta) * s_dd) / mf.D_theta,
            1 + np.abs(acc[4]) + (np.abs(mf.f_b) + np.abs(mf.c_b) * s_dd) / mf.D_b,
        ]
    )


@pytest.mark.parametrize("name", ["banked_hills", "demo_loop"])
@pytest.mark.parametrize(
    "dofs", COMBINATIONS, ids=lambda d: "roll{}-pitch{}-bounce{}".format(*map(int, d))
)
def test_closed_form_and_sympy_agree_on_3d_guideways(guideway, name, dofs):
    g = guideway(name)
    rng = np.random.default_rng(hash((name, dofs)) % 2**32)
    n = 150
    fr = g.evaluate(rng.uniform(0, g.length_m, n))
    assert np.abs(fr.k_1pm[:, 0]).max() > 0 and np.abs(fr.dk_ds_1pm2).max() > 0
    x = random_inputs(rng, n, suspended=True)
    susp = _suspension(*dofs, rng, n)
    acc, mf = _closed_form(fr, x, susp, dofs[0])
    scale = _scale(mf, acc)
    worst = 0.0
    for i in range(n):
        y = [
            0.0,
            x["q"][i],
            x["s_dot"][i],
            x["q_dot"][i],
            x["phi"][i],
            x["theta"][i] * dofs[1],
            x["b"][i] * dofs[2],
            x["phi_dot"][i],
            x["theta_dot"][i] * dofs[1],
            x["b_dot"][i] * dofs[2],
        ]
        constants = [x[c][i] for c in ("m_B", "m_C", "l_c", "g")]
        constants += [
            susp[3][i],
            susp[1][i],
            susp[2][i],
            susp[5][i],
            susp[6][i],
            susp[8][i],
            susp[9][i],
        ]
        constants += [x[c][i] for c in ("F_P", "T_A", "F_R", "T_arm")] + list(x["wind"][:, i])
        theirs = sympy_suspended_accelerations(
            fr.R[i], fr.dR_ds[i], fr.d2R_ds2[i], y, constants, dofs
        )
        worst = max(worst, float(np.max(np.abs(theirs - acc[:, i]) / scale[:, i])))
    assert worst <= AGREEMENT
    moving = np.abs(acc).max(axis=1)  # every present joint is exercised
    assert moving[3] > 0 if dofs[1] else moving[3] == 0
    assert moving[4] > 0 if dofs[2] else moving[4] == 0


def _rigid_inputs(x):
    return (
        x["s_dot"],
        x["q"],
        x["q_dot"],
        x["m_B"],
        x["m_C"],
        x["l_c"],
        x["g"],
        x["F_R"],
        x["T_arm"],
        list(x["wind"]),
    )


@pytest.mark.parametrize("name", ["banked_hills", "s_curve"])
def test_without_joints_it_is_the_rigid_model(guideway, name):
    """Every joint absent: the arrow system is the rigid 2×2 one, to rounding."""
    g = guideway(name)
    rng = np.random.default_rng(5)
    n = 4000
    fr = g.evaluate(rng.uniform(0, g.length_m, n))
    x = random_inputs(rng, n, suspended=True)
    none = Suspension().parameters
    assert none == (0.0,) * 10
    acc, mf = _closed_form(fr, x, none, False)
    rows, k, dk = frame_rows(fr)
    sd, q, qd, m_B, m_C, l_c, gr, F_R, T_arm, w = _rigid_inputs(x)
    rigid = general_mass_forcing(
        rows, k, dk, sd, np.cos(q), np.sin(q), qd, m_B, m_C, l_c, gr, F_R, T_arm, w
    )
    s_dd, q_dd = solve_2x2(rigid, x["F_P"], x["T_A"])
    sc = _scale(mf, acc)
    assert np.max(np.abs(acc[0] - s_dd) / sc[0]) <= EXACT
    assert np.max(np.abs(acc[1] - q_dd) / sc[2]) <= EXACT
    assert np.array_equal(acc[1], acc[2]) and not acc[3].any() and not acc[4].any()


def test_rigid_motion_projects_onto_the_rigid_model(guideway):
    """With every joint in but held where the rigid model is (``θ = b = 0``, ``φ = q``,
    ``φ̇ = q̇``), Kane's equations projected on the rigid speeds are the rigid model's
    plus the actuator's rotor (``J_A`` about ``Sx``): the springs cancel, exactly."""
    g = guideway("banked_hills")
    rng = np.random.default_rng(9)
    n = 4000
    fr = g.evaluate(rng.uniform(0, g.length_m, n))
    x = random_inputs(rng, n, suspended=True)
    x.update(
        phi=x["q"],
        phi_dot=x["q_dot"],
        theta=0 * x["q"],
        theta_dot=0 * x["q"],
        b=0 * x["q"],
        b_dot=0 * x["q"],
    )
    susp = _suspension(True, True, True, rng, n)
    _, mf = _closed_form(fr, x, susp, True)
    M11, M12, M22, f1, f2 = rigid_projection(mf)
    rows, k, dk = frame_rows(fr)
    r = general_mass_forcing(
        rows, k, dk, *_rigid_inputs(x)[:1], np.cos(x["q"]), np.sin(x["q"]), *_rigid_inputs(x)[2:]
    )
    J, kx, dkx, v2 = susp[3], fr.k_1pm[:, 0], fr.dk_ds_1pm2[:, 0], x["s_dot"] ** 2
    size = np.abs(r.f1) + r.M11
    assert np.max(np.abs(M11 - (r.M11 + J * kx * kx)) / size) <= EXACT
    assert np.max(np.abs(M12 - (r.M12 + J * kx)) / (r.M22 + J)) <= EXACT
    assert np.max(np.abs(M22 - (r.M22 + J)) / (r.M22 + J)) <= EXACT
    assert np.max(np.abs(f1 - (r.f1 - J * kx * v2 * dkx)) / size) <= EXACT
    assert np.max(np.abs(f2 - (r.f2 - J * v2 * dkx)) / (np.abs(r.f2) + r.M22)) <= EXACT


# -- runs: the suspended model through scipy's DOP853 at the rigid reference's tolerance --
RTOL = ATOL = 1e-10


def _run(vehicle, g, y0, T, F_P=0.0, T_A=0.0, t_eval=None):
    """Integrate the suspended (or, ``suspension=None``, the rigid) model; states (10, m)
    laid out as ``atn_viz.dynamics.suspended.STATE``."""
    from scipy.integrate import solve_ivp

    track = Track.of(g)
    p = vehicle.parameters
    susp = (vehicle.suspension or Suspension()).parameters
    friction = vehicle.arm_friction

    def rhs(t, y):
        st = track.station(wrap_station(float(y[0]), track.length_m, track.closed))
        if vehicle.suspension is None:
            mf = vehicle_mass_forcing(
                st.rows,
                st.k,
                st.dk,
                y[2],
                math.cos(y[1]),
                math.sin(y[1]),
                y[3],
                p,
                friction,
                (0.0, 0.0, 0.0),
            )
            s_dd, q_dd = solve_2x2(mf, F_P, T_A)
            return state_rate(y, (s_dd, q_dd, q_dd, 0.0, 0.0))
        acc = suspended_accelerations(
            st.rows,
            st.k,
            st.dk,
            y,
            p,
            susp,
            friction,
            (0.0, 0.0, 0.0),
            F_P,
            T_A,
        )
        return state_rate(y, acc)

    sol = solve_ivp(rhs, (0, T), y0, method="DOP853", rtol=RTOL, atol=ATOL, t_eval=t_eval)
    assert sol.status == 0
    return sol.t, sol.y, track


def _energy(vehicle, track, y):
    p = vehicle.parameters
    susp = vehicle.suspension.parameters
    out = []
    for col in y.T:
        st = track.station(wrap_station(float(col[0]), track.length_m, track.closed))
        out.append(suspended_energy(st.rows, st.k, st.dk, st.position[2], col, p, susp))
    return np.array(out)


def test_energy_is_conserved_without_losses(guideway):
    """Every joint in, springs and no damping, no propulsion, resistance or friction, on
    a banked 3D loop: the mechanical energy, springs and rotor included, stays put."""
    g = guideway("banked_hills")
    v = Vehicle(
        davis_c1_Ns_per_m=0.0,
        davis_c2_Ns2_per_m2=0.0,
        arm_damping_Nms=0.0,
        suspension=Suspension(
            pitch_stiffness_Nm_per_rad=3000.0,
            roll_stiffness_Nm_per_rad=8000.0,
            actuator_inertia_kgm2=4.0,
            hanger_stiffness_N_per_m=2e5,
        ),
    )
    y0 = [0.0, 0.1, 15.0, 0.0, -0.1, 0.05, 0.01, 0.3, 0.0, 0.0]
    _, y, track = _run(v, g, y0, 20.0, t_eval=np.linspace(0, 20, 201))
    E = _energy(v, track, y)
    assert np.ptp(y[5]) > 0.05 and np.ptp(y[6]) > 1e-3 and np.ptp(y[1] - y[4]) > 0.05
    assert np.max(np.abs(E - E[0])) / (0.5 * v.bogie_mass_kg * 15.0**2) < 1e-8


def test_stiff_joints_approach_the_rigid_run(guideway):
    """Pitch and bounce stiffened tenfold move the run tenfold closer to the rigid one
    (the joints' deflections go as 1/k), on the thesis circle under propulsion: the
    stiff limit is the rigid model (the errors in ``s`` and ``q`` over 10 s)."""
    g = guideway("circle_100m")
    y0 = [0.0, 0.0, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    T = 10.0
    ts = np.linspace(0, T, 101)
    _, rigid, _ = _run(Vehicle(), g, y0, T, F_P=400.0, t_eval=ts)
    errors = []
    for k in (1e5, 1e6):
        v = Vehicle(
            suspension=Suspension(
                pitch_stiffness_Nm_per_rad=k,
                pitch_damping_Nms=2e3,
                hanger_stiffness_N_per_m=10 * k,
                hanger_damping_Ns_per_m=2e3,
            )
        )
        _, y, _ = _run(v, g, y0, T, F_P=400.0, t_eval=ts)
        errors.append(np.max(np.abs(y[1] - rigid[1])) + np.max(np.abs(y[0] - rigid[0])))
    # measured 3.0e-3 and 3.0e-4 (m + rad): the ratio 9.94
    assert errors[1] < 5e-4 and 8 < errors[0] / errors[1] < 12


def test_free_pitch_settles_at_atan_a_over_g(guideway):
    """A damped free pitch hinge (no spring) under constant propulsion on a straight
    without resistance: the cabin hangs back at ``atan(s̈/g)`` from the vertical."""
    g = guideway("s_curve")  # a level straight for its first 100 m
    v = Vehicle(
        davis_c1_Ns_per_m=0.0,
        davis_c2_Ns2_per_m2=0.0,
        suspension=Suspension(pitch_damping_Nms=400.0),
    )
    F_P = 1500.0
    a = F_P / (v.bogie_mass_kg + v.cabin_mass_kg)
    _, y, _ = _run(v, g, [0.0] * 10, 8.0, F_P=F_P, t_eval=[8.0])
    assert y[0, -1] < 100.0  # still on the straight
    assert y[5, -1] == pytest.approx(math.atan(a / v.gravity_mps2), abs=2e-4)
    # the settled cabin feels no fore-and-aft force, only sqrt(a² + g²) along its hanger
    st = Track.of(g).station(float(y[0, -1]))
    col = y[:, -1]
    susp = v.suspension.parameters
    acc = suspended_accelerations(
        st.rows,
        st.k,
        st.dk,
        col,
        v.parameters,
        susp,
        None,
        (0.0, 0.0, 0.0),
        F_P,
        0.0,
    )
    lateral, vertical, longitudinal, _ = suspended_cabin(
        st.rows, st.k, st.dk, col, acc, v.arm_length_m, v.gravity_mps2, susp
    )
    assert abs(longitudinal) < 2e-3 and abs(lateral) < 1e-9
    assert vertical == pytest.approx(math.hypot(a, v.gravity_mps2), abs=2e-3)


def test_without_joints_the_cabin_feels_what_the_rigid_one_does(guideway):
    g = guideway("banked_hills")
    rng = np.random.default_rng(3)
    n = 2000
    fr = g.evaluate(rng.uniform(0, g.length_m, n))
    rows, k, dk = frame_rows(fr)
    x = random_inputs(rng, n, suspended=True)
    l_c, grav = 0.75, 9.8
    y = [0 * x["q"], x["q"], x["s_dot"], x["q_dot"], *(0 * x["q"],) * 6]
    s_dd, q_dd = rng.normal(0, 3, n), rng.normal(0, 3, n)
    acc = (s_dd, q_dd, q_dd, 0 * s_dd, 0 * s_dd)
    none = Suspension().parameters
    lat, ver, lon, roll_rate = suspended_cabin(rows, k, dk, y, acc, l_c, grav, none)
    kin = cabin_kinematics(rows, k, dk, x["s_dot"], np.cos(x["q"]), np.sin(x["q"]), x["q_dot"], l_c)
    f = [s_dd * kin.P[i] + q_dd * l_c * kin.Ay[i] + kin.a_C0[i] for i in range(3)]
    f[2] = f[2] + grav
    size = 1 + np.abs(s_dd) + np.abs(q_dd) + x["s_dot"] ** 2 * 0.1 + x["q_dot"] ** 2
    assert np.max(np.abs(lat - sum(f[i] * kin.Ay[i] for i in range(3))) / size) < EXACT
    assert np.max(np.abs(ver - sum(f[i] * kin.Az[i] for i in range(3))) / size) < EXACT
    assert np.max(np.abs(lon - sum(f[i] * rows[0][i] for i in range(3))) / size) < EXACT
    assert np.max(np.abs(roll_rate - (x["q_dot"] + x["s_dot"] * k[0]))) < EXACT * 100


def test_suspension_keys_are_checked():
    with pytest.raises(InputError, match="roll_stiffness_Nm_per_rad"):
        Suspension(roll_damping_Nms=10.0)
    with pytest.raises(InputError, match="actuator_inertia_kgm2"):
        Suspension(roll_stiffness_Nm_per_rad=1e4)
    with pytest.raises(InputError, match="hanger_stiffness_N_per_m"):
        Suspension(hanger_stiffness_N_per_m=-1.0)
    with pytest.raises(InputError, match="pitch_damping_Nms"):
        Suspension(pitch_damping_Nms=float("nan"))
    s = Suspension(pitch_damping_Nms=5.0)
    assert s.pitch and not s.roll and not s.bounce and s.parameters[4:7] == (1.0, 0.0, 5.0)


# -- the simulator: both engines, the CLI --------------------------------------------------
SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
#: one right-hand side, relative, and one run's states: tests/test_compiled.py's bounds
RHS_AGREEMENT = 1e-12
RUN_AGREEMENT = 1e-6


def _suspended_variants():
    demo, cg = load_scenario(SCENARIOS / "demo_suspended.toml")  # every joint, controlled
    pitch_only = replace(
        demo,
        vehicle=demo.vehicle.replace(
            suspension=Suspension(pitch_damping_Nms=50.0),
            arm_friction=(0.025, 100.0, 10.0, 0.025, 100.0, 0.0),
        ),
    )
    hills, _ = load_scenario(SCENARIOS / "energy_banked_hills.toml")  # open loop, twist
    bounce_roll = replace(
        hills,
        vehicle=hills.vehicle.replace(
            suspension=Suspension(
                roll_stiffness_Nm_per_rad=5e3,
                actuator_inertia_kgm2=2.0,
                hanger_stiffness_N_per_m=1e5,
            )
        ),
        winds=(WindGust(400.0, 2.0, 9.0, (0.3, 1.0, 0.2)),),
    )
    return {
        "demo_suspended": (demo, cg),
        "pitch_only": (pitch_only, cg),
        "bounce_roll": (bounce_roll, None),
    }


VARIANTS = _suspended_variants()


@pytest.mark.parametrize("name", list(VARIANTS))
def test_compiled_rhs_equals_the_reference_on_a_suspended_plant(name):
    from atn_viz.sim import compiled

    scn, cg = VARIANTS[name]
    sim = Simulation(scn, cg, engine="compiled")
    model = compiled.model_of(sim)
    track = sim.track
    rng = np.random.default_rng(17)
    worst = 0.0
    for _ in range(300):
        stretch = int(rng.integers(len(track.stretch_pieces)))
        a, b = track.boundaries[stretch], track.boundaries[stretch + 1]
        y = np.array(
            [
                rng.uniform(a, b),
                rng.uniform(-0.8, 0.8),
                rng.uniform(-3.0, 25.0),
                rng.uniform(-1.5, 1.5),
                rng.uniform(-0.8, 0.8),
                rng.uniform(-0.5, 0.5),
                rng.uniform(-0.05, 0.05),
                rng.uniform(-1.5, 1.5),
                rng.uniform(-2, 2),
                rng.uniform(-0.5, 0.5),
            ]
        )
        t = rng.uniform(0.0, scn.duration_s)
        reference = np.array(sim._rhs(stretch, 0.0)(t, y))
        got = compiled.rhs_at(model, t, y, 0.0, stretch)
        worst = max(
            worst, float(np.max(np.abs(got - reference) / np.maximum(1.0, np.abs(reference))))
        )
    assert worst <= RHS_AGREEMENT


def test_a_suspended_run_is_the_same_in_both_engines():
    scn, cg = VARIANTS["demo_suspended"]
    scn = replace(scn, duration_s=20.0)
    fast = Simulation(scn, cg, engine="compiled").run()
    slow = Simulation(scn, cg, engine="reference").run()
    assert fast.engine == "compiled" and slow.engine == "reference"
    for column in ("s_m", "q_rad", "pitch_rad", "bounce_m", "cabin_roll_rad"):
        assert np.max(np.abs(fast[column] - slow[column])) < RUN_AGREEMENT, column
    for column in ("lateral_mps2", "vertical_mps2", "longitudinal_mps2"):
        assert np.max(np.abs(fast[column] - slow[column])) < 1e-4, column
    # the joints move: the pitch under the ramp, the roll spring twisted by the tilt torque
    assert np.ptp(fast["pitch_rad"]) > 0.02 and np.ptp(fast["bounce_m"]) > 1e-5
    assert np.max(np.abs(fast["q_rad"] - fast["cabin_roll_rad"])) > 2e-4


def test_the_sympy_plant_runs_the_suspension_too():
    """The reference engine with ``model = "sympy"``: the KanesMethod equations integrate
    to the closed form's run (0.5 s of the suspended demo, every joint)."""
    scn, cg = VARIANTS["demo_suspended"]
    scn = replace(scn, duration_s=0.5)
    ours = Simulation(scn, cg, engine="reference").run()
    sym = replace(scn, vehicle=scn.vehicle.replace(model="sympy"))
    theirs = Simulation(sym, cg).run()
    assert theirs.engine == "reference"
    for column in ("s_m", "q_rad", "pitch_rad", "bounce_m", "cabin_roll_rad"):
        assert np.max(np.abs(ours[column] - theirs[column])) < 1e-9, column


def test_simulate_csv_carries_the_suspension(tmp_path, capsys):
    from atn_viz.cli import main

    out = tmp_path / "run.csv"
    assert main(["simulate", str(SCENARIOS / "demo_suspended.toml"), "--csv", str(out)]) == 0
    d = np.genfromtxt(out, delimiter=",", names=True)
    names = list(d.dtype.names)
    at = names.index("z_m") + 1  # after the position, before what the controller saw
    assert names[at : at + 4] == ["pitch_rad", "pitch_dot_radps", "bounce_m", "cabin_roll_rad"]
    assert np.ptp(d["pitch_rad"]) > 0.02 and np.max(np.abs(d["q_rad"] - d["cabin_roll_rad"])) > 1e-3
    rigid = tmp_path / "rigid.csv"
    assert main(["simulate", str(SCENARIOS / "demo_controlled.toml"), "--csv", str(rigid)]) == 0
    r = np.genfromtxt(rigid, delimiter=",", names=True)
    assert not r["pitch_rad"].any() and not r["bounce_m"].any()
    assert np.array_equal(r["cabin_roll_rad"], r["q_rad"])
