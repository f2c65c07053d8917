from setuptools import find_packages, setup

package_name = "helix_experiments"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="helix developers",
    maintainer_email="helix@example.com",
    description="Headless closed-loop experiments of helix.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "experiment = helix_experiments.experiment:main",
            "paper_figures = helix_experiments.paper_figures:main",
            "sweep = helix_experiments.sweep:main",
        ],
    },
)
