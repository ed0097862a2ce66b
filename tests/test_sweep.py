"""`atn-viz sweep`: every combination once, locally or on Dask, resumable, failures as rows."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from atn_viz.cli import main
from atn_viz.sim.result import ROW_METRIC_KEYS, flat_metrics
from atn_viz.sim.sweep import (
    batch_size,
    completed_ids,
    load_sweep,
    run_batch,
    run_sweep,
    scenario_for,
)

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parent.parent
SWEEP = DATA / "sweep_small.toml"
#: a sweep's rows against single runs of the same scenarios (the speed issue's bound; the
#: batch runs the single run's code, so they agree to rounding)
ROW_RTOL = 1e-6


def _rows(path: Path) -> dict[int, dict[str, str]]:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    ids = [int(r["run_id"]) for r in rows]
    assert len(ids) == len(set(ids)), "a run was repeated"
    return {int(r["run_id"]): {k: v for k, v in r.items() if k != "wall_s"} for r in rows}


@pytest.fixture(scope="module")
def local_rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "one.csv"
    assert run_sweep(load_sweep(SWEEP), out, workers=1) == 16
    return _rows(out)


def test_every_combination_once(local_rows):
    assert sorted(local_rows) == list(range(16))
    combos = {
        (r["bogie_poles"], r["tilt_poles"], r["cabin_mass_kg"], r["gust_direction"])
        for r in local_rows.values()
    }
    assert len(combos) == 16
    assert all(r["end_reason"] == "duration" for r in local_rows.values())
    # tilt control off (λ = 0) really is off, on is on
    off = [r for r in local_rows.values() if r["tilt_poles"] == "0.0"]
    assert all(float(r["max_tilt_power_kW"]) == 0.0 for r in off)


def test_two_processes_give_the_same_rows(local_rows, tmp_path, capsys):
    out = tmp_path / "two.csv"
    assert main(["sweep", str(SWEEP), "--workers", "2", "--out", str(out)]) == 0
    assert "16 runs" in capsys.readouterr().out
    assert _rows(out) == local_rows


def test_dask_local_cluster_gives_identical_rows(local_rows, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        out = tmp_path / "dask.csv"
        assert (
            main(["sweep", str(SWEEP), "--scheduler", cluster.scheduler_address, "--out", str(out)])
            == 0
        )
    assert _rows(out) == local_rows


@pytest.mark.slow
def test_the_1000_run_sweep_on_two_workers_and_on_dask_gives_identical_rows(tmp_path):
    """The benchmark's sweep (``scenarios/sweep_1000.toml``), run in full both ways."""
    distributed = pytest.importorskip("dask.distributed")
    sweep = load_sweep(ROOT / "scenarios" / "sweep_1000.toml")
    assert sweep.size == 1000
    local = tmp_path / "local.csv"
    assert run_sweep(sweep, local, workers=2) == 1000
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask = tmp_path / "dask.csv"
        assert run_sweep(sweep, dask, scheduler=cluster.scheduler_address) == 1000
    rows = _rows(local)
    assert sorted(rows) == list(range(1000)) and _rows(dask) == rows
    assert all(r["end_reason"] == "duration" for r in rows.values())
    # the varied parameters reached the runs: tracking error grows as the bogie pole falls
    errors = {
        lam: max(float(r["max_tracking_error_m"]) for r in rows.values() if r["bogie_poles"] == lam)
        for lam in ("-2.0", "-8.0")
    }
    assert errors["-2.0"] > errors["-8.0"]


def _assert_row_is_the_single_run(row, scenario, controller_guideway):
    from atn_viz.sim.runner import Simulation

    single = flat_metrics(Simulation(scenario, controller_guideway).run().metrics)
    for key in ROW_METRIC_KEYS:
        if key == "wall_s":
            continue
        got, want = row[key], single[key]
        if isinstance(want, float):
            assert float(got) == pytest.approx(want, rel=ROW_RTOL, abs=1e-12), key
        else:  # the end reason, or an index the run has none of (blank in the CSV)
            assert got == ("" if want is None else str(want)), key


def test_batched_rows_are_single_runs(tmp_path):
    """Two workers run tasks of several runs (batches); a sample of their rows equals
    single runs of the same scenarios, and each run id carries its own parameters."""
    sweep_file = tmp_path / "batched.toml"
    sweep_file.write_text(
        f'base = "{DATA / "short_controlled.toml"}"\n'
        "[vary]\ngust_peak_N = {from = 0.0, to = 900.0, steps = 40}\n"
        "tilt_poles = [-4.0, -8.0]\n"
    )
    sweep = load_sweep(sweep_file)
    assert batch_size(sweep.size, 2) == 5  # 80 runs: 16 tasks of 5
    out = tmp_path / "rows.csv"
    assert run_sweep(sweep, out, workers=2) == 80
    rows = _rows(out)
    assert sorted(rows) == list(range(80))
    params = dict(sweep.runs())
    for i in range(0, 80, 9):
        assert float(rows[i]["gust_peak_N"]) == params[i]["gust_peak_N"]
        _assert_row_is_the_single_run(rows[i], *scenario_for(str(sweep.base), params[i]))
    # a batch called as a task: its rows in order, the same as the pool's
    batch = [(i, params[i]) for i in (3, 4, 5)]
    direct = run_batch(str(sweep.base), batch)
    assert [r["run_id"] for r in direct] == [3, 4, 5]
    for r in direct:  # as the CSV writes them
        cells = {k: "" if v is None else str(v) for k, v in r.items() if k != "wall_s"}
        assert cells == rows[r["run_id"]]


