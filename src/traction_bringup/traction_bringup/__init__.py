"""Composition root: the ``traction`` command, scenarios and graph configurations."""

from __future__ import annotations

__version__ = "0.1.0"

#: ``rclpy.init`` arguments of the command-line tools: their command line is theirs, not rcl's (rcl would read
#: a ``--remap FROM:=TO`` of ``traction replay`` as a deprecated remap rule outside ``--ros-args`` and warn)
CLI_ARGS = ["traction"]
