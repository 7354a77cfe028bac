"""ament_python / setuptools metadata of ``traction_monitor``."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "traction_monitor"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={PACKAGE: ["py.typed", "data/*.yaml", "data/**/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Traction control team",
    maintainer_email="traction@example.org",
    description=(
        "Load-cycle and gradient spectra, maintenance diagnostics, MCAP recorder, replay and reports; monitor node."
    ),
    license="Apache-2.0",
    python_requires=">=3.11,<3.12",
    entry_points={
        "console_scripts": [
            "recorder_node = traction_monitor.recorder_node:main",
            "monitor_node = traction_monitor.node:main",
        ],
    },
)
