"""Ride comfort indices (docs/planning.md, "Comfort indices"): the filters against values that
follow from their definitions and the standard's tables, not from this implementation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.sim.ride_comfort import WEIGHTINGS, gain, iso2631, p_ct, rms, running_rms, weighted

ROOT = Path(__file__).resolve().parent.parent

#: ISO 2631-1:1997 Tables 3 and 4 (weighting factors × 1000), at one-third-octave frequencies
TABLES = {
    "Wk": {0.1: 31.2, 0.5: 418, 1.0: 482, 2.0: 531, 4.0: 967, 6.3: 1054, 12.5: 902, 25.0: 513},
    "Wd": {0.1: 62.4, 0.25: 365, 0.5: 853, 1.0: 1011, 2.0: 890, 4.0: 512, 8.0: 253},
    "Wf": {0.02: 24.2, 0.05: 157, 0.1: 695, 0.16: 1006, 0.25: 854, 0.4: 384, 0.63: 116},
}


@pytest.mark.parametrize("name", sorted(TABLES))
def test_gains_at_the_tabulated_frequencies(name):
    for f, factor in TABLES[name].items():
        assert float(gain(WEIGHTINGS[name], f)) == pytest.approx(factor / 1000, rel=3e-3), f


def _sine(f: float, amplitude: float = 0.7, T: float = 240.0, dt: float = 1e-3):
    t = np.arange(0.0, T, dt)
    return t, amplitude * np.sin(2 * math.pi * f * t)


@pytest.mark.parametrize(
    ("name", "f"), [("Wk", 0.5), ("Wk", 5.0), ("Wd", 1.0), ("Wd", 3.0), ("Wf", 0.16), ("Wf", 0.4)]
)
def test_a_weighted_sinusoid_has_rms_gain_times_amplitude_over_root_two(name, f):
    t, a = _sine(f)
    y = weighted(WEIGHTINGS[name], t, a)
    periods = math.floor((t[-1] - 120.0) * f)  # whole periods after the start has died away
    steady = t >= t[-1] - periods / f
    expected = float(gain(WEIGHTINGS[name], f)) * 0.7 / math.sqrt(2)
    assert rms(t[steady], y[steady]) == pytest.approx(expected, rel=1e-3)
    # MTVV of a steady sinusoid: its 1 s running r.m.s. (over whole periods) is the r.m.s.
    if f >= 1.0:
        assert np.max(running_rms(t, y)[steady]) == pytest.approx(expected, rel=1e-2)


def test_dose_values_of_a_sinusoid():
    """VDV = G (3T/8)^¼ and MSDV = G √(T/2) for a weighted sinusoid of amplitude G."""
    f = 0.2
    t, a = _sine(f, T=600.0, dt=2e-3)
    out, _ = iso2631(t, 0 * t, 0 * t, a)
    gk, gf = (float(gain(WEIGHTINGS[w], f)) * 0.7 for w in ("Wk", "Wf"))
    T = t[-1]
    assert out["vdv_z_mps1_75"] == pytest.approx(gk * (3 * T / 8) ** 0.25, rel=1e-2)
    assert out["msdv_z_mps1_5"] == pytest.approx(gf * math.sqrt(T / 2), rel=1e-2)
    assert out["awd_x_mps2"] == out["awd_y_mps2"] == 0.0


def test_p_ct_is_its_formula_at_the_signals_maxima():
    """A lateral step of 0.4 m/s² and a roll of 4°/s held long enough to settle: the 0.3 Hz
    low-pass passes them whole, the jerk is the step over the 1 s span."""
    t = np.arange(0.0, 60.0, 0.01)
    ay = np.where(t > 10.0, 0.4, 0.0)
    roll = np.radians(np.where(t > 10.0, 4.0, 0.0))
    (row,) = p_ct(t, ay, roll, [(9.0, 40.0)])
    overshoot = 1.0 + math.exp(-math.pi)  # a Butterworth pair's step response: 4.3 %
    assert row["accel_mps2"] == pytest.approx(0.4 * overshoot, rel=1e-3)
    assert row["roll_degps"] == pytest.approx(4.0 * overshoot, rel=1e-3)
    A, B, C, D, E = 28.54, 20.69, 11.1, 0.185, 2.283  # EN 12299, standing
    expected = (
        max(0.0, A * row["accel_mps2"] + B * row["jerk_mps3"] - C) + D * row["roll_degps"] ** E
    )
    assert row["p_ct_standing_pct"] == pytest.approx(expected)
    quiet = p_ct(t, 0 * t, 0 * t, [(9.0, 40.0)])[0]
    assert quiet["p_ct_standing_pct"] == 0.0 and quiet["p_ct_seated_pct"] == 0.0


def test_simulate_json_carries_the_comfort_object(capsys):
    assert main(["simulate", str(ROOT / "scenarios" / "planned_demo.toml"), "--json"]) == 0
    comfort = json.loads(capsys.readouterr().out)["comfort"]
    assert set(comfort["iso2631"]) == {
        "awd_x_mps2",
        "awd_y_mps2",
        "awk_z_mps2",
        "mtvv_y_mps2",
        "vdv_z_mps1_75",
        "msdv_z_mps1_5",
    }
    assert {"n_mv", "p_ct_standing_pct", "p_ct_seated_pct"} <= set(comfort["en12299"])
    assert comfort["en12299"]["transitions"] > 0
    assert all(v > 0 for v in comfort["iso2631"].values())


def test_the_weighting_filters_are_scipys_to_rounding(monkeypatch):
    """The stages' first-order-hold discretisation and recursion are written here (no
    ``scipy.signal`` on the simulator's start-up path); scipy's ``cont2discrete`` and
    ``lfilter`` are the reference, and a run's comfort indices agree with them to 1e-9."""
    from scipy.signal import cont2discrete, lfilter

    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.sim import ride_comfort as rc
    from atn_viz.sim.runner import Simulation

    def scipy_filter(stages, t, a):
        dt = float(np.median(np.diff(t)))
        y = a
        for num, den in stages:
            b, d, _ = cont2discrete((np.array(num), np.array(den)), dt, method="foh")
            y = lfilter(np.ravel(b), np.asarray(d, dtype=float), y)
        return np.asarray(y, dtype=float)

    rng = np.random.default_rng(3)
    x = rng.normal(size=3000)
    t = np.arange(x.size) * 0.01
    for w in WEIGHTINGS.values():
        ours, ref = rc._filter(rc.sections(w), t, x), scipy_filter(rc.sections(w), t, x)
        assert np.max(np.abs(ours - ref)) <= 1e-10 * np.max(np.abs(ref)), w.name
    # side by side in one bank (more signals than its lanes): each signal as filtered alone
    jobs = [(rc.sections(w), x * (1 + i)) for i, w in enumerate(WEIGHTINGS.values())] * 3
    for (stages, a), y in zip(jobs, rc._filter_bank(jobs, t), strict=True):
        assert np.array_equal(y, rc._filter(stages, t, a))

    scenario, cg = load_scenario(ROOT / "scenarios" / "demo_controlled.toml")
    series = Simulation(scenario, cg).run().series
    ours = rc.comfort(series, scenario.guideway)[0]
    # every filtered signal of a run's indices goes through the bank (seven side by side)
    monkeypatch.setattr(
        rc, "_filter_bank", lambda jobs, t: [scipy_filter(st, t, a) for st, a in jobs]
    )
    ref = rc.comfort(series, scenario.guideway)[0]
    for part in ("iso2631", "en12299"):
        for key, value in ref[part].items():
            assert ours[part][key] == pytest.approx(value, rel=1e-9, abs=1e-15), key


