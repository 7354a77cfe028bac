"""ament_python / setuptools metadata of ``traction_contract``."""

from setuptools import find_packages, setup

PACKAGE = "traction_contract"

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
    description=("The topic contract: topic names, types and QoS profiles every traction node and tool uses."),
    license="Apache-2.0",
    python_requires=">=3.11,<3.12",
)
