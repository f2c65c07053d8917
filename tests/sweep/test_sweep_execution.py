"""Running sweeps: failed runs, a killed worker, sequential == distributed, plot, Ctrl-C.

The distributed tests use the real LocalCluster of ``sweep`` (2 worker processes).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import signal
import subprocess

import pyarrow.parquet as pq
import pytest
from conftest import sweep_command, sweep_env

from helix_experiments import sweep
from helix_experiments.code_digest import code_digest
from helix_experiments.sweep_plot import heat_map
from helix_experiments.sweep_run import MAX_RUNS_PER_TASK, batch_size, execute, run_one
from helix_experiments.sweep_spec import expand, spec_from_mapping
from helix_experiments.sweep_store import ResultStore, code_digests
from support.waiting import wait_until

#: Columns that differ between two executions of the same run.
RUN_CONTEXT = ("wall_time_s", "cpu_time_s", "host", "finished_utc")


def fig3_runs(seeds=2, duration_s=1.0, **grid):
    grid = grid or {"p_gain": [20, 100], "angle_noise_rad": [0, 1e-4]}
    return expand(
        spec_from_mapping({"case": "fig3", "seeds": seeds, "duration_s": duration_s, "grid": grid})
    )


def comparable(rows):
    return {row["run_id"]: {k: v for k, v in row.items() if k not in RUN_CONTEXT} for row in rows}


def test_a_run_that_raises_is_a_failed_row_and_the_sweep_goes_on(client):
    good = fig3_runs(seeds=1)
    # a run the spec check would refuse, handed to the runner directly: its resolve raises
    broken = dataclasses.replace(good[0], overrides=(("p_gain", -1.0),), run_id="broken")
    for where in (None, client):
        rows = []
        execute([good[0], broken, *good[1:]], rows.append, where)
        by_id = {row["run_id"]: row for row in rows}
        assert len(rows) == len(good) + 1
        assert by_id["broken"]["status"] == "failed"
        assert by_id["broken"]["error"].startswith("ValueError: p_gain must be")
        assert all(by_id[run.run_id]["status"] == "ok" for run in good)


@pytest.mark.parametrize("runs_per_task", [None, 3])
def test_sequential_and_distributed_give_identical_rows(client, runs_per_task):
    runs = fig3_runs(seeds=2)
    sequential, distributed = [], []
    execute(runs, sequential.append)
    execute(runs, distributed.append, client, runs_per_task)
    assert comparable(sequential) == comparable(distributed)
    assert len(sequential) == len(runs)


def test_batches_keep_every_worker_busy_and_cap_the_runs_per_task():
    assert batch_size(10, 2) == 1
    assert batch_size(100, 2) == 6
    assert batch_size(1000, 2) == MAX_RUNS_PER_TASK
    assert batch_size(1000, 0) == MAX_RUNS_PER_TASK


def test_a_killed_worker_still_gives_every_row_exactly_once():
    from helix_experiments.sweep_dask import dask_client

    runs = fig3_runs(seeds=3, duration_s=20.0, p_gain=[20, 50, 100, 200])
    rows = []
    lost: list[str] = []
    with dask_client(None, 2) as own:
        address, victim = next(iter(own.run(os.getpid).items()))

        def on_row(row):
            if not rows:  # both workers have tasks now: kill one with its tasks in hand
                lost.extend(own.processing([address])[address])
                os.kill(victim, signal.SIGKILL)
            rows.append(row)

        execute(runs, on_row, own, runs_per_task=2)
        after = set(own.run(os.getpid).values())
    assert lost, "the killed worker had no task"
    assert victim not in after  # the nanny started a new worker process
    assert sorted(row["run_id"] for row in rows) == sorted(run.run_id for run in runs)
    assert {row["status"] for row in rows} == {"ok"}
    # the runs of the lost tasks, run again elsewhere, give what an in-process run gives
    first_ids = {key.split("-")[2] for key in lost}
    index = {run.run_id: i for i, run in enumerate(runs)}
    rerun = [runs[index[rid] + k] for rid in first_ids for k in (0, 1)]
    expected = comparable(run_one(run) for run in rerun)
    assert {k: v for k, v in comparable(rows).items() if k in expected} == expected


def test_the_cli_on_an_existing_scheduler_matches_the_in_process_loop(tmp_path, client, capsys):
    args = ["--case", "fig3", "--duration", "1", "--seeds", "2", "--grid", "p_gain=20,100"]
    assert sweep.main([*args, "--workers", "0", "--out", str(tmp_path / "a")]) == 0
    address = client.scheduler.address
    assert sweep.main([*args, "--scheduler", address, "--out", str(tmp_path / "b")]) == 0
    a = ResultStore(tmp_path / "a").read_table().to_pylist()
    b = ResultStore(tmp_path / "b").read_table().to_pylist()
    assert comparable(a) == comparable(b)
    assert (tmp_path / "b" / "summary.csv").read_text().count("\n") == 3
    # the same command again runs nothing
    capsys.readouterr()
    assert sweep.main([*args, "--workers", "0", "--out", str(tmp_path / "a")]) == 0
    assert "4 already in" in capsys.readouterr().err
    assert ResultStore(tmp_path / "a").read_table().num_rows == 4
    # `sweep summary DIR` prints one line per cell
    assert sweep.main(["summary", str(tmp_path / "b")]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].split()[:3] == ["case", "p_gain", "runs"]
    assert [line.split()[1] for line in table[1:]] == ["20", "100"]
    assert sweep.main(["summary", str(tmp_path / "empty")]) == 2
    assert "holds no sweep results" in capsys.readouterr().err


def test_a_sweep_refuses_a_directory_that_other_code_wrote(tmp_path, monkeypatch, capsys):
    """The ids hash the runs' inputs, so after a change to the code a resume would take the
    old rows for this code's: each row records the code's digest, and the sweep refuses."""
    out = tmp_path / "a"
    args = ["--case", "fig3", "--duration", "1", "--seeds", "2", "--grid", "p_gain=20,100"]
    assert sweep.main([*args, "--workers", "0", "--out", str(out)]) == 0
    made_by = code_digest()
    assert code_digests(ResultStore(out).read_table()) == {made_by: 4}
    monkeypatch.setattr(sweep, "code_digest", lambda: "0123456789ab")  # the code changed
    capsys.readouterr()
    assert sweep.main([*args, "--workers", "0", "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert f"holds runs of other code (4 by {made_by}; this code is 0123456789ab)" in error
    assert ResultStore(out).read_table().num_rows == 4  # nothing ran, nothing was written
    assert sweep.main([*args, "--workers", "0", "--out", str(tmp_path / "b")]) == 0


def test_plot_writes_a_png_heat_map_of_two_axes(tmp_path):
    runs = fig3_runs(seeds=2)
    store = ResultStore(tmp_path / "s")
    store.open_for_writing()
    execute(runs, store.add)
    store.close()
    out = tmp_path / "map.png"
    argv = [
        "plot",
        str(tmp_path / "s"),
        "--x",
        "p_gain",
        "--y",
        "angle_noise_rad",
        "--metric",
        "final_heading_error_deg",
        "--out",
        str(out),
    ]
    assert sweep.main(argv) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    xs, ys, values = heat_map(
        store.read_table(), "p_gain", "angle_noise_rad", "final_heading_error_deg"
    )
    assert xs == [20.0, 100.0] and ys == [0.0, 1e-4]
    rows = store.read_table().to_pylist()
    cell = [
        r["metric.final_heading_error_deg"]
        for r in rows
        if r["param.p_gain"] == 100.0 and r["param.angle_noise_rad"] == 1e-4
    ]
    assert values[1, 1] == pytest.approx(sum(cell) / 2)  # the median of two
    assert (
        sweep.main(
            ["plot", str(tmp_path / "s"), "--x", "p_gain", "--y", "nope", "--metric", "effort"]
        )
        == 2
    )


def stop_midway_then_resume(out, args, send, total):
    """Start ``sweep ARGS``, ``send(pid)`` once rows are on disk, check, rerun to the end.

    The store writes its first part after ``flush_interval_s`` (1 s) of runs, so the sweep
    must take several times that to be stopped midway on a fast machine: with 5 s runs of
    fig3 the 100 runs of the Ctrl-C test once all finished before the signal (CI of
    ``8d64d06``); the callers' sweeps of 20 s runs take about 8 s."""
    child = subprocess.Popen(
        sweep_command(*args),
        env=sweep_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        wait_until(
            lambda: list((out / "runs").glob("part-*.parquet")) or child.poll() is not None,
            120.0,
            0.05,
        )
        assert list((out / "runs").glob("part-*.parquet")), ("no rows written", child.poll())
        send(child.pid)
        output, _ = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 130, output
    assert "stopped (Ctrl-C/SIGTERM)" in output and "Traceback" not in output
    assert not [p for p in (out / "runs").iterdir() if not p.name.startswith("part-")]
    written = sum(pq.read_table(path).num_rows for path in (out / "runs").glob("part-*"))
    assert 0 < written < total
    rerun = subprocess.run(
        sweep_command(*args), env=sweep_env(), capture_output=True, text=True, timeout=600
    )
    assert rerun.returncode == 0, rerun.stderr
    assert f"{written} already in" in rerun.stderr
    ids = ResultStore(out).read_table().column("run_id").to_pylist()
    assert len(ids) == len(set(ids)) == total


def test_ctrl_c_stops_cleanly_leaving_whole_rows_and_the_rerun_completes(tmp_path):
    out = tmp_path / "out"
    args = ["--case", "fig3", "--duration", "20", "--seeds", "50", "--grid", "p_gain=20,50"]
    args += ["--workers", "2", "--out", out]
    # as a terminal's Ctrl-C: SIGINT to the whole process group, the workers too
    stop_midway_then_resume(out, args, lambda pid: os.killpg(pid, signal.SIGINT), 100)


def test_the_workers_do_not_report_a_heartbeat_that_meets_the_closed_scheduler(client):
    """The race behind a traceback in the Ctrl-C test's output (once in a fresh-clone CI
    run): the client closes the embedded cluster while a worker's heartbeat is under way."""
    from helix_experiments.sweep_dask import SchedulerGoneFilter

    def filters() -> list[str]:
        return [type(f).__name__ for f in logging.getLogger("distributed.worker").filters]

    assert all("SchedulerGoneFilter" in names for names in client.run(filters).values())

    def record(message: str) -> logging.LogRecord:
        return logging.LogRecord("distributed.worker", logging.ERROR, "", 0, message, (), None)

    scheduler_gone = SchedulerGoneFilter()
    assert not scheduler_gone.filter(
        record("Failed to communicate with scheduler during heartbeat.")
    )
    assert scheduler_gone.filter(record("Unexpected exception during heartbeat. Closing worker."))


def test_sigterm_stops_an_in_process_sweep_cleanly_too(tmp_path):
    out = tmp_path / "out"
    args = ["--case", "fig3", "--duration", "20", "--seeds", "30", "--grid", "p_gain=20,50"]
    args += ["--workers", "0", "--out", out]
    stop_midway_then_resume(out, args, lambda pid: os.kill(pid, signal.SIGTERM), 60)


def test_a_random_row_is_one_orientation_drawn_from_its_seed():
    spec = {"case": "random", "seeds": 2, "duration_s": 1.0, "grid": {"coarse_p_gain": [500]}}
    rows = []
    execute(expand(spec_from_mapping(spec)), rows.append)
    assert [row["status"] for row in rows] == ["ok", "ok"]
    assert rows[0]["metric.effort"] != rows[1]["metric.effort"]
    from helix_experiments.experiments import resolve_random, run_random

    params, sim = resolve_random(overrides={"coarse_p_gain": 500, "seed": 1})
    alone = run_random(params, sim, count=1, seed=1, duration_s=1.0)
    assert rows[1]["metric.effort"] == alone["worst"]["effort"]
