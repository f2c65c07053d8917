"""The result store: whole part files, resume by run id, the per-cell summary."""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest

from helix_experiments.sweep_run import execute
from helix_experiments.sweep_spec import expand, spec_from_mapping
from helix_experiments.sweep_store import ResultStore, code_digests, done_ids, summarize

SPEC = {"case": "fig3", "duration_s": 1.0, "seeds": 2, "grid": {"p_gain": [20, 50, 100]}}


def run_into(store: ResultStore, runs) -> None:
    store.open_for_writing()
    try:
        execute(runs, store.add)
    finally:
        store.close()


def test_rows_are_written_as_whole_files_and_read_back_once_per_run(tmp_path):
    runs = expand(spec_from_mapping(SPEC))
    store = ResultStore(tmp_path, flush_rows=2)
    run_into(store, runs)
    parts = store.part_files()
    assert len(parts) == 3
    assert not list((tmp_path / "runs").glob(".*"))
    table = store.read_table()
    assert sorted(table.column("run_id").to_pylist()) == sorted(run.run_id for run in runs)
    assert set(table.column("status").to_pylist()) == {"ok"}
    for name in (
        "param.p_gain",
        "seed",
        "metric.final_heading_error_deg",
        "wall_time_s",
        "version",
        "metric.stage_times_s.ORIENT",
    ):
        assert name in table.column_names
    # a part copied twice (as a crash between a rename and a cleanup could leave) reads once
    (tmp_path / "runs" / "part-99999999999999999999-1.parquet").write_bytes(parts[0].read_bytes())
    assert store.read_table().num_rows == len(runs)
    before = store.read_table().sort_by("run_id")
    store.compact()
    assert len(store.part_files()) == 1
    assert store.read_table().sort_by("run_id").equals(before)


def test_a_rerun_skips_the_finished_runs_and_an_extended_spec_runs_only_the_new_ones(tmp_path):
    runs = expand(spec_from_mapping(SPEC))
    run_into(ResultStore(tmp_path), runs)
    store = ResultStore(tmp_path)
    assert done_ids(store.read_table()) == {run.run_id for run in runs}
    before = {path: path.stat().st_mtime_ns for path in store.part_files()}
    more = expand(spec_from_mapping({**SPEC, "seeds": 3}))
    done = done_ids(store.read_table())
    todo = [run for run in more if run.run_id not in done]
    assert [run.seed for run in todo] == [2, 2, 2]
    run_into(store, todo)
    assert {path: path.stat().st_mtime_ns for path in before} == before
    ids = store.read_table().column("run_id").to_pylist()
    assert sorted(ids) == sorted(run.run_id for run in more)


def test_stale_partial_files_are_removed_and_one_sweep_writes_a_directory_at_a_time(tmp_path):
    runs_dir = tmp_path / "runs"
    runs_dir.mkdir()
    stale = runs_dir / ".part-1-2.parquet.tmp"
    stale.write_bytes(b"PAR1 half a file")
    first = ResultStore(tmp_path)
    first.open_for_writing()
    assert not stale.exists()
    with pytest.raises(RuntimeError, match="another sweep is writing"):
        ResultStore(tmp_path).open_for_writing()
    first.close()
    ResultStore(tmp_path).open_for_writing()


def test_the_summary_gives_each_cell_its_converged_fraction_and_percentiles(tmp_path):
    spec = {
        "case": "fig3",
        "law": "proposed",
        "duration_s": 4.0,
        "seeds": 3,
        "grid": {"coarse_p_gain": [100, 500]},
        "params": {"angle_noise_rad": 1e-4},
    }
    runs = expand(spec_from_mapping(spec))
    store = ResultStore(tmp_path)
    run_into(store, runs)
    table = store.read_table()
    summary = summarize(table)
    assert [entry["param.coarse_p_gain"] for entry in summary] == [100.0, 500.0]
    for entry in summary:
        rows = [
            r
            for r in table.to_pylist()
            if r["cell_id"] in {run.cell_id for run in runs}
            and r["param.coarse_p_gain"] == entry["param.coarse_p_gain"]
        ]
        errors = sorted(r["metric.final_heading_error_deg"] for r in rows)
        assert entry["runs"] == 3 and entry["failed"] == 0
        assert entry["final_heading_error_deg_p50"] == pytest.approx(errors[1])
        assert entry["converged_fraction"] == sum(r["metric.converged"] for r in rows) / 3
        assert entry["param.angle_noise_rad"] == 1e-4
    # the seeds differ: sensor noise is seeded
    assert len({r["metric.final_heading_error_deg"] for r in table.to_pylist()}) == 6
    assert pq.read_table(store.part_files()[0]).num_rows >= 1


def test_progress_prints_plain_lines_with_rate_and_eta_off_a_terminal():
    import io

    from helix_experiments.sweep_run import Progress

    stream = io.StringIO()
    progress = Progress(3, stream=stream, plain_interval_s=3600.0)
    for status in ("ok", "failed", "ok"):
        progress.update({"status": status})
    progress.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2  # the first row, then the last (the interval holds the middle)
    assert lines[0].startswith("[") and "1/3 (33 %), 0 failed" in lines[0]
    assert "3/3 (100 %), 1 failed" in lines[1] and "runs/s" in lines[1] and "ETA" in lines[1]
    assert "\r" not in stream.getvalue()


def test_the_code_digest_counts_rows_and_rows_without_one_count_as_unknown(tmp_path):
    runs = expand(spec_from_mapping(SPEC))[:2]
    store = ResultStore(tmp_path)
    assert code_digests(store.read_table()) == {}
    store.open_for_writing()
    try:
        for run in runs:  # rows as a sweep wrote them before rows recorded the code
            store.add({"run_id": run.run_id, "status": "ok"})
    finally:
        store.close()
    assert code_digests(store.read_table()) == {None: 2}
