"""The suspension study (docs/studies.md, "Suspension"): its joints have the frequencies it
names, a free-hanging cabin settles along the bogie's specific force under braking, a stiff
joint is the rigid run and a soft one is seen."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from atn_viz.io.scenario_file import load_scenario
from atn_viz.resources import scenarios_dir
from atn_viz.sim import suspension_study as study
from atn_viz.sim.runner import Simulation


@pytest.fixture(scope="module")
def base():
    return load_scenario(scenarios_dir() / study.BASE)


@pytest.mark.parametrize("joint", ["pitch", "roll", "bounce"])
def test_each_joint_has_the_frequency_and_damping_ratio_it_is_named_by(base, joint):
    v = base[0].vehicle
    m, l_c, g = v.cabin_mass_kg, v.arm_length_m, v.gravity_mps2
    s = study._joint(v, joint, 2.0, 0.3)
    if joint == "pitch":
        k, c, inertia = s.pitch_stiffness_Nm_per_rad, s.pitch_damping_Nms, m * l_c * l_c
        k_total = k + m * g * l_c  # the spring and gravity's restoring torque
    elif joint == "roll":
        J = s.actuator_inertia_kgm2
        k, c = s.roll_stiffness_Nm_per_rad, s.roll_damping_Nms
        inertia = J * m * l_c**2 / (J + m * l_c**2)
        k_total = k
    else:
        k, c, inertia = s.hanger_stiffness_N_per_m, s.hanger_damping_Ns_per_m, m
        k_total = k
    assert math.sqrt(k_total / inertia) / (2 * math.pi) == pytest.approx(2.0, rel=1e-12)
    assert c / (2 * math.sqrt(k_total * inertia)) == pytest.approx(0.3, rel=1e-12)


def test_a_free_cabin_hangs_along_the_bogies_specific_force_when_braking(base):
    """Measured: 2.9e-5 rad from the hanging angle and 1.6e-3 m/s² fore and aft where the
    plan's braking has been steady 2 s; the swing overshoots atan(a/g) = 0.127 rad."""
    b = study.braking_pitch(*base)
    assert b["end_reason"] == "duration" and b["steady_samples"] > 100
    assert b["max_steady_deviation_rad"] < 1e-4
    assert b["max_steady_longitudinal_mps2"] < 5e-3
    assert b["max_pitch_braking_rad"] > b["atan_a_over_g_rad"] > 0.12


def test_a_stiff_joint_holds_and_a_soft_one_is_seen(base):
    scn, cg = base
    rigid = study._judged(Simulation(scn, cg).run())

    def row(joint, hz):
        s = study._joint(scn.vehicle, joint, hz, 0.2)
        r = Simulation(replace(scn, vehicle=scn.vehicle.replace(suspension=s)), cg).run()
        return {**study._judged(r), "joint": joint}

    stiff = row("roll", 15.0)
    assert study._verdict(stiff, rigid) == "holds"
    assert stiff["max_lateral_mps2"] == pytest.approx(rigid["max_lateral_mps2"], rel=0.02)
    soft = row("roll", 1.0)  # the cabin lags its drive: the lateral force doubles
    assert soft["max_lateral_mps2"] > 1.8 * rigid["max_lateral_mps2"]
    assert study._verdict(soft, rigid).startswith("degrades: ")
    assert "max_lateral_mps2" in study._verdict(soft, rigid)


def test_the_study_and_its_figure(monkeypatch, tmp_path, base):
    """The whole study on one frequency per joint: a row per joint and damping ratio, the
    rigid run and the braking run, its table, and the figure drawn from them."""
    from atn_viz.viz.suspension_figure import suspension_figure

    for name in ("PITCH_HZ", "ROLL_HZ", "BOUNCE_HZ"):
        monkeypatch.setattr(study, name, (5.0,))
    data, table, runs = study.suspension_study()
    assert [r["joint"] for r in data["rows"]] == ["pitch"] * 3 + ["roll"] * 3 + ["bounce"] * 3
    assert all(r["verdict"] == "holds" for r in data["rows"])  # 5 Hz is stiff enough for all
    assert table.count("\n") == len(data["rows"]) + 5 and "rigid" in table
    rigid, braking = runs
    assert not rigid["pitch_rad"].any() and np.ptp(braking["pitch_rad"]) > 0.1
    hanging = study.hanging_pitch(braking, base[0].guideway, base[0].vehicle.gravity_mps2)
    assert np.array_equal(braking["hanging_pitch_rad"], hanging)
    png = suspension_figure(data, braking, tmp_path / "suspension.png", "t")
    assert png.stat().st_size > 20_000


def test_reproduce_suspension_prints_its_table_and_draws_its_figure(monkeypatch, tmp_path, capsys):
    from atn_viz.cli import main

    for name in ("PITCH_HZ", "ROLL_HZ", "BOUNCE_HZ"):
        monkeypatch.setattr(study, name, (2.0,))
    assert main(["reproduce", "suspension", "--plots", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "== suspension ==" in out and "free pitch hinge" in out and out.count("\nroll ") == 3
    assert (tmp_path / "suspension.png").stat().st_size > 20_000
    assert main(["reproduce", "suspension", "--json"]) == 0
    import json

    data = json.loads(capsys.readouterr().out)["studies"]["suspension"]
    assert len(data["rows"]) == 9 and data["braking"]["max_steady_deviation_rad"] < 1e-4
