from glob import glob

from setuptools import find_packages, setup

package_name = "helix_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="helix developers",
    maintainer_email="helix@example.com",
    description="Staged P / fuzzy-PI controller of the helix microrobot, goal command.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller = helix_control.controller_node:main",
            "goal = helix_control.goal_command:main",
        ],
    },
)
