"""The one supervisor (helix_bringup.supervisor) with plain Python children: own process
groups, logs in files, SIGINT -> SIGTERM -> SIGKILL escalation, nothing left behind, and the
signal latch that survives repeated signals. No ROS needed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from helix_bringup.supervisor import StopTimeouts, Supervisor
from support.waiting import wait_until

FAST = StopTimeouts(sigint_s=1.0, sigterm_s=1.0, sigkill_s=5.0)


def _python(code: str) -> list[str]:
    return [sys.executable, "-c", textwrap.dedent(code)]


READY_THEN_SLEEP = """
    import signal, sys, time
    {setup}
    print("ready", flush=True)
    while True:
        time.sleep(0.05)
"""


def _start(supervisor: Supervisor, name: str, setup: str = ""):
    child = supervisor.start(name, _python(READY_THEN_SLEEP.format(setup=setup)))
    assert wait_until(lambda: "ready" in child.output(), 20.0), child.output()
    return child


def test_children_have_their_own_group_and_a_log_file(tmp_path):
    supervisor = Supervisor(os.environ, tmp_path / "logs", FAST)
    with pytest.raises(ValueError, match="exists already"):
        _start(supervisor, "a")
        supervisor.start("a", _python("pass"))  # a name twice: refused
    b = _start(supervisor, "b")
    try:
        for child in supervisor.children:
            assert os.getpgid(child.pid) == child.pid != os.getpgid(0)
        assert (tmp_path / "logs" / "b.log").read_text().strip() == "ready"
        assert supervisor.first_exited() is None
    finally:
        codes = supervisor.stop()
    assert codes == {"a": -signal.SIGINT, "b": -signal.SIGINT}  # Python's default: one SIGINT
    assert b.signals_sent == [signal.SIGINT]


def test_stop_escalates_to_sigterm_then_sigkill(tmp_path):
    supervisor = Supervisor(os.environ, tmp_path, FAST)
    deaf_to_int = _start(supervisor, "no_int", "signal.signal(signal.SIGINT, signal.SIG_IGN)")
    deaf = _start(
        supervisor,
        "deaf",
        "signal.signal(signal.SIGINT, signal.SIG_IGN); "
        "signal.signal(signal.SIGTERM, signal.SIG_IGN)",
    )
    codes = supervisor.stop()
    assert codes == {"no_int": -signal.SIGTERM, "deaf": -signal.SIGKILL}
    assert deaf_to_int.signals_sent == [signal.SIGINT, signal.SIGTERM]
    assert deaf.signals_sent == [signal.SIGINT, signal.SIGTERM, signal.SIGKILL]
    assert supervisor.stop() == codes  # a second stop is harmless


#: On SIGINT it prints the time it got it, takes 0.3 s to stop, prints the time it exits.
SLOW_TO_STOP = (
    "signal.signal(signal.SIGINT, lambda *_: (print('got', time.time(), flush=True), "
    "time.sleep(0.3), print('exits', time.time(), flush=True), sys.exit(0)))"
)


def _times(child, word: str) -> float:
    return next(float(line.split()[1]) for line in child.output().splitlines() if word in line)


def test_children_stop_one_at_a_time_the_last_started_first(tmp_path):
    """Nodes that leave the graph together can hang in Fast DDS (docs/nodes.md): a child is
    signalled only once the one started after it has exited."""
    supervisor = Supervisor(os.environ, tmp_path, FAST)
    children = [_start(supervisor, name, SLOW_TO_STOP) for name in ("first", "second", "third")]
    assert supervisor.stop() == {"first": 0, "second": 0, "third": 0}
    third, second, first = reversed(children)
    assert _times(third, "exits") <= _times(second, "got")
    assert _times(second, "exits") <= _times(first, "got")
    assert all(child.signals_sent == [signal.SIGINT] for child in children)


def test_nothing_of_a_child_group_is_left(tmp_path):
    supervisor = Supervisor(os.environ, tmp_path, FAST)
    parent = supervisor.start(
        "parent",
        _python(
            """
            import subprocess, sys, time
            grandchild = subprocess.Popen([sys.executable, "-c",
                "import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
                "time.sleep(60)"])
            print("grandchild", grandchild.pid, flush=True)
            time.sleep(60)
            """
        ),
    )
    assert wait_until(lambda: "grandchild" in parent.output(), 20.0), parent.output()
    grandchild = int(parent.output().split()[1])
    supervisor.stop()
    assert wait_until(lambda: not _alive(grandchild), 5.0)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (exited, not yet reaped by its parent, init here) counts as gone
    with open(f"/proc/{pid}/stat") as stat:
        return stat.read().split(")")[-1].split()[0] != "Z"


#: Counts the SIGINTs it gets (from when it prints "counting"); 0.5 s after the first it exits
#: with 10 + that count.
COUNTING_SLEEPER = (
    "import signal, sys, time; got = []; "
    "signal.signal(signal.SIGINT, lambda *_: got.append(1)); print('counting', flush=True); "
    "[time.sleep(0.05) for _ in iter(lambda: bool(got), True)]; "
    "time.sleep(0.5); sys.exit(10 + len(got))"
)

LATCH_SCRIPT = """
    import sys, tempfile, time
    from pathlib import Path
    from helix_bringup.supervisor import SignalLatch, Supervisor
    from support.waiting import wait_until
    if sys.argv[1] == "ignore":
        import signal
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a non-interactive shell's `&`
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    supervisor = Supervisor({{}}, Path(tempfile.mkdtemp()))
    child = supervisor.start("sleeper", [sys.executable, "-c", sys.argv[2]])
    if sys.argv[1] == "ignore":
        # Python up and in its sleep: a SIGINT during its start-up can end it with 1.
        assert wait_until(lambda: "sleeping" in child.output(), 20.0)
        print("codes", supervisor.stop(), flush=True)
        sys.exit(0)
    latch = SignalLatch().install()
    assert wait_until(lambda: "counting" in child.output(), 20.0)  # late on a loaded machine
    print("ready", flush=True)
    while latch.signum is None:
        time.sleep(0.05)
    time.sleep(0.3)  # the stop takes a while: the repeated signals land in it
    codes = supervisor.stop()
    print(latch.name, latch.count, codes, flush=True)
