"""The main job end to end: three node processes, the Fig. 6 mission, the summary against the
headless experiment, the recording read back, and nothing left running.

Tolerances (stated here, explained in docs/rerun.md):

- headless: final errors within the mission's tolerances (5 um, 0.05 deg);
- graph: final errors within the band the mission itself holds HOLD in (reacquire_factor 2 x
  those tolerances): in lockstep (the main job's default) an answer that is not the pose's own
  (the zero rates sent when the goal is taken) shifts the loop by one pose period, so the goal
  landing between two poses moves the final errors (seen: 0.1 to 4.5 um);
- total time, time per stage and effort within 10 % of the headless run (the same goal timing).

Lockstep is what makes this hold on a loaded machine: beside two CPU hogs the main job took
11.15 s to HOLD, as headless that day (2026-12-16), with ``--no-lockstep`` 20.06 s (late
answers act late, the swim overshoots).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from bridge.rrd_contents import read_recording  # tests/bridge/rrd_contents.py

from support.domains import reserved_domains
from support.signals import SIGNAL_PATTERNS, TRIALS, gone, run_trials, send

pytestmark = [pytest.mark.ros, pytest.mark.graph]

ROOT = Path(__file__).resolve().parents[2]
MAIN_JOB = ROOT / "bin" / "main_job"  # the link to `helix`, which runs the entry point
POSITION_TOLERANCE_M = 5e-6
ANGLE_TOLERANCE_DEG = 0.05
REACQUIRE_FACTOR = 2.0
RELATIVE_MARGIN = 0.10


@pytest.fixture(autouse=True)
def _needs_ros(ros_context):
    """Skips (or fails under make test) like every ROS test when the build is missing."""


def _run_main_job(args, env, timeout_s=150):
    return subprocess.run(
        [str(MAIN_JOB), *args],
        env=env,
        text=True,
        capture_output=True,
        timeout=timeout_s,
    )


def _pids(output: str) -> dict:
    line = next(line for line in output.splitlines() if line.startswith("processes: "))
    return {name: int(pid) for name, pid in re.findall(r"(\w+) (\d+)", line.split(";")[0])}


def test_main_job_flies_fig6_like_the_headless_experiment(ros_env, tmp_path):
    out = tmp_path / "main_job"
    with reserved_domains(1) as [domain]:  # support.domains: no other run shares it
        result = _run_main_job(
            ["--out", str(out), "--domain-id", str(domain), "--timeout", "90", "--no-headless"],
            ros_env,
        )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    # live progress without a TTY: one line per second, with stage, distance, heading error
    progress = [line for line in result.stdout.splitlines() if "s wall |" in line]
    assert any(" SWIM " in line for line in progress) and "HOLD" in progress[-1]
    assert "distance" in progress[-1] and "heading error" in progress[-1]
    assert "summary" in result.stdout and "rerun " in result.stdout

    summary = json.loads((out / "summary.json").read_text())
    for pid in summary["process_ids"].values():
        assert gone(pid), f"process {pid} is still running"
    assert summary["exit_codes"] == {"simulator": 0, "controller": 0, "rerun_bridge": 0}
    assert summary["lockstep"] is True  # the default: load changes wall time, not the mission

    headless = json.loads(
        subprocess.run(
            [sys.executable, "-m", "helix_experiments.experiment", "fig6", "--json"],
            env=ros_env,
            text=True,
            capture_output=True,
            check=True,
            timeout=120,
        ).stdout
    )
    assert headless["final_position_error_m"] <= POSITION_TOLERANCE_M
    assert headless["final_heading_error_deg"] <= ANGLE_TOLERANCE_DEG
    assert summary["final_position_error_m"] <= REACQUIRE_FACTOR * POSITION_TOLERANCE_M
    assert summary["final_heading_error_deg"] <= REACQUIRE_FACTOR * ANGLE_TOLERANCE_DEG
    assert summary["total_time_s"] == pytest.approx(headless["total_time_s"], rel=RELATIVE_MARGIN)
    assert summary["effort"] == pytest.approx(headless["effort"], rel=RELATIVE_MARGIN)
    assert set(summary["stage_times_s"]) == set(headless["stage_times_s"])
    for stage, seconds in headless["stage_times_s"].items():
        assert summary["stage_times_s"][stage] == pytest.approx(
            seconds, rel=RELATIVE_MARGIN, abs=0.1
        )

    recording = Path(summary["recording"])
    assert recording == out / "helix_fig6.rrd"
    rec = read_recording(recording)
    assert rec.has_footer and rec.blueprints == 2  # default + framed on the goal
    stages = [c["TextLog:text"][0].split()[0] for _, c in rec.rows["log/stage"]]
    assert stages[stages.index("ALIGN") :] == ["ALIGN", "SWIM", "ORIENT", "HOLD"]
    _, translations = rec.series("world/robot", "Transform3D:translation")
    final = np.array(translations[-1][0])
    goal = np.array(summary["goal_position_m"])
    assert np.linalg.norm(final - goal) <= REACQUIRE_FACTOR * POSITION_TOLERANCE_M + 1e-8
    _, rates = rec.series("plots/rates", "Scalars:scalars")
    assert len(rates) > 500 and all(len(r) == 3 for r in rates)
    assert max(max(abs(v) for v in r) for r in rates) == pytest.approx(50.0)


def main_job_trial(domain_id: int, folder: Path, target: str, signals) -> str:
    """One main job, signalled once its goal is out; '' or what went wrong."""
    job = subprocess.Popen(
        [str(MAIN_JOB), "--out", str(folder), "--domain-id", str(domain_id), "--no-headless"],
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    lines: list[str] = []
    goal_out = threading.Event()

    def read():
        for line in job.stdout:
            lines.append(line.rstrip())
            if line.startswith("goal sent"):
                goal_out.set()
        goal_out.set()  # the job ended

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        if goal_out.wait(120) and job.poll() is None:  # bounded wait on the job's own output
            send(job, target, signals)
        returncode = job.wait(90)
    finally:
        if job.poll() is None:
            os.killpg(job.pid, signal.SIGKILL)
            job.wait(10)
        reader.join(10)
    output = "\n".join(lines)
    logs = "\n".join(p.read_text() for p in sorted((folder / "logs").glob("*.log")))
    recording = folder / "helix_fig6.rrd"
    pids = _pids(output) if "processes: " in output else {}
    problems = [
        text
        for text, bad in (
            (f"exit {returncode}, not 130", returncode != 130),
            ("no goal sent", not any(line.startswith("goal sent") for line in lines)),
            ("a traceback", "Traceback" in output + logs),
            ("a process left", not pids or not all(gone(pid) for pid in pids.values())),
            ("no footer", not (recording.is_file() and read_recording(recording).has_footer)),
        )
        if bad
    ]
    return f"{', '.join(problems)}:\n{output}\n{logs[-3000:]}" if problems else ""


def test_main_job_stops_everything_on_once_or_repeated_signals(ros_context, tmp_path):
    """10 trials of each pattern: exit 130 (interrupted), no traceback, no process left, the
    recording closed."""
    failures = run_trials(main_job_trial, SIGNAL_PATTERNS, TRIALS, tmp_path)
    assert not failures, "\n\n".join(f"{k}: {v}" for k, v in failures.items())


@pytest.mark.parametrize(
    "args, message",
    [
        (["--real-time-factor", "0"], "--real-time-factor must be a finite number > 0"),
        (["--timeout", "nan"], "--timeout must be a finite number > 0"),
        (["--domain-id", "500"], "--domain-id must be in 0..232"),
        (["--approach", "0", "0", "0"], "--approach must be non-zero"),
        (["--web-port", "0"], "--web-port must be a TCP port"),
        (["--param", "law=p"], "use --law"),
        (["--lawless"], "unrecognized arguments"),
    ],
)
def test_main_job_bad_options_exit_2_before_anything_starts(ros_env, args, message):
    result = _run_main_job(args, ros_env, timeout_s=60)
    assert result.returncode == 2 and message in result.stderr, result.stderr
    assert "processes:" not in result.stdout and "Traceback" not in result.stderr


def test_main_job_fails_with_the_reason(ros_env, ros_domain_id, tmp_path):
    result = _run_main_job(["--param", "no_such_parameter=1"], ros_env, timeout_s=60)
    assert result.returncode == 2 and "no_such_parameter" in result.stderr
    assert "processes:" not in result.stdout  # nothing was started
    # a goal outside the controller's workspace box: rejected, reported, everything stopped
    result = _run_main_job(
        [
            "--out",
            str(tmp_path / "rejected"),
            "--domain-id",
            str(ros_domain_id),
            "--position",
            "0.2",
            "0",
            "0",
            "--timeout",
            "60",
            "--no-headless",
        ],
        ros_env,
    )
    assert result.returncode == 1, result.stdout + result.stderr
    assert "rejected the goal" in result.stderr and "workspace" in result.stderr
    for pid in _pids(result.stdout).values():
        assert gone(pid)
