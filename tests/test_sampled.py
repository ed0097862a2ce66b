"""Sampled-data control (docs/model.md, "Sampled-data control"): the zero-order hold and
latency against the closed form of a sampled double integrator, both engines, the
sensors' noise and its seed, the Kalman filter, the actuators' limits, the file keys."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from atn_viz.control import sampling
from atn_viz.control.settings import Actuators, Sensors
from atn_viz.errors import InputError
from atn_viz.io.scenario_file import load_scenario, scenario_from_dict
from atn_viz.sim.result import VIEW_COLUMNS
from atn_viz.sim.runner import Simulation

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
#: the engines agree as the continuous runs do (tests/test_compiled.py's RUN_AGREEMENT_M)
RUN_AGREEMENT_M = 1e-6
#: a straight level run under the exact model is the sampled double integrator: it matches
#: the closed form to the integrator's tolerance (rtol = atol = 1e-10 over 400 samples)
CLOSED_FORM_M = 1e-8


def _demo(seconds: float = 4.0, **controller: float):
    scn, cg = load_scenario(SCENARIOS / "demo_controlled.toml")
    assert scn.controller is not None
    return replace(scn, duration_s=seconds, controller=replace(scn.controller, **controller)), cg


def _straight(tmp_path: Path, rate_hz: float, delay_s: float, poles: float = 4.0):
    """A 1 km straight and level guideway, the vehicle without drag or damping and the
    controller's model the plant: the bogie channel under the held force is exactly
    ``s̈ = F / (m_B + m_C)`` (no tilt on a straight). The reference dwells at the start,
    the vehicle starts at 1 m/s: the error's free response under sampled PD."""
    g = tmp_path / "straight.toml"
    g.write_text(
        'name = "straight"\nclosed = false\nframe = "vertical"\n'
        "[[pi]]\nposition_m = [0.0, 0.0, 0.0]\n[[pi]]\nposition_m = [1000.0, 0.0, 0.0]\n"
    )
    doc = {
        "guideway": str(g),
        "duration_s": 4.0,
        "vehicle": {
            "davis_c1_Ns_per_m": 0.0,
            "davis_c2_Ns2_per_m2": 0.0,
            "arm_damping_Nms": 0.0,
            "model": "general",
        },
        "initial": {"s_m": 10.0, "s_dot_mps": 1.0},
        "controller": {
            "model": "general",
            "bogie_poles": [-poles, -poles],
            "tilt_poles": [-6.0, -6.0],
            "rate_hz": rate_hz,
            "delay_s": delay_s,
        },
        "profile": {
            "max_accel_mps2": 1.0,
            "cruise_speed_mps": 5.0,
            "distance_m": 100.0,
            "dwell_s": 100.0,
        },
    }
    scn, _cg = scenario_from_dict(doc, "straight.toml", tmp_path)
    return scn


def _closed_form(rate_hz: float, delay_s: float, lam: float, x0: tuple[float, float], n: int):
    """``e, ė`` at the samples of a double integrator under ``u_k = −λ² e_k − 2λ ė_k`` held,
    applied ``delay_s`` after its sample (zero before the first): each sub-interval's
    exact ``e += ė τ + u τ²/2, ė += u τ``."""
    T = 1.0 / rate_hz
    whole, part = divmod(round(delay_s * rate_hz * 1e9), round(1e9))
    d = part / 1e9 * T
    e, v = x0
    us: list[float] = []
    out = [(e, v)]
    for k in range(n - 1):
        us.append(-lam * lam * e - 2.0 * lam * v)
        old = us[k - whole - 1] if k - whole - 1 >= 0 else 0.0
        new = us[k - whole] if k - whole >= 0 else 0.0
        for u, tau in ((old, d), (new, T - d)):
            e, v = e + v * tau + 0.5 * u * tau * tau, v + u * tau
        out.append((e, v))
    return np.array(out)


