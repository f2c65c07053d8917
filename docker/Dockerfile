# helix on the official ROS 2 Jazzy image (Ubuntu 24.04 noble): the workspace built with
# colcon against /opt/ros/jazzy, the Python packages ROS has no apt keys for from PyPI.
# Not exercised by CI (no Docker engine there); linted by tests/docker/test_dockerfile.py.
#
#   docker build -f docker/Dockerfile -t helix:jazzy .          (from the repository root)
#   docker run --rm -it helix:jazzy                             (the graph, Ctrl-C stops it)
#
# docker/README.md has the compose file, the web viewer and the tests.
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# DDS discovery stays inside the container's (or the compose project's) network namespace.
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_BREAK_SYSTEM_PACKAGES=1

WORKDIR /helix

# System dependencies from the packages' manifests (rosdep keys: python3-numpy, -scipy,
# -networkx, -matplotlib, -yaml, -pytest, ...), and pip.
COPY helix_msgs/package.xml helix_msgs/package.xml
COPY helix_core/package.xml helix_core/package.xml
COPY helix_ros/package.xml helix_ros/package.xml
COPY helix_sim/package.xml helix_sim/package.xml
COPY helix_control/package.xml helix_control/package.xml
COPY helix_rerun/package.xml helix_rerun/package.xml
COPY helix_experiments/package.xml helix_experiments/package.xml
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3-pip \
    && rosdep update --rosdistro "$ROS_DISTRO" \
    && rosdep install --from-paths helix_* --ignore-src -y \
        --rosdistro "$ROS_DISTRO" \
    && rm -rf /var/lib/apt/lists/*

# What ROS does not ship: requirements/python-native.txt (scikit-fuzzy, ...), then
# requirements/rerun-native.txt with --no-deps: ROS Jazzy's message modules are compiled against
# Ubuntu's numpy 1.26, which must stay, but rerun-sdk declares numpy>=2 (see that file).
# --ignore-installed: pip cannot uninstall Debian's copies (they have no RECORD files).
COPY requirements/python-native.txt requirements/rerun-native.txt requirements/
RUN python3 -m pip install --ignore-installed -r requirements/python-native.txt \
    && python3 -m pip install --ignore-installed --no-deps -r requirements/rerun-native.txt \
    && python3 -c "import numpy, skfuzzy, rerun; assert numpy.__version__ < '2', numpy.__version__"

# The sources (ros2_ws/src links to the packages) and the build.
COPY . /helix
WORKDIR /helix/ros2_ws
RUN . "/opt/ros/$ROS_DISTRO/setup.sh" \
    && colcon build --event-handlers console_direct- \
        --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE=/usr/bin/python3 \
    && rm -rf build log
WORKDIR /helix

ENV PATH=/helix/bin:$PATH
COPY docker/entrypoint.sh /helix_entrypoint.sh
ENTRYPOINT ["/helix_entrypoint.sh"]
CMD ["ros2", "launch", "helix_bringup", "helix_graph.launch.py"]
