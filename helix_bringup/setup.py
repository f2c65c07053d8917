from glob import glob

from setuptools import find_packages, setup

package_name = "helix_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="helix developers",
    maintainer_email="helix@example.com",
    description="Bring-up of the helix graph: graph spec, launch file, supervisor, main job.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "main_job = helix_bringup.main_job:main",
        ],
    },
)
