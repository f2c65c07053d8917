"""Wall time of the supervisor's stop of the default graph with the bridge recording.

    source env.sh
    python bench/graph_stop.py [--trials 6] [--domain-id 61]

Each trial starts ``simulator``, ``controller`` and ``rerun_bridge`` (saving to a temporary
``.rrd``) under :class:`helix_bringup.supervisor.Supervisor`, waits until each has logged that
it is up and one second more, then times :meth:`Supervisor.stop` (one node at a time, the
last started first: docs/nodes.md, "Stopping"). Prints each trial's time and exit codes, then
the median and the maximum. Not a test.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

#: A line each node logs once it is built.
UP_LINES = {
    "simulator": "simulating at",
    "controller": "waiting for pose and goal",
    "rerun_bridge": "rerun bridge: sink",
}


def one_stop(domain_id: int) -> tuple[float, dict[str, int]]:
    from helix_bringup.graph import GraphOptions, graph_nodes, node_command
    from helix_bringup.supervisor import Supervisor

    folder = Path(tempfile.mkdtemp(prefix="helix-graph-stop-"))
    options = GraphOptions(bridge=True, sink="save", recording_path=str(folder / "graph.rrd"))
    supervisor = Supervisor(dict(os.environ, ROS_DOMAIN_ID=str(domain_id)), folder / "logs")
    try:
        for spec in graph_nodes(options):
            supervisor.start(spec.name, node_command(spec))
        deadline = time.monotonic() + 60.0
        while not all(UP_LINES[c.name] in c.output() for c in supervisor.children):
            if time.monotonic() > deadline or supervisor.first_exited() is not None:
                raise SystemExit(
                    "graph_stop: the graph did not come up:\n"
                    + "\n".join(f"{c.name}:\n{c.tail()}" for c in supervisor.children)
                )
            time.sleep(0.1)
        time.sleep(1.0)
    except BaseException:
        supervisor.stop()
        raise
    started = time.monotonic()
    codes = supervisor.stop()
    return time.monotonic() - started, codes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=6)
    parser.add_argument("--domain-id", type=int, default=61)
    args = parser.parse_args()
    print(f"command: python bench/graph_stop.py --trials {args.trials}")
    times = []
    for trial in range(args.trials):
        seconds, codes = one_stop(args.domain_id)
        times.append(seconds)
        print(f"trial {trial}: {seconds:.2f} s, exit codes {codes}", flush=True)
    print(
        f"stop of simulator, controller, rerun_bridge: median {statistics.median(times):.2f} s,"
        f" max {max(times):.2f} s over {len(times)} trials"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
