"""The Dask side of ``sweep``: a client to an existing scheduler or to a local cluster.

The embedded ``LocalCluster`` has one worker process per core by default, one thread each (the
runs are single-threaded Python), listens on 127.0.0.1 only and serves no dashboard (the
scheduler's small HTTP endpoint for health checks stays on 127.0.0.1 as well).
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading

import dask
from distributed import Client, LocalCluster
from distributed.diagnostics.plugin import WorkerPlugin

from helix_core.cli import UsageError

#: Dask settings of the embedded cluster, which shares the cores with its workers (measured
#: on this 2-core machine): the event-loop health tick every 0.5 s instead of every 20 ms
#: halves the idle CPU of the scheduler + client process (30 -> 15 ms/s); no statistical
#: profiler in the workers (it samples the running task every 10 ms for a dashboard that is
#: off: 4 % of a Fig. 6 run's CPU) and their memory and system monitors every 1 s / 2 s
#: instead of 0.1 s / 0.5 s (together 90.6 -> 85.2 ms of worker CPU per Fig. 6 run).
LOCAL_CLUSTER_CONFIG = {
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


#: What a worker logs, with a traceback, when its heartbeat finds the scheduler gone.
_HEARTBEAT_FAILED = "Failed to communicate with scheduler during heartbeat"


class SchedulerGoneFilter(logging.Filter):
    """Drops a worker's heartbeat failure: for an embedded cluster the scheduler lives in the
    sweep's own process and is gone only while the sweep closes it (a Ctrl-C, the end), when
    a heartbeat already on its way fails and ``distributed`` would print a traceback."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith(_HEARTBEAT_FAILED)


class IgnoreCtrlC(WorkerPlugin):
    """Dask worker plugin: a LocalCluster's workers leave Ctrl-C and their closing to the
    client.

    A Ctrl-C in a terminal reaches every process of the group; the client stops the sweep and
    closes the cluster, so the workers need not (and would only print tracebacks), and the
    heartbeat that meets the closed scheduler is not reported (:class:`SchedulerGoneFilter`).
    """

    name = "helix-ignore-ctrl-c"

    def setup(self, worker) -> None:
        """Ignore SIGINT in the worker process (its event loop runs in the main thread)."""
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        logging.getLogger("distributed.worker").addFilter(SchedulerGoneFilter())


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int):
    """A ``distributed.Client``: to ``scheduler``, or to a new ``LocalCluster`` of ``workers``.

    The LocalCluster listens on 127.0.0.1 only and has no dashboard; each worker is a process
    with one thread (the runs are single-threaded Python).
    """
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as error:
            raise UsageError(f"cannot reach the scheduler {scheduler}: {error}") from None
        with client:
            yield client
        return
    with (
        dask.config.set(LOCAL_CLUSTER_CONFIG),
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        client.register_plugin(IgnoreCtrlC())
        yield client
