"""ament_python / setuptools metadata of ``traction_runtime``."""

from setuptools import find_packages, setup

PACKAGE = "traction_runtime"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Traction control team",
    maintainer_email="traction@example.org",
    description=(
        "The node runtime: managed lifecycle nodes, topic following, executors, supervision, diagnostics findings and the command-authority check."
    ),
    license="Apache-2.0",
    python_requires=">=3.11,<3.12",
)
