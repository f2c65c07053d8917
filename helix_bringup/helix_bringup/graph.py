"""The helix node graph, defined once: which nodes, from which packages, with which files.

The launch file (``launch/helix_graph.launch.py``), ``helix graph``, the main job and the
graph tests all build their processes from :func:`graph_nodes`; nothing else names an
executable, a parameter file or the namespace of the graph.

    simulator (helix_sim)       pose, pose_truth, /clock  <- flagella_rates
    controller (helix_control)  flagella_rates, controller_state  <- pose, goal, goal_pose
    rerun_bridge (helix_rerun)  a Rerun recording  <- pose, pose_truth, goal, flagella_rates,
                                controller_state   (only with ``bridge``)

Parameter precedence, lowest first (the same for the launch file and the command lines):
the shipped parameter file of the node, the user's ``params_file``, then what the graph's
arguments set (``real_time_factor``, ``lockstep``, ``use_sim_time``, ``sink``,
``recording_path``) and any per-node ``extra`` parameters.

This module needs no ROS to be imported (the executable and share paths are looked up in the
ament index only when a command line is built).
"""

from __future__ import annotations

import json
import math
import os
import re
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

#: Where a lockstep simulator's wait for the controller's answer ends [s of wall time]. The
#: wait is there only so a hung controller cannot stop sim time for ever. An answer later than
#: this arrives while the simulator waits for the answer to the *next* pose and is taken for
#: it, so from then on the loop runs one pose period behind (each late answer adds one more):
#: beside two CPU hogs answers came later than the simulator's default (0.1 s) in 3 of 5 Fig. 6
#: runs, which changed the final errors, and is how the Fig. 6 graph test once ended in ORIENT
#: after HOLD. Kept below the controller's ``wall_pose_timeout_s`` (2 s): a pose lost at start-up
#: (the simulator can match the controller's rates publisher before the controller's pose
#: subscription matches the simulator) then costs 1 s, not a 'stale pose' FAULT.
LOCKSTEP_TIMEOUT_S = 1.0

NODE_NAMES = ("simulator", "controller", "rerun_bridge")
SINK_CHOICES = ("auto", "save", "spawn", "connect", "serve")
_NAMESPACE_PATTERN = re.compile(r"^/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")
#: The simulator's bound on real_time_factor (its parameter spec may be narrower).
_MAX_REAL_TIME_FACTOR = 1000.0


@dataclass(frozen=True)
class GraphArgument:
    """One argument of the graph: a launch argument and a ``helix graph`` option."""

    name: str
    default: str
    description: str
    flag: str  # the `helix graph` option; a bool default "false" is a switch, "true" --no-...
    metavar: str = ""


GRAPH_ARGUMENTS: tuple[GraphArgument, ...] = (
    GraphArgument(
        "namespace", "helix", "namespace of the graph (one per robot)", "--namespace", "NS"
    ),
    GraphArgument(
        "use_sim_time",
        "true",
        "controller and bridge follow the simulator's /clock",
        "--no-sim-time",
    ),
    GraphArgument(
        "real_time_factor", "1.0", "sim seconds per wall second", "--real-time-factor", "F"
    ),
    GraphArgument(
        "lockstep",
        "false",
        "simulator holds sim time until each pose is answered (wall timeout "
        f"{LOCKSTEP_TIMEOUT_S:g} s)",
        "--lockstep",
    ),
    GraphArgument("bridge", "false", "also start the Rerun bridge", "--bridge"),
    GraphArgument(
        "sink",
        "auto",
        f"bridge: one of {', '.join(SINK_CHOICES)} (auto: spawn with a display, else save)",
        "--sink",
        "SINK",
    ),
    GraphArgument(
        "recording_path",
        "",
        "bridge: the .rrd file ('' = <ROS log folder>/helix/helix_<date>_<pid>.rrd)",
        "--recording-path",
        "PATH",
    ),
    GraphArgument(
        "params_file",
        "",
        "a parameter file for every node, over the shipped ones ('' = none)",
        "--params-file",
        "FILE",
    ),
)


@dataclass(frozen=True)
class GraphOptions:
    """The graph's arguments, typed and checked (see :data:`GRAPH_ARGUMENTS`).

    ``extra`` maps a node name to parameters set on that node last (the main job's plant,
    mission and viewer settings).
    """

    namespace: str = "helix"
    use_sim_time: bool = True
    real_time_factor: float = 1.0
    lockstep: bool = False
    bridge: bool = False
    sink: str = "auto"
    recording_path: str = ""
    params_file: str = ""
    extra: Mapping[str, Mapping[str, object]] = field(default_factory=dict)

    def __post_init__(self):
        if not _NAMESPACE_PATTERN.match(self.namespace):
            raise ValueError(
                f"namespace must be a ROS name like 'helix' or '/robot2', got {self.namespace!r}"
            )
        rtf = self.real_time_factor
        if not (math.isfinite(rtf) and 0.0 < rtf <= _MAX_REAL_TIME_FACTOR):
            raise ValueError(
                f"real_time_factor must be in (0, {_MAX_REAL_TIME_FACTOR:g}], got {rtf!r}"
            )
        if self.sink not in SINK_CHOICES:
            raise ValueError(f"sink must be one of {', '.join(SINK_CHOICES)}, got {self.sink!r}")
        if self.params_file and not Path(self.params_file).is_file():
            raise ValueError(f"params_file {self.params_file!r} is not a file")
        unknown = sorted(set(self.extra) - set(NODE_NAMES))
        if unknown:
            raise ValueError(f"extra parameters for unknown node(s) {', '.join(unknown)}")