def test_indices_by_runs_are_each_run_scored_alone():
    """:func:`indices_runs` (many rides end to end, one compiled filter call) against
    :func:`indices` of each ride by itself, bit for bit: rides of different steps (0.25 s,
    0.01 s, 0.1 s that is not exactly even, uneven), lengths (one shorter than N_MV's 5 s
    block) and transitions (none, windows past a ride's ends, one outside the ride); and
    the same numbers with the rides in another order (no ride's filters start from
    another's state)."""
    from atn_viz.sim.ride_comfort import indices, indices_runs

    rng = np.random.default_rng(11)
    times = [
        np.arange(400) * 0.25,
        30.0 + np.arange(1500) * 0.01,
        7.0 + np.arange(300) * 0.1,
        np.cumsum(rng.uniform(0.1, 0.4, 250)),
        np.arange(12) * 0.25,
    ]
    rides = []
    for t in times:
        # smooth signals with some noise, not starting from zero
        signals = [
            c + np.sin(t * w) + 0.1 * rng.normal(size=t.size)
            for c, w in zip(rng.normal(size=4), (0.3, 1.1, 2.0, 0.7), strict=True)
        ]
        t0, t1 = float(t[0]), float(t[-1])
        transitions = [(t0, t0 + 3.0), (0.5 * (t0 + t1), 0.5 * (t0 + t1) + 2.0), (t1 - 1.0, t1)]
        rides.append((t, signals, [*transitions, (t1 + 10.0, t1 + 12.0)]))
    rides[1] = (rides[1][0], rides[1][1], [])
    alone = [indices(t, *signals, transitions)[0] for t, signals, transitions in rides]
    assert alone[4]["en12299"]["n_mv"] is None and alone[0]["en12299"]["transitions"] == 3
    for order in (range(len(rides)), [3, 1, 4, 0, 2]):
        chosen = [rides[i] for i in order]
        starts = np.concatenate([[0], np.cumsum([t.size for t, _, _ in chosen])])
        joined = [np.concatenate([s[i] for _, s, _ in chosen]) for i in range(4)]
        t = np.concatenate([t for t, _, _ in chosen])
        got = indices_runs(t, *joined, starts, [tr for _, _, tr in chosen])
        assert got == [alone[i] for i in order]


