"""How every helix node runs (ros2/demos style), in one place so the executables agree."""

from __future__ import annotations

import faulthandler
import os
import signal
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from helix_ros import lifeline

#: Set for every helix node process unless already set. Fast DDS (the default middleware)
#: publishes asynchronously by default: a write wakes a background thread that sends the
#: sample. Synchronous mode sends from the publishing thread; on loopback that cut the
#: controller's pose -> rates median by ~0.2 ms and its p99 from 6-8 ms to 2-3 ms
#: (``bench/latency.py``). Our queues are keep-last: a full queue drops its oldest sample
#: rather than block the writer.
LOW_LATENCY_ENVIRONMENT = {"RMW_FASTRTPS_PUBLICATION_MODE": "SYNCHRONOUS"}


def use_low_latency_environment() -> None:
    """Apply :data:`LOW_LATENCY_ENVIRONMENT` (call before ``rclpy.init``); a value the user
    set wins."""
    for name, value in LOW_LATENCY_ENVIRONMENT.items():
        os.environ.setdefault(name, value)


#: How long a ``RuntimeError`` out of ``spin`` may wait for rclpy's signal handling to shut the
#: context down (then it was a Ctrl-C or SIGTERM, see :func:`run_node`).
_SIGNAL_SHUTDOWN_WAIT_S = 1.0


