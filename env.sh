# Source this file (bash) for interactive use:   source env.sh
# It activates the project venv, points ament at it (PyPI route), sources the ros2_ws overlay,
# puts bin/ on PATH (the `helix` command, and `experiment`, `open_loop`, `paper_figures`,
# `sweep`, `main_job`: links to it), and keeps DDS discovery on this machine.
# Build first with `make setup` (or `make test` / `make demo`, which set up on first use).

HELIX_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
export HELIX_ROOT

# DDS discovery stays on this machine unless the user explicitly chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}

if [ -f "$HELIX_ROOT/.venv/bin/activate" ]; then
  # shellcheck disable=SC1091
  VIRTUAL_ENV_DISABLE_PROMPT=1 source "$HELIX_ROOT/.venv/bin/activate"
  if [ "${ROS_DISTRO:-}" = jazzy ]; then
    # Native route: apt's colcon writes #!/usr/bin/python3 into the installed executables, so
    # `ros2 run` would not see the venv; put its site-packages on PYTHONPATH.
    helix_site=$(python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
    case ":${PYTHONPATH:-}:" in *":$helix_site:"*) ;; *) export PYTHONPATH="$helix_site${PYTHONPATH:+:$PYTHONPATH}" ;; esac
    unset helix_site
  else
    # PyPI route: the ROS wheels install their ament index into the venv.
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  fi
else
  echo "helix: no .venv yet; run 'make setup' first" >&2
fi

if [ -z "${HELIX_SKIP_OVERLAY:-}" ] && [ -f "$HELIX_ROOT/ros2_ws/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$HELIX_ROOT/ros2_ws/install/setup.bash"
fi

case ":$PATH:" in *":$HELIX_ROOT/bin:"*) ;; *) export PATH="$HELIX_ROOT/bin:$PATH" ;; esac