def test_p_ct_windows_are_the_samples_within_the_margin():
    """_p_ct takes each transition's samples as a slice (the times rise): the same maxima
    as the samples selected one by one, t0 − 1.6 s ≤ t ≤ t1 + 1.6 s, on uneven times, with
    windows on sample times, past the run's ends and between two samples (none)."""
    from atn_viz.sim.ride_comfort import P_CT_MARGIN_S, _p_ct

    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.005, 0.02, 3000))
    y, roll = rng.standard_normal(t.size), 0.05 * rng.standard_normal(t.size)
    gap = int(np.argmax(np.diff(t)))
    transitions = [
        (float(t[100] + P_CT_MARGIN_S), float(t[400] - P_CT_MARGIN_S)),  # ends on samples
        (float(t[-1] - 1.0), float(t[-1] + 5.0)),  # past the end
        (float(t[0] - 9.0), float(t[0] - 2.0)),  # before the start: no samples
        (float(t[gap] + 1e-4 + P_CT_MARGIN_S), float(t[gap + 1] - 1e-4 - P_CT_MARGIN_S)),
        (5.0, 11.0),
    ]
    rows = _p_ct(t, y, roll, transitions)
    back = np.interp(t - 1.0, t, y, left=y[0])
    jerk = (y - back) / 1.0
    expected = []
    for t0, t1 in transitions:
        sel = (t >= t0 - P_CT_MARGIN_S) & (t <= t1 + P_CT_MARGIN_S)
        if np.any(sel):
            peaks = [float(np.max(np.abs(x[sel]))) for x in (y, jerk, np.degrees(roll))]
            expected.append((t0, t1, *peaks))
    assert len(rows) == len(expected) == 3
    for row, (t0, t1, acc, jer, rol) in zip(rows, expected, strict=True):
        assert (row["from_t_s"], row["to_t_s"]) == (t0, t1)
        assert (row["accel_mps2"], row["jerk_mps3"], row["roll_degps"]) == (acc, jer, rol)


def test_a_kept_filter_bank_is_the_bank_made_again():
    """_lane_stages keeps the banks it made by their stages' coefficients and step: a
    bank asked again equals one made from the stages (another step, another stage or
    another coefficient is another bank), and writing into a returned bank changes no
    later one (fails if the key leaves out the step or a coefficient)."""
    from atn_viz.sim import ride_comfort as rc

    lanes = [rc.sections(rc.WEIGHTINGS[w]) for w in ("Wd", "Wk", "Wf", "Wb")]
    lanes.append(rc._lowpass(rc.P_CT_LOWPASS_HZ))
    for dt in (0.01, 0.25, 0.01, 0.02):
        b, d = rc._lane_stages(lanes, dt, 4)
        b0, d0 = rc._discretised_bank(lanes, dt, 4)
        assert np.array_equal(b, b0) and np.array_equal(d, d0), dt
        b[:] = d[:] = np.nan  # the caller's own arrays
    other = [list(st) for st in lanes]
    num, den = other[1][2]
    den = den.copy()
    den[1] *= 1.0 + 1e-9  # one coefficient in one stage of one lane
    other[1][2] = (num, den)
    b, d = rc._lane_stages(other, 0.01, 4)
    b0, d0 = rc._discretised_bank(other, 0.01, 4)
    assert np.array_equal(b, b0) and np.array_equal(d, d0)
    assert not np.array_equal(d, rc._lane_stages(lanes, 0.01, 4)[1])
