"""A node logger that costs microseconds, not milliseconds, per message.

rclpy's :class:`~rclpy.impl.rcutils_logger.RcutilsLogger` finds every message's call site with
``inspect.getframeinfo``, which reads the caller's source and, through ``inspect.getmodule``, walks every
loaded module resolving its path: milliseconds per message in a process that has loaded the control unit,
tens of milliseconds the first time. The controller logs each state transition from its feedback callback,
so with rclpy's logger the first transition of a real-time run would stall the control loop past the
drive's watchdog.

:class:`NodeLogger` takes the call site from the frame itself (``sys._getframe``: function, file, line) and
hands the message to the same rcutils entry point, so the console, ``/rosout`` and the log files receive
exactly what they did. Its filters: ``throttle_duration_sec`` (per call site, by the steady clock, as
rclpy's default time source); any other keyword goes to rclpy's own implementation.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.impl.rcutils_logger import RcutilsLogger

#: the call sites of these files are the logger's own, not the caller's
_OWN_FILES = frozenset({__file__, sys.modules[RcutilsLogger.__module__].__file__})


class NodeLogger(RcutilsLogger):
    """:class:`RcutilsLogger` without its per-message source lookup (module docstring).

    Parameters
    ----------
    name
        The logger's name (a node's: its fully qualified name with dots).
    """

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self._throttled: dict[tuple[Any, int], float] = {}

    def log(self, message: Any, severity: Any, **kwargs: Any) -> bool:
        """Log ``message`` at ``severity``; False if the level or a throttle filtered it out."""
        throttle_s = kwargs.pop("throttle_duration_sec", None)
        if kwargs:  # once, skip_first, a time source, another name: rclpy's own filters
            if throttle_s is not None:
                kwargs["throttle_duration_sec"] = throttle_s
            return bool(super().log(message, severity, **kwargs))
        if not _rclpy.rclpy_logging_logger_is_enabled_for(self.name, int(severity)):
            return False
        frame = sys._getframe(1)
        while frame.f_code.co_filename in _OWN_FILES and frame.f_back is not None:
            frame = frame.f_back
        if throttle_s is not None:
            site, now = (frame.f_code, frame.f_lineno), time.monotonic()
            last = self._throttled.get(site)
            if last is not None and now - last < float(throttle_s):
                return False
            self._throttled[site] = now
        code = frame.f_code
        _rclpy.rclpy_logging_rcutils_log(
            int(severity), self.name, str(message), code.co_name, code.co_filename, frame.f_lineno
        )
        return True