def _parse_bool(name: str, text: str) -> bool:
    lowered = text.strip().lower()
    if lowered not in ("true", "false"):
        raise ValueError(f"{name} must be true or false, got {text!r}")
    return lowered == "true"


def _parse_float(name: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{name} must be a number, got {text!r}") from None


def options_from_arguments(values: Mapping[str, str]) -> GraphOptions:
    """:class:`GraphOptions` from argument strings (launch configurations); missing ones take
    their defaults. Raises ``ValueError`` with the reason for a bad or unknown argument."""
    known = {argument.name: argument.default for argument in GRAPH_ARGUMENTS}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown graph argument(s) {', '.join(unknown)}")
    text = {**known, **values}
    return GraphOptions(
        namespace=text["namespace"].strip(),
        use_sim_time=_parse_bool("use_sim_time", text["use_sim_time"]),
        real_time_factor=_parse_float("real_time_factor", text["real_time_factor"]),
        lockstep=_parse_bool("lockstep", text["lockstep"]),
        bridge=_parse_bool("bridge", text["bridge"]),
        sink=text["sink"].strip(),
        recording_path=text["recording_path"].strip(),
        params_file=text["params_file"].strip(),
    )


@dataclass(frozen=True)
class NodeSpec:
    """One process of the graph.

    ``params_files`` are applied in order, then ``parameters`` (which win). ``subscribes``
    and ``publishes`` are the node's relative topics that tell it is connected.
    """

    name: str
    package: str
    executable: str
    namespace: str
    params_files: tuple[str, ...]
    parameters: Mapping[str, object]
    subscribes: tuple[str, ...]
    publishes: tuple[str, ...]


def ros_log_dir() -> Path:
    """The ROS log folder, by the rule of rcl's logging: ``ROS_LOG_DIR``, else
    ``$ROS_HOME/log``, else ``~/.ros/log``."""
    if os.environ.get("ROS_LOG_DIR"):
        return Path(os.environ["ROS_LOG_DIR"]).expanduser()
    if os.environ.get("ROS_HOME"):
        return Path(os.environ["ROS_HOME"]).expanduser() / "log"
    return Path.home() / ".ros" / "log"


def default_recording_path() -> str:
    """``<ROS log folder>/helix/helix_<local date-time>_<pid>.rrd`` (never the working dir)."""
    stamp = time.strftime("%Y-%m-%d-%H-%M-%S")
    return str(ros_log_dir() / "helix" / f"helix_{stamp}_{os.getpid()}.rrd")


def share_file(package: str, relative: str) -> str:
    """A file installed in ``share/<package>/`` (looked up in the ament index)."""
    from ament_index_python.packages import get_package_share_directory

    return str(Path(get_package_share_directory(package)) / relative)


def graph_nodes(options: GraphOptions) -> list[NodeSpec]:
    """The processes of the graph for ``options``, in start order."""
    user = (options.params_file,) if options.params_file else ()
    namespace = options.namespace.strip("/")
    simulator = {"real_time_factor": float(options.real_time_factor), "lockstep": options.lockstep}
    if options.lockstep:
        simulator["lockstep_timeout_s"] = LOCKSTEP_TIMEOUT_S
    nodes = [
        NodeSpec(
            "simulator",
            "helix_sim",
            "simulator",
            namespace,
            (share_file("helix_sim", "config/simulator.yaml"), *user),
            {**simulator, **options.extra.get("simulator", {})},
            subscribes=("flagella_rates",),
            publishes=("pose",),
        ),
        NodeSpec(
            "controller",
            "helix_control",
            "controller",
            namespace,
            (share_file("helix_control", "config/controller.yaml"), *user),
            {"use_sim_time": options.use_sim_time, **options.extra.get("controller", {})},
            subscribes=("pose", "goal"),
            publishes=("flagella_rates", "controller_state"),
        ),
    ]
    if options.bridge:
        bridge = {
            "use_sim_time": options.use_sim_time,
            "sink": options.sink,
            "recording_path": options.recording_path or default_recording_path(),
        }
        nodes.append(
            NodeSpec(
                "rerun_bridge",
                "helix_rerun",
                "rerun_bridge",
                namespace,
                user,
                {**bridge, **options.extra.get("rerun_bridge", {})},
                subscribes=("pose", "goal", "flagella_rates", "controller_state"),
                publishes=(),
            )
        )
    return nodes


def ros_literal(value: object) -> str:
    """``value`` as the right-hand side of ``-p name:=VALUE`` (YAML: floats keep their dot,
    strings are quoted so '1' or '' stay strings)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return "[" + ",".join(ros_literal(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value))


def executable_path(package: str, executable: str) -> Path:
    """``<prefix of package>/lib/<package>/<executable>``: what ``ros2 run`` starts.

    Raises ``LookupError`` with what to do when the package or the executable is missing.
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise LookupError(
            f"package {package!r} is not installed or not sourced (make setup; source env.sh)"
        ) from None
    path = Path(prefix) / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise LookupError(f"no executable {executable!r} in package {package!r} ({path})")
    return path


def node_command(spec: NodeSpec, ros_args: tuple[str, ...] = ()) -> list[str]:
    """The command line of one node (``ros_args`` last: the user's ``--ros-args`` win)."""
    command = [
        str(executable_path(spec.package, spec.executable)),
        "--ros-args",
        "-r",
        f"__node:={spec.name}",
        "-r",
        f"__ns:=/{spec.namespace}",
    ]
    for path in spec.params_files:
        command += ["--params-file", path]
    for name, value in spec.parameters.items():
        command += ["-p", f"{name}:={ros_literal(value)}"]
    return command + list(ros_args)
