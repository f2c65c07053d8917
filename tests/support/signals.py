"""Signals to supervisors in tests: the patterns of issue 14 (SIGINT or SIGTERM, once or
twice 50 ms apart, to the process or to its whole group as `timeout -s INT` sends it), a runner
that repeats a trial of each pattern a few at once in DDS domains of their own, and a check
that no process is left."""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from support.domains import reserved_domains

#: target (the process, or its whole group as `timeout -s INT` signals it) and the signals.
SIGNAL_PATTERNS = {
    "int": ("pid", (signal.SIGINT,)),
    "int-int": ("pid", (signal.SIGINT, signal.SIGINT)),
    "term": ("pid", (signal.SIGTERM,)),
    "term-term": ("pid", (signal.SIGTERM, signal.SIGTERM)),
    "group-int-int": ("group", (signal.SIGINT, signal.SIGINT)),
}
TRIALS = 10
PARALLEL_TRIALS = 4


def run_trials(trial, patterns: dict, trials: int, tmp_path: Path) -> dict[str, str]:
    """``trial(domain_id, folder, target, signals)`` for each pattern ``trials`` times, a few
    at once, each in a reserved DDS domain of its own (:mod:`support.domains`); the failures
    by name."""
    jobs = [(name, k) for name in patterns for k in range(trials)]
    free: queue.Queue[int] = queue.Queue()

    def one(job):
        name, k = job
        domain = free.get()
        try:
            return f"{name} #{k}", trial(domain, tmp_path / f"{name}-{k}", *patterns[name])
        finally:
            free.put(domain)

    with reserved_domains(PARALLEL_TRIALS) as domains, ThreadPoolExecutor(PARALLEL_TRIALS) as pool:
        for domain in domains:
            free.put(domain)
        results = dict(pool.map(one, jobs))
    return {name: problem for name, problem in results.items() if problem}


def send(process: subprocess.Popen, target: str, signals) -> None:
    """The signals 50 ms apart, to the process or to its whole group."""
    for sig in signals:
        if target == "group":
            os.killpg(process.pid, sig)
        else:
            process.send_signal(sig)
        time.sleep(0.05)  # the pattern under test: a second signal 50 ms after the first


def gone(pid: int) -> bool:
    """No process ``pid`` and no process group ``pid`` left (zombies count as gone)."""
    for probe in (os.killpg, os.kill):
        try:
            probe(pid, 0)
        except ProcessLookupError:
            continue
        try:
            with open(f"/proc/{pid}/stat") as stat:
                if stat.read().split(")")[-1].split()[0] != "Z":
                    return False
        except FileNotFoundError:
            continue
    return True