def _shut_down_within(context, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while context.ok():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


class StopSignals:
    """Python handlers for SIGINT and SIGTERM, installed before ``rclpy.init``.

    rclpy's own handlers (installed by ``rclpy.init``) wake its signal thread, which shuts
    the context down, and call the handler that was there before them: this one, which
    counts (no ``KeyboardInterrupt`` in the middle of a callback) and then ignores both
    signals (:meth:`ignore`). A second signal (``ros2 launch`` forwards Ctrl-C to a process
    group that already got it) would otherwise wake rclpy's signal thread again while the
    node is torn down (see :func:`_spin_until_stopped`), be a ``KeyboardInterrupt``
    traceback, or, once the interpreter's finalisation has put the default actions back,
    kill the process (exit -2 / -15) while the node is still closing (the bridge's
    recording, for one). Python keeps an ignored signal ignored through finalisation.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.count = 0

    def install(self) -> None:
        for signum in self.SIGNALS:
            signal.signal(signum, self._handle)

    def ignore(self) -> None:
        """From now on SIGINT and SIGTERM are ignored (the process is stopping anyway)."""
        for signum in self.SIGNALS:
            signal.signal(signum, signal.SIG_IGN)

    def _handle(self, signum, frame) -> None:
        self.count += 1
        self.ignore()


#: Longest wall time the teardown (executor, node, context) may take before the process
#: prints every thread's stack to stderr and exits with status 1 [s]. Below the supervisor's
#: 10 s between SIGINT and SIGTERM, so a hang in the middleware's destruction (rclpy/Fast DDS
#: have known ones, ros2/rclpy#456) is a stack dump in the node's log and a prompt exit, not a
#: process that only SIGKILL ends.
SHUTDOWN_HANG_S = 5.0


#: Longest wait of one executor turn [s]: a stop signal ends the spin within this even if
#: rclpy's wake-up of the executor is lost.
_SPIN_TURN_S = 0.1


def _spin_until_stopped(node: Node, executor: SingleThreadedExecutor, stop: StopSignals) -> None:
    """Spin ``node`` on ``executor`` (its own, see :func:`run_node`), in turns of at most
    :data:`_SPIN_TURN_S` that end once a signal has come or the context is shut down.

    Not ``rclpy.spin``: it takes rclpy's global executor, which a signal's context shutdown
    (from rclpy's signal thread) resets to ``None`` and shuts down; a signal landing while
    ``spin`` set it up gave an ``AttributeError`` traceback (1 of 80 trials of SIGINT right
    after ``camera_standin`` came up; 0 of 80 with this function), and the full suite once saw
    that node still running 30 s after one SIGINT. Checking our own count between turns does
    not depend on rclpy waking the executor either.

    After a signal the teardown waits (up to :data:`_SIGNAL_SHUTDOWN_WAIT_S`) for rclpy's
    signal thread to have shut the context down: that thread first triggers every
    executor's signal guard condition from rclpy's global list, without a lock or the GIL
    (``trigger_guard_conditions`` in rclpy's ``signal_handler.cpp``), and
    ``executor.shutdown`` frees that list entry and its guard condition: destroying the
    executor beside it is a use-after-free. The context is shut down only after the guard
    conditions were triggered, so ``not context.ok()`` means the thread is done; signals
    are ignored from then on (a signal before ``rclpy.init`` left rclpy's handler in
    place)."""
    executor.add_node(node)
    try:
        while not stop.count and node.context.ok():
            executor.spin_once(timeout_sec=_SPIN_TURN_S)
    finally:
        faulthandler.dump_traceback_later(SHUTDOWN_HANG_S, exit=True)  # run_node cancels it
        _close_executor(executor, stop, node)


def _close_executor(executor: SingleThreadedExecutor, stop: StopSignals, node=None) -> None:
    """Shut ``executor`` down (``node`` removed first), after rclpy's signal thread is done
    with it if a signal came (see :func:`_spin_until_stopped`); signals are ignored from now."""
    stop.ignore()
    if stop.count:
        _shut_down_within(executor.context, _SIGNAL_SHUTDOWN_WAIT_S)
    if node is not None:
        executor.remove_node(node)
    executor.shutdown()


def run_node(make_node: Callable[[], Node], name: str, args=None) -> int:
    """``rclpy.init``, build the node, spin it until Ctrl-C or shutdown, destroy it, shut down.

    A ``ValueError`` from the node's constructor (an invalid parameter file or ``-p``
    override) is one fatal log line under ``name`` and exit status 2, not a traceback.
    On Jazzy ``with rclpy.init():`` does not work, hence the explicit init/shutdown.
    The process gets :data:`LOW_LATENCY_ENVIRONMENT` first. A Ctrl-C or SIGTERM that lands
    while rclpy converts a message to Python comes out of pybind11 as ``RuntimeError``
    ("Unable to convert call argument") instead of ``KeyboardInterrupt``; when rclpy's signal
    handling has shut the context down by then (within 1 s), that is a normal stop too.
    Signals: :class:`StopSignals`; any number of SIGINT / SIGTERM from the moment this
    function starts give exit status 0 and no traceback (a signal before the node is built
    stops it before it spins; further ones during shutdown are ignored). A teardown that
    takes longer than :data:`SHUTDOWN_HANG_S` dumps the stacks and exits 1; a crash dumps
    them too (``faulthandler``), into the node's stderr (its log under a supervisor). Under a
    helix supervisor the node also stops as on SIGINT once the supervisor is gone
    (:mod:`helix_ros.lifeline`).

    Returns
    -------
    int
        The process exit status: 0, or 2 for invalid parameters.
    """
    use_low_latency_environment()
    faulthandler.enable()  # a crash (SIGSEGV, SIGABRT) in rclpy or the middleware: the stacks
    stop = StopSignals()
    stop.install()
    rclpy.init(args=args)
    # The executor before the node: a node says it is up while it is built, and a signal
    # sent on that line can shut the context down before the spin; an executor made then
    # fails in its constructor (and its __del__ prints an AttributeError traceback).
    try:
        executor = SingleThreadedExecutor()
    except Exception:
        if not stop.count:
            raise
        stop.ignore()
        rclpy.try_shutdown()  # a signal came between rclpy.init and here
        return 0
    try:
        node = make_node()
    except ValueError as error:
        rclpy.logging.get_logger(name).fatal(f"invalid parameters: {error}")
        _close_executor(executor, stop)
        rclpy.try_shutdown()
        return 2
    except Exception:
        if not stop.count:
            raise
        _close_executor(executor, stop)
        rclpy.try_shutdown()  # a signal shut the context down while the node was built
        stop.ignore()
        return 0
    lifeline.watch(rclpy.logging.get_logger(name).warning)
    try:
        _spin_until_stopped(node, executor, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if not _shut_down_within(node.context, _SIGNAL_SHUTDOWN_WAIT_S):
            raise
    finally:
        stop.ignore()
        node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()  # armed when the spin ended
        stop.ignore()  # rclpy's shutdown put back the handler from before its init
    return 0