def test_interrupt_and_resume(tmp_path):
    """Killed mid-sweep (SIGKILL, a row possibly half-written), resumed: no run lost or
    repeated, and the rows equal an uninterrupted sweep's."""
    sweep = tmp_path / "long.toml"
    sweep.write_text(
        f'base = "{DATA / "short_controlled.toml"}"\n'
        "[vary]\ngust_peak_N = {from = 2.0, to = 600.0, steps = 300}\n"
    )
    whole = tmp_path / "whole.csv"
    assert run_sweep(load_sweep(sweep), whole) == 300
    out = tmp_path / "resume.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "atn_viz", "sweep", str(sweep), "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if out.exists() and len(out.read_text().splitlines()) >= 4:  # header + 3 rows
            break
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    with out.open("a") as f:  # as if killed while writing a row
        f.write("299,600.0,1.2")
    before = completed_ids(out)
    assert 3 <= len(before) < 300 and 299 not in before
    assert main(["sweep", str(sweep), "--out", str(out), "--resume"]) == 0
    after = _rows(out)  # asserts no id twice
    assert sorted(after) == list(range(300)) and after == _rows(whole)


def test_a_failing_run_is_a_row(tmp_path):
    sweep = tmp_path / "fail.toml"
    sweep.write_text(
        f'base = "{DATA / "short_controlled.toml"}"\n[vary]\ncruise_speed_mps = [12.0, 40.0]\n'
    )
    out = tmp_path / "fail.csv"
    assert main(["sweep", str(sweep), "--out", str(out)]) == 0
    rows = _rows(out)
    assert rows[0]["end_reason"] == "duration"
    assert (
        rows[1]["end_reason"].startswith("failed:")
        and "shorter than the ramps need" in rows[1]["end_reason"]
    )


def test_parquet_output(tmp_path, local_rows):
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "rows.parquet"
    assert main(["sweep", str(SWEEP), "--workers", "2", "--out", str(out)]) == 0
    table = pq.read_table(out)
    assert table.num_rows == 16 and table.column("run_id").to_pylist() == list(range(16))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('base = "nope.toml"\n[vary]\nbogie_poles = [-1.0]\n', "base scenario not found"),
        (
            'base = "short_controlled.toml"\n[vary]\nwheel_count = [4]\n',
            "vary.wheel_count: cannot vary",
        ),
        (
            'base = "short_controlled.toml"\n[vary]\nbogie_poles = [1.0]\n',
            "vary.bogie_poles[0]: poles must be negative, as in a scenario file",
        ),
        (
            'base = "short_controlled.toml"\n[vary]\nbogie_poles = [[-4.0, -5.0]]\n',
            "vary.bogie_poles[0]: expected a repeated pair",
        ),
        (
            'base = "short_controlled.toml"\n[vary]\ncabin_mass_kg = {from = 100.0, to = 200.0, '
            "steps = 2.7}\n",
            "vary.cabin_mass_kg.steps: expected a whole number",
        ),
        (
            'base = "short_controlled.toml"\n[vary]\ngust_direction = [[true, 1.0, 0.0]]\n',
            "vary.gust_direction[0]: expected [x, y, z], three numbers",
        ),
        ('base = "bad.toml"\n[vary]\nbogie_poles = [-1.0]\n', "names the sweep file itself"),
        (
            'base = "../guideway.toml"\n[vary]\nbogie_poles = [-1.0]\n',
            "bad.toml: base: names",
        ),
        ('base = "broken.toml"\n[vary]\nbogie_poles = [-1.0]\n', "broken.toml: not valid TOML"),
        ('base = "short_controlled.toml"\n[vary]\nbogie_poles = []\n', "non-empty list"),
        ('base = "short_controlled.toml"\n[vary]\nbogie_poles = {from = 1.0, to = 2.0}\n', "steps"),
    ],
)
def test_bad_sweep_files(tmp_path, capsys, text, expected):
    path = tmp_path / "bad.toml"
    (tmp_path / "short_controlled.toml").write_text(
        (DATA / "short_controlled.toml")
        .read_text()
        .replace("../../guideways", str(DATA.parent.parent / "guideways"))
    )
    (tmp_path / "broken.toml").write_text("duration_s = [\n")
    (tmp_path.parent / "guideway.toml").write_text(
        (ROOT / "guideways" / "s_curve.toml").read_text()
    )
    path.write_text(text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert expected in err and err.count("\n") == 1, err
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").glob("sweep_*.toml")))
def test_shipped_sweep_files_load(path):
    sweep = load_sweep(path)
    assert sweep.size >= 2 and sweep.base.is_file()
