"""helix: run the helix graph and tools on the PyPI route (there is no `ros2` command there).

    helix executables                       list PKG EXE pairs (like `ros2 pkg executables`)
    helix run PKG EXE [ARGS...]             run one installed executable (like `ros2 run`)
    helix graph [options] [-- ROS_ARGS...]  the helix graph (helix_bringup.graph), like
                                            `ros2 launch helix_bringup helix_graph.launch.py`;
                                            Ctrl-C / SIGTERM stops it (exit 0)
    helix TOOL [ARGS...]                    a headless tool or the main job: experiment,
                                            open_loop, paper_figures, sweep, main_job

The tools also run by their own names (`experiment fig6`): bin/ holds links to this command,
which dispatches on the name it was called by. Source env.sh first (it puts bin/ on PATH).
ARGS after `helix run PKG EXE` go to the executable unchanged, e.g. `--ros-args -r
__ns:=/robot2 --params-file my.yaml`; the ROS_ARGS of `helix graph` go to every node (after
the graph's own, so they win). DDS discovery stays on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless already set.

`helix graph` exit status: 0 when stopped by SIGINT/SIGTERM (once or repeated) and every node
stopped cleanly; 1 when a node exited by itself, did not stop on SIGINT, or stopped with a
non-zero status (which, and its log, is printed); 2 for bad options.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path

from helix_bringup.graph import (
    GRAPH_ARGUMENTS,
    GraphOptions,
    executable_path,
    graph_nodes,
    node_command,
    options_from_arguments,
)
from helix_bringup.supervisor import SignalLatch, Supervisor
from helix_core.cli import Parser, UsageError
from helix_ros import lifeline

#: Executables that run as ``helix NAME`` and by their own name (links in bin/); looked up in
#: every helix package, so a tool works as soon as some package installs it.
TOOLS = ("experiment", "open_loop", "paper_figures", "sweep", "main_job")
_POLL_S = 0.1


def _fail(message: str, code: int) -> int:
    print(f"helix: {message}", file=sys.stderr)
    return code


def environment() -> dict[str, str]:
    """The children's environment: ours, with localhost-only discovery unless set."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def helix_packages() -> list[str]:
    """The helix packages in the ament index (sourced workspaces), sorted."""
    from ament_index_python.packages import get_packages_with_prefixes

    return sorted(name for name in get_packages_with_prefixes() if name.startswith("helix_"))


def executables() -> list[tuple[str, str]]:
    """(package, executable) pairs of the helix packages."""
    from ament_index_python.packages import get_package_prefix

    found = []
    for package in helix_packages():
        folder = Path(get_package_prefix(package)) / "lib" / package
        if folder.is_dir():
            found += [
                (package, p.name)
                for p in sorted(folder.iterdir())
                if p.is_file() and os.access(p, os.X_OK)
            ]
    return found


def _not_sourced() -> str:
    return (
        "the helix workspace is not sourced: run `source env.sh` in the helix folder first "
        "(and `make setup` if ros2_ws/install does not exist)"
    )


def cmd_executables(_args: list[str]) -> int:
    pairs = executables()
    if not pairs:
        return _fail(_not_sourced(), 1)
    for package, name in pairs:
        print(package, name)
    return 0


def _exec(path: Path, args: list[str]) -> int:
    os.execve(str(path), [str(path), *args], environment())
    return 1  # not reached


def cmd_run(args: list[str]) -> int:
    if len(args) < 2:
        return _fail("usage: helix run PKG EXE [ARGS...]", 2)
    package, name, rest = args[0], args[1], args[2:]
    try:
        path = executable_path(package, name)
    except LookupError as error:
        listing = "\n".join(f"  {p} {e}" for p, e in executables()) or f"  (none: {_not_sourced()})"
        return _fail(f"{error}; installed:\n{listing}", 1)
    return _exec(path, rest)


def run_tool(name: str, args: list[str]) -> int:
    """Run the tool ``name`` from whichever helix package installs it."""
    owners = [package for package, executable in executables() if executable == name]
    if not owners:
        installed = sorted({e for _, e in executables() if e in TOOLS})
        return _fail(
            f"{name!r} is not installed in the sourced workspace (installed tools: "
            f"{', '.join(installed) or 'none'}; `make setup` builds the workspace)",
            1,
        )
    return _exec(executable_path(owners[0], name), args)


