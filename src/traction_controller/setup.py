"""ament_python / setuptools metadata of ``traction_controller``."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "traction_controller"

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
        "PI speed control, passive readhesion, modal state control, virtual absorber and filters, looping state machine; controller node."
    ),
    license="Apache-2.0",
    python_requires=">=3.11,<3.12",
    entry_points={
        "console_scripts": ["controller_node = traction_controller.node:main"],
    },
)
