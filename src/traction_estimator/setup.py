"""ament_python / setuptools metadata of ``traction_estimator``."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "traction_estimator"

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
        "Reduced-model identification, parameter estimation, natural identification and observers (virtual sensors); estimator node."
    ),
    license="Apache-2.0",
    python_requires=">=3.11,<3.12",
    entry_points={
        "console_scripts": ["estimator_node = traction_estimator.node:main"],
    },
)
