"""`atn-viz simulate`: CSV columns, energy, joints, the end of the guideway, failures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.errors import InputError
from atn_viz.io.scenario_file import load_scenario
from atn_viz.sim.result import CSV_COLUMNS, METRIC_KEYS
from atn_viz.sim.runner import Simulation, simulate

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
DATA = Path(__file__).parent / "data"
BAD = Path(__file__).parent / "bad_scenarios"

#: energy must stay constant to this, relative (issue: ≤ 1e-8 over 60 s)
ENERGY_DRIFT = 1e-8


def _csv(path: Path) -> np.ndarray:
    return np.genfromtxt(path, delimiter=",", names=True)


def test_energy_is_conserved_on_a_smooth_3d_loop(tmp_path, capsys):
    out = tmp_path / "energy.csv"
    assert main(["simulate", str(SCENARIOS / "energy_banked_hills.toml"), "--csv", str(out)]) == 0
    assert "curvature jumps" not in capsys.readouterr().out
    d = _csv(out)
    assert list(d.dtype.names) == list(CSV_COLUMNS)
    assert d["t_s"][-1] == 60.0 and len(d) == 60 * 50 + 1
    e = d["energy_J"]
    assert np.ptp(e) / np.abs(e).max() <= ENERGY_DRIFT
    # and the run really exercised the 3D guideway: grades, swing, most of a lap
    assert np.ptp(d["z_m"]) > 5 and np.ptp(d["q_rad"]) > 0.5 and d["s_m"][-1] > 800


def test_energy_accounts_for_resistance_and_damping():
    """With losses, energy falls by exactly the work they do (integrated over the run)."""
    scn, _ = load_scenario(SCENARIOS / "energy_banked_hills.toml")
    from dataclasses import replace

    lossy = replace(
        scn,
        vehicle=scn.vehicle.replace(davis_c1_Ns_per_m=5.0, arm_damping_Nms=2.0),
        output_rate_hz=1000.0,
        duration_s=20.0,
    )
    r = simulate(lossy)
    v, qd = r["s_dot_mps"], r["q_dot_radps"]
    power = -(5.0 * v * v) - 2.0 * qd * qd
    from scipy.integrate import trapezoid

    work = trapezoid(power, r.t_s)
    loss = r["energy_J"][-1] - r["energy_J"][0]
    assert loss < 0
    assert abs(loss - work) / abs(work) < 1e-5  # trapezoid error at 1 kHz


def test_jumps_stop_the_integrator_at_each_joint(capsys):
    scn, _ = load_scenario(DATA / "racetrack_coast.toml")
    r = simulate(scn)
    assert r.curvature_jumps
    s_end = r["s_m"][-1]
    joints = np.array([100.0, 257.0796326794897, 357.0796326794897, 514.1592653589793])
    L = 514.1592653589793
    crossed = sum(int((s_end - j) // L) + 1 for j in joints if s_end > j)
    assert r.joint_stops >= crossed >= 4
    # between joints the energy is constant; it jumps only where k jumps (P contains k)
    e = r["energy_J"]
    de = np.abs(np.diff(e)) / e[0]
    s = r["s_m"] % L
    near = np.array([np.min(np.abs(x - np.append(joints, [0.0, L]))) for x in s[1:]]) < 0.2
    assert de[~near].max() < 1e-9 and de[near].max() > 1e-6
    assert main(["simulate", str(DATA / "racetrack_coast.toml")]) == 0
    assert "curvature jumps" in capsys.readouterr().out


def test_open_guideway_ends_cleanly(tmp_path, capsys):
    out = tmp_path / "spiral.csv"
    assert (
        main(["simulate", str(SCENARIOS / "euler_spiral.toml"), "--csv", str(out), "--json"]) == 0
    )
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["end_reason"] == "end_of_guideway"
    assert set(METRIC_KEYS) <= set(metrics)
    d = _csv(out)
    assert abs(d["s_m"][-1] - 1000.0) < 1e-6 and d["t_s"][-1] < 120.0
    assert np.all(np.diff(d["t_s"]) > 0)


def test_failed_run_exits_3_and_keeps_its_samples(tmp_path, capsys):
    out = tmp_path / "diverge.csv"
    assert main(["simulate", str(DATA / "diverge.toml"), "--csv", str(out)]) == 3
    err = capsys.readouterr().err.splitlines()
    assert err == [f"wrote {out} ({len(_csv(out))} samples)", err[1]]  # says what it wrote
    assert err[1].startswith("atn-viz: run failed: failed: diverged")
    d = _csv(out)
    assert 1 < len(d) < 3001 and np.all(np.isfinite(d["q_dot_radps"]))
    assert np.abs(d["q_dot_radps"]).max() > 100


def test_output_sampling_and_columns(guideway):
    scn, _ = load_scenario(SCENARIOS / "planar_comparison.toml")
    from dataclasses import replace

    r = simulate(replace(scn, duration_s=2.0, output_rate_hz=250.0))
    assert np.allclose(r.t_s, np.arange(501) / 250.0)
    # the CSV's derived columns follow from the states
    assert np.allclose(r["P_bogie_W"], r["F_P_N"] * r["s_dot_mps"])
    np.testing.assert_allclose(
        r["s_ddot_mps2"][1:-1], np.gradient(r["s_dot_mps"], r.t_s)[1:-1], atol=2e-4
    )
    pos = np.column_stack([r["x_m"], r["y_m"], r["z_m"]])
    assert np.abs(np.linalg.norm(pos[:, :2], axis=1) - 100).max() < 1e-9
    # at rest in a tilted swing the passenger feels ≈ g along the rod
    assert np.all(r["vertical_mps2"] > 0)


def test_single_step_equals_vectorized_outputs():
    """The integrator's scalar RHS and the vectorized output pass agree."""
    scn, _ = load_scenario(SCENARIOS / "euler_spiral.toml")
    sim = Simulation(scn)
    r = sim.run()
    rhs = sim._rhs(None, 0.0)
    for i in (100, 4000, 9000):
        y = np.array([r["s_m"][i], r["q_rad"][i], r["s_dot_mps"][i], r["q_dot_radps"][i]])
        d = rhs(float(r.t_s[i]), y)
        assert abs(d[2] - r["s_ddot_mps2"][i]) < 1e-12 * max(1.0, abs(d[2]))