@pytest.mark.parametrize("delay_s", [0.0, 0.004, 0.01, 0.025])
def test_a_held_pd_on_a_double_integrator_is_the_closed_form(tmp_path, delay_s):
    rate = 100.0
    scn = _straight(tmp_path, rate, delay_s)
    r = Simulation(scn, engine="compiled").run()
    n = len(r.t_s)  # output at 100 Hz: the sample instants
    expect = _closed_form(rate, delay_s, 4.0, (0.0, 1.0), n)
    err = np.max(np.abs(r["s_m"] - 10.0 - expect[:, 0]))
    err_v = np.max(np.abs(r["s_dot_mps"] - expect[:, 1]))
    print(f"delay {delay_s} s: |Δs| {err:.2e} m, |Δṡ| {err_v:.2e} m/s against the closed form")
    assert err < CLOSED_FORM_M and err_v < CLOSED_FORM_M
    assert np.max(np.abs(r["q_rad"])) < 1e-12  # no tilt on the straight


def test_the_discrete_poles_are_the_zoh_map_of_the_continuous_ones(tmp_path):
    """Without delay the error obeys ``x⁺ = Φ x``, Φ = A − B [λ², 2λ]: its trajectory
    decays as Φ's eigenvalues say; they tend to ``e^{−λT}`` as the rate rises."""
    lam, rate = 4.0, 100.0
    T = 1.0 / rate
    A = np.array([[1.0, T], [0.0, 1.0]])
    B = np.array([[0.5 * T * T], [T]])
    Phi = A - B @ np.array([[lam * lam, 2 * lam]])
    poles = np.linalg.eigvals(Phi)
    print(f"discrete poles {poles}, e^(−λT) = {np.exp(-lam * T):.6f}")
    # the double pole splits under the hold by about (λT)^1.5 about e^{−λT}
    assert np.all(np.abs(poles - np.exp(-lam * T)) < 2 * (lam * T) ** 1.5)
    assert abs(np.prod(poles) - (1 - 2 * lam * T + 0.5 * (lam * T) ** 2)) < 1e-12  # det Φ
    r = Simulation(_straight(tmp_path, rate, 0.0), engine="compiled").run()
    x = np.array([0.0, 1.0])
    for k in range(len(r.t_s)):
        assert abs(r["s_m"][k] - 10.0 - x[0]) < CLOSED_FORM_M
        x = Phi @ x


def test_the_engines_agree_with_noise_delay_kalman_and_limits():
    scn, cg = _demo(3.0, rate_hz=100.0, delay_s=0.005)
    scn = replace(
        scn,
        sensors=Sensors(0.005, 0.01, 0.002, 0.01, seed=7, estimator="kalman"),
        actuators=Actuators(2000.0, 300.0, 1e4, 2e3),
    )
    fast = Simulation(scn, cg, engine="compiled").run()
    slow = Simulation(scn, cg, engine="reference").run()
    assert fast.engine == "compiled" and slow.engine == "reference"
    assert fast.end_reason == slow.end_reason == "duration"
    for key in ("s_m", "q_rad", *VIEW_COLUMNS):
        d = np.max(np.abs(fast[key] - slow[key]))
        print(f"{key}: engines within {d:.1e}")
        assert d <= RUN_AGREEMENT_M, key
    assert np.max(np.abs(fast["F_P_N"] - slow["F_P_N"])) <= 1e-6 * 2000.0


def test_a_fast_rate_tends_to_the_continuous_run():
    cont, cg = _demo(4.0)
    ref = Simulation(cont, cg).run()
    errors = []
    for rate in (50.0, 200.0, 800.0):
        scn, _ = _demo(4.0, rate_hz=rate)
        r = Simulation(scn, cg).run()
        errors.append(
            np.max(np.abs(r["s_m"] - ref["s_m"])) + np.max(np.abs(r["q_rad"] - ref["q_rad"]))
        )
    print("sampled − continuous at 50, 200, 800 Hz:", [f"{e:.2e}" for e in errors])
    # a zero-order hold is first order in the period: ×4 the rate, about ÷4 the difference
    assert errors[0] > errors[1] > errors[2]
    assert 2.5 < errors[0] / errors[1] < 6.0 and 2.5 < errors[1] / errors[2] < 6.0


def test_continuous_runs_see_the_state_itself():
    scn, cg = _demo(2.0)
    r = Simulation(scn, cg).run()
    for name in ("s_m", "s_dot_mps", "q_rad", "q_dot_radps"):
        assert np.array_equal(r[f"measured_{name}"], r[name])
        assert np.array_equal(r[f"estimated_{name}"], r[name])