def graph_parser() -> argparse.ArgumentParser:
    """`helix graph`'s options, one per graph argument (:data:`GRAPH_ARGUMENTS`)."""
    parser = Parser(
        prog="helix graph",
        description="Start the helix graph (simulator, controller, optionally the Rerun "
        "bridge) in its namespace; Ctrl-C or SIGTERM stops it.",
        epilog="ROS arguments for every node go after `--`, e.g. `-- -p seed:=3`.",
    )
    for argument in GRAPH_ARGUMENTS:
        help_text = f"{argument.description} (launch: {argument.name}:=..., default "
        help_text += f"{argument.default!r})"
        if argument.metavar:
            parser.add_argument(
                argument.flag, dest=argument.name, metavar=argument.metavar, help=help_text
            )
        else:  # a switch that flips the default
            flipped = "false" if argument.default == "true" else "true"
            parser.add_argument(
                argument.flag,
                dest=argument.name,
                action="store_const",
                const=flipped,
                help=help_text,
            )
    parser.add_argument(
        "--rtf", dest="real_time_factor", metavar="F", help="short for --real-time-factor"
    )
    parser.add_argument(
        "--log-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="write each node's output to DIR/<node>.log (default: this terminal)",
    )
    return parser


def parse_graph_args(args: list[str]) -> tuple[GraphOptions, list[str], Path | None]:
    """Options, the ROS arguments for every node, the log folder; ``UsageError`` if bad."""
    ros_args: list[str] = []
    if "--" in args:
        split = args.index("--")
        args, ros_args = args[:split], args[split + 1 :]
        if ros_args and ros_args[0] == "--ros-args":
            ros_args = ros_args[1:]
    namespace = graph_parser().parse_args(args)
    values = {
        argument.name: getattr(namespace, argument.name)
        for argument in GRAPH_ARGUMENTS
        if getattr(namespace, argument.name) is not None
    }
    try:
        options = options_from_arguments(values)
    except ValueError as error:
        raise UsageError(str(error)) from None
    return options, (["--ros-args", *ros_args] if ros_args else []), namespace.log_dir


def cmd_graph(args: list[str]) -> int:
    if args and args[0] in ("-h", "--help"):
        graph_parser().print_help()
        return 0
    try:
        options, ros_args, log_dir = parse_graph_args(args)
    except UsageError as error:
        return _fail(f"graph: {error}", 2)
    try:
        specs = graph_nodes(options)
        commands = [(spec.name, node_command(spec, tuple(ros_args))) for spec in specs]
    except LookupError as error:  # includes ament_index's PackageNotFoundError
        return _fail(f"{error}; {_not_sourced()}", 1)
    latch = SignalLatch().install()
    lifeline.watch(lambda text: print(f"helix: {text}", file=sys.stderr, flush=True))
    supervisor = Supervisor(environment(), log_dir)
    status = 0
    try:
        for name, command in commands:
            supervisor.start(name, command)
        pids = " ".join(str(child.pid) for child in supervisor.children)
        recording = next(
            (s.parameters["recording_path"] for s in specs if s.name == "rerun_bridge"), None
        )
        print(
            f"helix: graph running in /{options.namespace.strip('/')} (real_time_factor "
            f"{options.real_time_factor:g}, use_sim_time {str(options.use_sim_time).lower()}, "
            f"lockstep {str(options.lockstep).lower()}, pids {pids})"
            + (f"; recording {recording}" if recording else "")
            + (f"; logs in {log_dir}" if log_dir else "")
            + "; Ctrl-C stops it",
            file=sys.stderr,
            flush=True,
        )
        while latch.signum is None:
            dead = supervisor.first_exited()
            if dead is not None:
                print(
                    f"helix: {dead.name} exited with {dead.returncode}; stopping the graph"
                    + (f"\n{dead.tail()}" if dead.log_path else ""),
                    file=sys.stderr,
                )
                status = 1
                break
            time.sleep(_POLL_S)
    finally:
        codes = supervisor.stop()
    unclean = {
        child.name: (codes[child.name], [signal.Signals(s).name for s in child.signals_sent])
        for child in supervisor.children
        if codes[child.name] != 0 or len(child.signals_sent) > 1
    }
    if status == 0 and unclean:
        print(f"helix: nodes did not stop cleanly (exit code, signals): {unclean}", file=sys.stderr)
        return 1
    if status == 0:
        print(f"helix: graph stopped ({latch.name}); every node exited 0", file=sys.stderr)
    return status


def main(argv: list[str] | None = None, prog: str = "helix") -> int:
    """Entry of bin/helix: ``prog`` is the name it was called by (a tool's link, or helix)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if prog in TOOLS:
        return run_tool(prog, argv)
    if not argv or argv[0] in ("-h", "--help"):
        print((__doc__ or "").strip())
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    handlers = {"run": cmd_run, "graph": cmd_graph, "executables": cmd_executables}
    if command in handlers:
        return handlers[command](rest)
    if command in TOOLS:
        return run_tool(command, rest)
    return _fail(
        f"unknown command {command!r}; commands: {', '.join(handlers)}, {', '.join(TOOLS)}", 2
    )