BAD_CASES = sorted(p for p in BAD.glob("*.toml") if p.read_text().startswith("# expect: "))


@pytest.mark.parametrize("path", BAD_CASES, ids=lambda p: p.stem)
def test_bad_scenario_gives_one_clear_line(path, capsys, tmp_path):
    expected = path.read_text().splitlines()[0].removeprefix("# expect: ")
    out = tmp_path / "x.csv"
    assert main(["simulate", str(path), "--csv", str(out)]) == 2
    std, err = capsys.readouterr()
    assert std == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert expected in err
    # the line names the file at fault: the scenario, or the guideway file it points to
    named = "s_curve_frenet.toml" if path.stem == "frenet_on_s_curve" else path.name
    assert named in err
    assert not out.exists()


def test_there_are_many_bad_scenarios():
    assert len(BAD_CASES) >= 20


def test_a_background_writer_writes_reports_bad_output_and_gives_way(tmp_path):
    """The forked writer of ``simulate --rrd`` (atn_viz.cli.background): it writes what it
    is sent; bad output comes back as the same one-line error; any other failure, or a
    command stopped before sending, leaves the writing to the command itself."""
    from atn_viz.cli.background import Background

    target = tmp_path / "out.txt"

    def write(text):
        target.write_text(text)

    job = Background(lambda: None, write)
    job.send("x" * 1_000_000)  # more than a pipe holds while the child prepares
    assert job.wait() is True and target.read_text() == "x" * 1_000_000

    def refuse(_):
        raise InputError("cannot write: disk full", str(target), "--rrd")

    job = Background(lambda: None, refuse)
    job.send(1)
    with pytest.raises(InputError) as exc:
        job.wait()
    assert exc.value.one_line() == f"{target}: --rrd: cannot write: disk full"

    def crash(_):
        raise RuntimeError("a bug")

    job = Background(lambda: None, crash)
    job.send(1)
    assert job.wait() is False

    target.unlink()
    job = Background(lambda: None, write)
    job.cancel()  # nothing sent: the child goes without writing
    assert not target.exists()