def test_same_seed_same_run_another_seed_another():
    scn, cg = _demo(2.0, rate_hz=100.0)
    runs = [
        Simulation(replace(scn, sensors=Sensors(s_m=0.01, q_rad=0.003, seed=s)), cg).run()
        for s in (1, 1, 2)
    ]
    assert np.array_equal(runs[0]["s_m"], runs[1]["s_m"])
    assert np.array_equal(runs[0]["measured_s_m"], runs[1]["measured_s_m"])
    assert np.max(np.abs(runs[0]["s_m"] - runs[2]["s_m"])) > 1e-6
    noise = runs[0]["measured_s_m"] - runs[0]["s_m"]
    # at the sample instants (output at the controller's rate) the reading is off by the
    # drawn noise: its spread is the 10 mm asked for (200 samples: within 25 %)
    assert 0.0075 < np.std(noise) < 0.0125


def test_the_kalman_filter_beats_the_raw_reading(tmp_path):
    """On the exact straight run the estimate's error is smaller than the reading's, and
    no larger than the filter's own posterior covariance says (within sampling spread)."""
    sensors = Sensors(s_m=0.005, s_dot_mps=0.02, seed=3, estimator="kalman")
    scn = replace(_straight(tmp_path, 100.0, 0.0), sensors=sensors)
    r = Simulation(scn, engine="compiled").run()
    true = r["s_m"][50:]
    read = np.std(r["measured_s_m"][50:] - true)
    est = np.std(r["estimated_s_m"][50:] - true)
    K = sampling.kalman_gains(100.0, sensors.noise, (sensors.disturbance_accel_mps2, 0.5), True)
    R = np.diag([0.005**2, 0.02**2])
    # steady state: P⁺ = (I − K) P⁻ and K = P⁻ (P⁻ + R)⁻¹, so P⁺ = K R
    predicted = np.sqrt((K[:2] @ R)[0, 0])
    print(
        f"position error: reading {read * 1e3:.2f} mm, estimate {est * 1e3:.2f} mm "
        f"(filter's own: {predicted * 1e3:.2f} mm)"
    )
    assert est < 0.7 * read
    assert est < 1.3 * predicted


def test_the_actuators_limits_hold():
    rate = 100.0
    scn, cg = _demo(30.0, rate_hz=rate)  # into the first curve: tilt torque too
    free = Simulation(scn, cg).run()
    limits = Actuators(
        max_propulsion_N=0.5 * np.max(np.abs(free["F_P_N"])),
        max_tilt_torque_Nm=0.5 * np.max(np.abs(free["T_A_Nm"])),
        max_propulsion_rate_Nps=2000.0,
        max_tilt_torque_rate_Nmps=200.0,
    )
    r = Simulation(replace(scn, actuators=limits), cg).run()
    for key, top, slew in (
        ("F_P_N", limits.max_propulsion_N, limits.max_propulsion_rate_Nps),
        ("T_A_Nm", limits.max_tilt_torque_Nm, limits.max_tilt_torque_rate_Nmps),
    ):
        u = r[key]  # at the sample instants: one value per held input
        assert top is not None and slew is not None
        assert np.max(np.abs(u)) <= top * (1 + 1e-12)
        assert np.max(np.abs(np.diff(u))) * rate <= slew * (1 + 1e-9)
        assert np.max(np.abs(u)) >= 0.999 * top or np.max(np.abs(np.diff(u))) * rate > 0.99 * slew


def test_breakpoints_put_a_sample_before_the_application_it_meets():
    B = sampling.breakpoints(10.0, 0.1, 0.3)  # a delay of one whole period
    assert B[:, 0].tolist() == [0.0, 0.1, 0.1, 0.2, 0.2, 0.3, 0.3]
    assert B[:, 1].tolist() == [0, 0, 1, 0, 1, 0, 1]
    assert B[:, 2].tolist() == [0, 1, 0, 2, 1, 3, 2]


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ({"sensors": {"s_m": 0.01}}, "sensors"),
        ({"controller": {"delay_s": 0.01}}, "controller.delay_s"),
        ({"controller": {"rate_hz": 0.0}}, "controller.rate_hz"),
        ({"controller": {"rate_hz": 100.0}, "sensors": {"estimator": "ukf"}}, "sensors.estimator"),
        ({"controller": {"rate_hz": 100.0}, "sensors": {"s_m": -1.0}}, "sensors.s_m"),
        ({"controller": {"rate_hz": 100.0}, "sensors": {"seed": 1.5}}, "sensors.seed"),
        (
            {"controller": {"rate_hz": 100.0}, "actuators": {"max_force": 1.0}},
            "actuators.max_force",
        ),
        (
            {"controller": {"rate_hz": 100.0}, "actuators": {"max_propulsion_N": 0.0}},
            "actuators.max_propulsion_N",
        ),
    ],
)
def test_bad_keys_name_file_and_key(extra, key):
    import tomllib

    doc = tomllib.loads((SCENARIOS / "demo_controlled.toml").read_text())
    for table, values in extra.items():
        doc.setdefault(table, {}).update(values)
    with pytest.raises(InputError) as err:
        scenario_from_dict(doc, "bad.toml", SCENARIOS)
    assert err.value.key == key and err.value.source == "bad.toml"