"""


def _latch_process(mode: str, sleeper: str = COUNTING_SLEEPER) -> subprocess.Popen:
    return subprocess.Popen(
        [*_python(LATCH_SCRIPT.format()), mode, sleeper],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)),
    )


@pytest.mark.parametrize(
    "signals",
    [(signal.SIGINT,), (signal.SIGINT, signal.SIGINT), (signal.SIGTERM, signal.SIGTERM)],
    ids=["int", "int-int", "term-term"],
)
def test_the_latch_keeps_the_first_signal_and_ignores_the_rest(signals):
    process = _latch_process("latch")
    try:
        assert process.stdout.readline().strip() == "ready"
        for sig in signals:
            os.killpg(process.pid, sig)  # the whole group, like `timeout -s INT`
            time.sleep(0.05)
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0 and "Traceback" not in err, err
    name, count, codes = out.split(" ", 2)
    assert name == signals[0].name and int(count) == len(signals)
    assert codes.strip() == "{'sleeper': 11}"  # the child got exactly one SIGINT


def test_a_child_stops_on_sigint_even_when_the_supervisor_ignores_it():
    # A plain Python child: it would inherit the ignored SIGINT and need SIGTERM (-15).
    process = _latch_process("ignore", "import time; print('sleeping', flush=True); time.sleep(60)")
    out, err = process.communicate(timeout=30)
    assert process.returncode == 0, err
    assert out.strip() == "codes {'sleeper': -2}"


#: A supervisor with one child that watches its lifeline (as every helix node does), killed
#: by the test: it prints the child's pid, then waits to be killed.
LIFELINE_SCRIPT = """
    import os, sys, time
    from pathlib import Path
    from helix_bringup.supervisor import Supervisor
    supervisor = Supervisor(os.environ, Path(sys.argv[1]))
    child = supervisor.start("watcher", [sys.executable, "-c", sys.argv[2]])
    print(child.pid, flush=True)
    time.sleep(60)
"""

#: Watches its lifeline; on the SIGINT that follows the supervisor's end it exits with 7.
WATCHER = (
    "import signal, sys, time; from helix_ros import lifeline; "
    "signal.signal(signal.SIGINT, lambda *_: sys.exit(7)); "
    "lifeline.watch(lambda text: print(text, flush=True)); "
    "print('watching', flush=True); time.sleep(60)"
)


def test_a_child_stops_when_its_supervisor_is_killed(tmp_path):
    process = subprocess.Popen(
        [*_python(LIFELINE_SCRIPT), str(tmp_path), WATCHER],
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)),
    )
    try:
        child_pid = int(process.stdout.readline())
        log = tmp_path / "watcher.log"
        assert wait_until(lambda: "watching" in log.read_text(), 20.0), log.read_text()
        assert _alive(child_pid)
        process.kill()  # SIGKILL: the supervisor runs no stop of its own
        process.wait(10)
        assert wait_until(lambda: not _alive(child_pid), 10.0), log.read_text()
    finally:
        if process.poll() is None:
            process.kill()
    assert "the supervisor is gone" in log.read_text()


def test_stop_closes_the_lifeline_and_children_do_not_pass_it_on(tmp_path):
    def open_fds() -> int:
        return len(os.listdir("/proc/self/fd"))

    before = open_fds()
    supervisor = Supervisor(os.environ, tmp_path, FAST)
    child = supervisor.start(
        "env",
        _python(
            """
            import os
            from helix_ros import lifeline
            print("given", lifeline.ENVIRONMENT_VARIABLE in os.environ, flush=True)
            lifeline.watch(print)
            print("kept", lifeline.ENVIRONMENT_VARIABLE in os.environ, flush=True)
            """
        ),
    )
    assert wait_until(lambda: child.returncode is not None, 20.0), child.output()
    assert child.output().split() == ["given", "True", "kept", "False"]
    supervisor.stop()
    assert open_fds() == before


def test_a_lifeline_that_names_no_pipe_is_reported_and_ignored(monkeypatch):
    from helix_ros import lifeline

    said = []
    monkeypatch.setenv(lifeline.ENVIRONMENT_VARIABLE, "not a descriptor")
    lifeline.watch(said.append)
    monkeypatch.setenv(lifeline.ENVIRONMENT_VARIABLE, "0")  # stdin: no pipe under pytest
    lifeline.watch(said.append)
    assert len(said) == 2 and all("names no inherited pipe" in text for text in said), said
