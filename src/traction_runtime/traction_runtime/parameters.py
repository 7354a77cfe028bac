"""A node's parameter table: typed, described and ranged declarations of a core's parameters.

:class:`ParameterTable` is a base of :class:`~traction_runtime.lifecycle.ManagedNode`: a core publishes its
parameters as a ``name: (default, description)`` table with ranges, and the node declares them in one call
(:meth:`ParameterTable.declare_table`), so that the file, the command line and a run-time set all meet the
same types and bounds.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from traction_contract.errors import ParameterError


def _as_kind(value: Any, kind: Parameter.Type) -> Any:
    """``value`` as a ``kind`` parameter value when it is an integer (list) for a double (list); else ``None``."""
    if kind is Parameter.Type.DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    ints = isinstance(value, (list, tuple)) and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    if kind is Parameter.Type.DOUBLE_ARRAY and value and ints:
        return [float(v) for v in value]
    return None


class ParameterTable(Node):
    """The parameter side of a traction node (a base of :class:`~traction_runtime.lifecycle.ManagedNode`)."""

    def declare_table(
        self,
        table: Mapping[str, tuple[Any, str]],
        ranges: Mapping[str, tuple[float, float]] | None = None,
        runtime: Iterable[str] = (),
    ) -> None:
        """Declare every ``name: (default, description)`` of a core's parameter table.

        Each parameter is statically typed by its default (an integer given for a floating-point parameter,
        in a file or at run time, is taken as that float), carries its description and, from ``ranges``, its
        ``floating_point_range`` / ``integer_range``, and is ``read_only`` unless named in ``runtime``: a set
        at run time of a start-up parameter is refused by ROS with the reason, never accepted and ignored.
        A start-up value outside its range is declared without the range, so that *configure* fails naming
        the parameter and its value (the core validates everything again).
        """
        runtime, ranges = set(runtime), ranges or {}
        for name, (default, desc) in table.items():
            kind = Parameter.Type.from_parameter_value(default)
            self._coerce_override(name, kind)
            descriptor = ParameterDescriptor(description=desc, read_only=name not in runtime)
            bounds = ranges.get(name)
            if bounds is not None and kind is Parameter.Type.DOUBLE:
                descriptor.floating_point_range = [
                    FloatingPointRange(from_value=float(bounds[0]), to_value=float(bounds[1]))
                ]
            elif bounds is not None and kind is Parameter.Type.INTEGER:
                descriptor.integer_range = [IntegerRange(from_value=int(bounds[0]), to_value=int(bounds[1]), step=1)]
            try:
                try:
                    self.declare_parameter(name, default, descriptor)
                except InvalidParameterValueException:  # out of range: configure names it
                    descriptor.floating_point_range, descriptor.integer_range = [], []
                    self.declare_parameter(name, default, descriptor)
            except InvalidParameterTypeException:
                given = self._parameter_overrides[name].value
                raise ParameterError(
                    f"parameter {name} must be of type {kind.name.lower()} (as its default {default!r}), got {given!r}"
                ) from None

    def _coerce_override(self, name: str, kind: Parameter.Type) -> None:
        given = self._parameter_overrides.get(name)
        if given is not None and (value := _as_kind(given.value, kind)) is not None:
            self._parameter_overrides[name] = Parameter(name, value=value)

    def _coerce_sets(self, parameters: list[Parameter]) -> list[Parameter]:
        """Run-time sets: an integer for a floating-point parameter is that float (``kp_nms_per_rad := 2000``)."""
        out = []
        for p in parameters:
            declared = self._parameters.get(p.name)
            value = None if declared is None else _as_kind(p.value, declared.type_)
            out.append(p if value is None else Parameter(p.name, value=value))
        return out

    def values_of(self, names: Iterable[str]) -> dict[str, Any]:
        """The current values of ``names``."""
        return {name: self.get_parameter(name).value for name in names}
