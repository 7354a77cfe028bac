"""ament_python / setuptools metadata of ``traction_bringup``."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "traction_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={
        PACKAGE: ["py.typed", "data/*.yaml", "data/*.xml", "data/**/*.yaml", "scenarios/*.yaml", "graphs/*.yaml"]
    },
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/foxglove", glob("foxglove/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Traction control team",
    maintainer_email="traction@example.org",
    description="Composition root: the `traction` command, scenarios and graph configurations.",
    license="Apache-2.0",
    python_requires=">=3.11,<3.12",
    entry_points={
        "console_scripts": ["traction = traction_bringup.cli:main"],
    },
)
