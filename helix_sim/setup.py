from glob import glob

from setuptools import find_packages, setup

package_name = "helix_sim"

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
    description="Simulated helix microrobot: plant core, simulator and camera nodes, open_loop.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "simulator = helix_sim.simulator_node:main",
            "camera_standin = helix_sim.camera_standin_node:main",
            "open_loop = helix_sim.open_loop:main",
        ],
    },
)
