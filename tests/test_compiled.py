"""The compiled engine against the reference Python path: right-hand side, outputs, runs."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from atn_viz.dynamics.forces import WindGust
from atn_viz.errors import InputError
from atn_viz.io.scenario_file import load_scenario
from atn_viz.sim import compiled
from atn_viz.sim.result import flat_metrics
from atn_viz.sim.runner import Simulation

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
DATA = Path(__file__).parent / "data"

#: the issue's bounds: one right-hand side, relative; one run's s (the integration tolerance)
RHS_AGREEMENT = 1e-12
RUN_AGREEMENT_M = 1e-6


def _load(path: Path):  # type: ignore[no-untyped-def]
    return load_scenario(path)


def _variants():  # type: ignore[no-untyped-def]
    """Scenarios that between them take every branch of the compiled right-hand side."""
    demo, _ = _load(SCENARIOS / "demo_controlled.toml")  # preview, feed-forward, gust, joints
    circle, _ = _load(SCENARIOS / "controlled_table_circle_4.toml")  # friction, model error
    study6, cg6 = _load(SCENARIOS / "general_controller_4.toml")  # its own controller guideway
    study6 = replace(study6, vehicle=study6.vehicle.replace(model="general"))
    hills, _ = _load(SCENARIOS / "energy_banked_hills.toml")  # open loop, 3D, bank, no joints
    lossy = replace(
        hills,
        vehicle=hills.vehicle.replace(davis_c0_N=20.0, arm_friction=(0.02, 90, 9, 0.03, 80, 0.01)),
        winds=(
            WindGust(400.0, 2.0, 9.0, (0.3, 1.0, 0.2)),
            WindGust(-150.0, 5.0, 12.0, (1.0, 0.0, 0.0)),
        ),
    )
    no_tilt, _ = _load(SCENARIOS / "no_tilt_control_4.toml")
    no_tilt = replace(
        no_tilt,
        vehicle=no_tilt.vehicle.replace(model="general"),
        controller=replace(no_tilt.controller, model="general"),
    )
    s_curve, _ = _load(SCENARIOS / "s_curve_controlled.toml")  # open guideway
    planar, _ = _load(SCENARIOS / "controlled_planar_4.toml")  # planar plant and model
    study6_planar, _ = _load(SCENARIOS / "general_controller_4.toml")  # planar plant only
    no_tilt_planar, _ = _load(SCENARIOS / "no_tilt_control_4.toml")
    return {
        "controlled_planar": (planar, None),
        "study6": (study6_planar, cg6),
        "no_tilt_planar": (no_tilt_planar, None),
        "demo_controlled": (demo, None),
        "table_circle": (circle, None),
        "study6_general_plant": (study6, cg6),
        "banked_hills_lossy": (lossy, None),
        "no_tilt_general": (no_tilt, None),
        "s_curve": (s_curve, None),
    }


VARIANTS = _variants()


@pytest.mark.parametrize("name", list(VARIANTS))
def test_rhs_equals_the_reference_at_random_states(name):
    scn, cg = VARIANTS[name]
    sim = Simulation(scn, cg, engine="compiled")
    model = compiled.model_of(sim)
    track = sim.track
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(400):
        stretches = len(track.stretch_pieces)
        stretch = int(rng.integers(stretches)) if track.has_joints or not track.closed else None
        j = stretch or 0
        a, b = track.boundaries[j], track.boundaries[j + 1]
        lap = float(rng.integers(0, 3)) * track.length_m if track.closed else 0.0
        y = np.array(
            [
                lap + rng.uniform(a, b),
                rng.uniform(-0.8, 0.8),
                rng.uniform(-3.0, 25.0),
                rng.uniform(-1.5, 1.5),
            ]
        )
        t = rng.uniform(0.0, scn.duration_s)
        reference = np.array(sim._rhs(stretch, lap)(t, y))
        got = compiled.rhs_at(model, t, y, lap, -1 if stretch is None else stretch)
        worst = max(
            worst, float(np.max(np.abs(got - reference) / np.maximum(1.0, np.abs(reference))))
        )
    assert worst <= RHS_AGREEMENT


@pytest.mark.parametrize("name", ["demo_controlled", "study6_general_plant", "banked_hills_lossy"])
def test_output_inputs_equal_the_vectorized_reference(name):
    """F_P, T_A, s_ref, q_ref, s̈, q̈ at the samples: compiled loop vs numpy arrays."""
    scn, cg = VARIANTS[name]
    rng = np.random.default_rng(3)
    n = 500
    L = scn.guideway.length_m
    t = np.sort(rng.uniform(0.0, scn.duration_s, n))
    states = np.array(
        [
            rng.uniform(0.0, 2.5 * L if scn.guideway.closed else L, n),
            rng.uniform(-0.8, 0.8, n),
            rng.uniform(0.0, 20.0, n),
            rng.uniform(-1.0, 1.0, n),
        ]
    )
    fast = Simulation(scn, cg, engine="compiled").derived_series(t, states)
    slow = Simulation(scn, cg, engine="reference").derived_series(t, states)
    for key in ("F_P_N", "T_A_Nm", "s_ref_m", "q_ref_rad", "s_ddot_mps2", "tilt_accel_mps2"):
        a, b = fast[key], slow[key]
        scale = np.maximum(1.0, np.abs(b))
        finite = ~np.isnan(b)
        assert np.array_equal(np.isnan(a), ~finite), key
        assert np.all(np.abs(a - b)[finite] <= RHS_AGREEMENT * scale[finite]), key


RUNS = {
    "controlled_planar": VARIANTS["controlled_planar"],
    "study6": VARIANTS["study6"],
    "demo_controlled": VARIANTS["demo_controlled"],
    "table_circle": VARIANTS["table_circle"],
    "study6_general_plant": VARIANTS["study6_general_plant"],
    "banked_hills_lossy": (replace(VARIANTS["banked_hills_lossy"][0], duration_s=20.0), None),
    "racetrack_joints": _load(DATA / "racetrack_coast.toml"),
    "s_curve_to_the_end": VARIANTS["s_curve"],
    "diverging": _load(DATA / "diverge.toml"),
}


@pytest.mark.parametrize("name", list(RUNS))
def test_runs_equal_the_reference_within_the_tolerance(name):
    scn, cg = RUNS[name]
    fast = Simulation(scn, cg, engine="compiled").run()
    slow = Simulation(scn, cg, engine="reference").run()
    assert fast.engine == "compiled" and slow.engine == "reference"
    assert fast.end_reason.split(" at t")[0] == slow.end_reason.split(" at t")[0]
    assert fast.joint_stops == slow.joint_stops
    assert fast.curvature_jumps == slow.curvature_jumps
    assert len(fast.t_s) == len(slow.t_s)
    n = len(slow.t_s) - (1 if slow.failed else 0)  # a failed run's last sample is its own time
    assert np.max(np.abs(fast["s_m"][:n] - slow["s_m"][:n])) <= RUN_AGREEMENT_M
    assert np.max(np.abs(fast["q_rad"][:n] - slow["q_rad"][:n])) <= RUN_AGREEMENT_M
    fast_metrics, slow_metrics = flat_metrics(fast.metrics), flat_metrics(slow.metrics)
    for key in fast_metrics:
        if key not in ("wall_s", "end_reason"):
            a, b = fast_metrics[key], slow_metrics[key]
            if b is None or isinstance(b, str):
                assert a == b, key
            else:
                assert abs(a - b) <= 1e-4 * max(1.0, abs(b)), key


def test_the_steps_are_scipys():
    """One leg from rest: the same steps as ``solve_ivp``'s DOP853.

    From rest the error estimate is a difference of nearly equal stages, so rounding moves
    the step sizes by parts in a million; the states stay equal to far below the tolerance.
    """
    from scipy.integrate import solve_ivp

    scn, _ = VARIANTS["demo_controlled"]
    sim = Simulation(scn, engine="compiled")
    model = compiled.model_of(sim)
    lo, hi = sim.track.boundaries[0], sim.track.boundaries[1]
    y0 = np.zeros(4)
    out = compiled.integrate(model, 0.0, 5.0, y0, 1e-10, 1e-10, 0.0, 0, lo, hi, (1e3, 200.0))
    status, _, t_end, y_end, ts, _, _, _ = out
    ref = solve_ivp(sim._rhs(0, 0.0), (0.0, 5.0), y0, method="DOP853", rtol=1e-10, atol=1e-10)
    assert status == compiled.FINISHED and t_end == 5.0
    assert len(ts) == len(ref.t)
    assert np.max(np.abs(ts - ref.t)) <= 1e-5
    assert np.max(np.abs(ts[:5] - ref.t[:5])) <= 1e-11
    assert np.max(np.abs(y_end - ref.y[:, -1])) <= 1e-9


def test_dense_output_matches_scipys():
    from scipy.integrate import solve_ivp

    scn, _ = VARIANTS["table_circle"]
    sim = Simulation(scn, engine="compiled")
    model = compiled.model_of(sim)
    y0 = np.array([0.0, 0.0, 3.0, 0.0])
    out = compiled.integrate(model, 0.0, 30.0, y0, 1e-10, 1e-10, 0.0, -1, 0.0, 0.0, (1e3, 200.0))
    dense = compiled.DenseSteps(*out[4:7])
    ref = solve_ivp(
        sim._rhs(None, 0.0),
        (0.0, 30.0),
        y0,
        method="DOP853",
        rtol=1e-10,
        atol=1e-10,
        dense_output=True,
    )
    t = np.linspace(0.0, 30.0, 3001)
    # the two take their own steps (rounding moves them), so they agree to the tolerance
    assert np.max(np.abs(dense(t) - ref.sol(t))) <= RUN_AGREEMENT_M


def _sympy_plant():  # type: ignore[no-untyped-def]
    scn = VARIANTS["demo_controlled"][0]
    return replace(scn, vehicle=scn.vehicle.replace(model="sympy"))


def test_auto_falls_back_where_the_compiled_engine_does_not_apply():
    assert Simulation(VARIANTS["controlled_planar"][0]).engine == "compiled"
    assert Simulation(_sympy_plant()).engine == "reference"
    with pytest.raises(InputError, match="sympy") as info:
        Simulation(_sympy_plant(), engine="compiled")
    assert info.value.key == "engine"
    planar = VARIANTS["controlled_planar"][0]
    rk45 = replace(
        VARIANTS["demo_controlled"][0],
        solver=replace(VARIANTS["demo_controlled"][0].solver, method="RK45"),
    )
    assert Simulation(rk45).engine == "reference"
    assert Simulation(VARIANTS["demo_controlled"][0]).engine == "compiled"
    with pytest.raises(InputError, match="engine"):
        Simulation(planar, engine="fast")


def test_without_numba_the_reference_runs(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` raises ImportError
    assert Simulation(VARIANTS["demo_controlled"][0]).engine == "reference"


def test_the_cache_folder_follows_the_sources(tmp_path, monkeypatch):
    """An edited equation gets a new cache folder, so stale machine code is never loaded."""
    monkeypatch.setenv("ATN_VIZ_CACHE_DIR", str(tmp_path))
    from atn_viz import jit

    first = jit.cache_dir()
    assert first.parent == tmp_path / "numba"
    import atn_viz.dynamics.general as general

    edited = tmp_path / "general.py"
    edited.write_text(Path(general.__file__).read_text() + "\n# edited\n")
    monkeypatch.setattr(general, "__file__", str(edited))
    assert jit.cache_dir() != first
    for i in range(6):  # and old versions are cleared away
        edited.write_text(edited.read_text() + f"# {i}\n")
        jit.cache_dir()
    assert len(list((tmp_path / "numba").iterdir())) == jit._KEEP


def test_every_compiled_module_keys_the_cache():
    """numba freezes a module's constants into the machine code it caches: every module
    with a compiled function must be in the cache key, or an edit runs the old code."""
    import inspect

    from atn_viz import jit
    from atn_viz.network import motion
    from atn_viz.planning import kernel  # noqa: F401

    motion.compiled_step()
    modules = {inspect.getmodule(d.py_func).__name__ for d in jit.compiled.values()}
    modules |= {d.py_func.__module__ for d in jit.compiled.values()}
    assert len(jit.compiled) > 30
    assert modules - set(jit.SOURCES) == set()
    # and every module that compiles (imports the helpers) is listed too
    package = Path(jit.__file__).parent
    compiling = {
        "atn_viz." + ".".join(f.relative_to(package).with_suffix("").parts)
        for f in package.rglob("*.py")
        if "from atn_viz.jit import" in f.read_text()
    }
    assert compiling - set(jit.SOURCES) == set()


def test_cli_engine_option(capsys, tmp_path):
    from atn_viz.cli import main

    short = tmp_path / "short.toml"
    text = (SCENARIOS / "demo_controlled.toml").read_text()
    short.write_text(
        text.replace("duration_s = 80.0", "duration_s = 2.0").replace(
            '"../guideways/', f'"{ROOT}/guideways/'
        )
    )
    assert main(["simulate", str(short)]) == 0
    assert "(compiled engine)" in capsys.readouterr().out
    assert main(["simulate", str(short), "--engine", "reference"]) == 0
    assert "(reference engine)" in capsys.readouterr().out
    sympy = tmp_path / "sympy.toml"
    sympy.write_text(short.read_text().replace('model = "general"', 'model = "sympy"', 1))
    assert main(["simulate", str(sympy), "--engine", "compiled"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sympy.toml" in err[0] and "engine" in err[0]
    assert "Traceback" not in err[0]


@pytest.mark.slow
def test_a_cold_cache_is_announced(tmp_path):
    """With an empty cache the CLI says it is compiling before the long wait, once."""
    import os
    import subprocess

    env = {**os.environ, "ATN_VIZ_CACHE_DIR": str(tmp_path)}
    env.pop("NUMBA_CACHE_DIR", None)
    code = "from atn_viz.sim import compiled; print(compiled.is_cached())"
    check = [sys.executable, "-c", code]
    assert subprocess.run(check, env=env, capture_output=True, text=True).stdout.strip() == "False"
    scenario = DATA / "short_controlled.toml"
    run = [sys.executable, "-m", "atn_viz", "simulate", str(scenario)]
    first = subprocess.run(run, env=env, capture_output=True, text=True)
    assert first.returncode == 0 and "compiling the simulator" in first.stderr
    assert "(compiled engine)" in first.stdout
    again = subprocess.run(run, env=env, capture_output=True, text=True)
    assert again.returncode == 0 and "compiling" not in again.stderr
    assert subprocess.run(check, env=env, capture_output=True, text=True).stdout.strip() == "True"


def test_a_compiler_failure_falls_back_to_the_reference(monkeypatch):
    """``auto`` survives numba refusing to compile (a warning, the reference path runs);
    an explicit ``compiled`` does not hide it."""
    from numba.core.errors import TypingError

    def refuse(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise TypingError("no compiler today")

    monkeypatch.setattr(compiled, "integrate", refuse)
    scn = replace(VARIANTS["demo_controlled"][0], duration_s=2.0)
    with pytest.warns(RuntimeWarning, match="compiled engine failed"):
        result = Simulation(scn).run()
    assert result.engine == "reference" and result.t_s[-1] == 2.0
    with pytest.raises(TypingError):
        Simulation(scn, engine="compiled").run()


def test_dense_output_finds_each_times_step_as_searchsorted_does():
    """dense_at walks the steps along rising times: each time's state is the one its step
    found by np.searchsorted gives, bit for bit, for rising times (on and between step
    starts, before the first and past the last), falling ones and NaN."""
    scn, cg = VARIANTS["demo_controlled"]
    sim = Simulation(replace(scn, duration_s=6.0), cg, engine="compiled")
    model = compiled.model_of(sim)
    y0 = np.array(sim.plant.initial_state(0.0, 0.0, 0.0, 0.0))
    *_, ts, y_old, F, _ = compiled.integrate(
        model, 0.0, 6.0, y0, 1e-9, 1e-9, 0.0, -1, 0.0, 0.0, (100.0, 100.0)
    )
    assert ts.size > 20
    rng = np.random.default_rng(2)
    rising = np.sort(np.concatenate([ts, rng.uniform(-1.0, 7.0, 400), ts[5:9]]))
    times = np.concatenate([rising, rng.uniform(-1.0, 7.0, 50), [np.nan, 2.0, np.nan]])
    got = np.empty((4, times.size))
    compiled.dense_at(ts, y_old, F, times, got)
    last = y_old.shape[0] - 1
    for m, t in enumerate(times):
        i = min(max(int(np.searchsorted(ts, t)) - 1, 0), last)
        expected = np.empty(4)
        compiled._dense(F[i], y_old[i], (t - ts[i]) / (ts[i + 1] - ts[i]), expected)
        assert np.array_equal(got[:, m], expected, equal_nan=True), (m, t)