def test_the_recording_shows_what_the_controller_saw_beside_what_happened(tmp_path):
    """demo_sampled's first 5 s: the readings and estimates recorded in the plots beside
    the true series (a continuous run records none of them)."""
    pytest.importorskip("rerun")
    import rerun.chunk as rc

    from atn_viz.viz.recording import CONTROLLER_SERIES, write_recording_file

    def entities(path: Path) -> dict[str, list[float]]:
        out: dict[str, list[float]] = {}
        for chunk in rc.RrdReader(path).store().stream().to_chunks():
            batch = chunk.to_record_batch()
            if "Scalars:scalars" in batch.schema.names:
                column = batch.column(batch.schema.names.index("Scalars:scalars"))
                out.setdefault(chunk.entity_path, []).extend(v[0] for v in column.to_pylist())
        return out

    scn, cg = load_scenario(SCENARIOS / "demo_sampled.toml")
    scn = replace(scn, duration_s=5.0)
    r = Simulation(scn, cg).run()
    path = tmp_path / "sampled.rrd"
    write_recording_file(r, scn, path)
    data = entities(path)
    for entity, key, scale, _, _ in CONTROLLER_SERIES:
        np.testing.assert_allclose(data["/" + entity], r[key] * scale, rtol=0, atol=1e-9)
    # the reading is off the truth by the sensors' noise, the estimate by less
    read = np.std(r["measured_s_m"] - r["s_m"])
    est = np.std(r["estimated_s_m"] - r["s_m"])
    assert 0.5e-3 < read < 2e-3 and est < read
    cont, ccg = _demo(2.0)
    plain = tmp_path / "continuous.rrd"
    write_recording_file(Simulation(cont, ccg).run(), cont, plain)
    assert not any("/" + e in entities(plain) for e, *_ in CONTROLLER_SERIES)


def test_the_study_on_a_reduced_grid(tmp_path):
    """``reproduce sampled``'s study on 5 s of study 4 at [−12, −12], two rates and two
    noise levels: a 1 kHz controller keeps the continuous run's Table 16 within 10 %, a
    10 Hz one does not (its held steps show as jerk), nor 10× encoder noise; the table,
    the JSON-able data and the figure."""
    import json

    from atn_viz.sim.sampled_study import HOLDS, sampled_study
    from atn_viz.viz.sampled_figure import sampled_figure

    data, table, runs = sampled_study(
        ("controlled_planar_12.toml",), (10.0, 1000.0), (0.01, 10.0), duration_s=5.0
    )
    st = data["studies"][0]
    slow, fast = st["rates"]
    assert fast["worse"] == [] and "max_bogie_jerk_mps3" in slow["worse"]
    assert st["slowest_rate_hz"] == 1000.0
    base = st["continuous"]
    # the fast rate is the continuous run to well within the 10 % (a first-order hold error)
    assert abs(fast["max_tracking_error_m"] / base["max_tracking_error_m"] - 1) < 1e-3
    noisy = [r for r in st["noise"] if r["noise_level"] == 10.0]
    assert all(r["worse"] for r in noisy)
    raw, kalman = (next(r for r in noisy if r["estimator"] == e) for e in ("none", "kalman"))
    assert kalman["max_bogie_jerk_mps3"] < raw["max_bogie_jerk_mps3"]  # the filter smooths
    assert f"within {100 * HOLDS:g} %" in table and "1000 Hz" in table
    json.dumps(data)
    png = sampled_figure(data, runs, tmp_path / "sampled.png", "test")
    assert png.stat().st_size > 10_000
