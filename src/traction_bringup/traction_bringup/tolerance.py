"""Per-signal tolerances of ``traction resim``, ``traction diff`` and ``traction rerun`` (``--tolerance``).

``--tolerance VALUE`` sets every signal's tolerance, in each signal's own unit; ``--tolerance SIGNAL=VALUE``
(repeatable) one signal's, over it. A signal is named by the end of its name: ``torque_command`` (resim's
``T*``), ``virtual_sensors`` (resim's ``T~67``), or a compared field of diff, ``torque_reference_nm``,
``plant/state.wheelset_shaft_torque_nm``, ``/axle2/drive/feedback.motor_speed_rad_s``; where several keys name
a signal, the longest wins. The default is :data:`DEFAULT` everywhere: the current code reproduces its own
bags bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from traction_contract.errors import ParameterError

#: every signal's tolerance unless ``--tolerance`` says otherwise, in the signal's unit
DEFAULT = 1e-6


def _check(key: str, value: float) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        what = f"--tolerance {key}=VALUE" if key else "--tolerance"
        raise ParameterError(f"{what} must be a finite number >= 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Tolerances:
    """A tolerance for every signal (``default``) and for some by name (``by_signal``: a key applies to the
    signals whose name ends with it)."""

    default: float = DEFAULT
    by_signal: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check("", self.default)
        for key, value in self.by_signal.items():
            _check(key, value)

    def of(self, signal: str) -> float:
        """The tolerance of ``signal`` (the longest key it ends with, else the default)."""
        keys = [k for k in self.by_signal if signal == k or signal.endswith(("/" + k, "." + k))]
        return self.by_signal[max(keys, key=len)] if keys else self.default

    @classmethod
    def parse(cls, items: Sequence[str], known: Sequence[str]) -> Tolerances:
        """From ``--tolerance`` items (``VALUE`` or ``SIGNAL=VALUE``); ``known`` are the full names of the
        signals a key may name the end of (an unknown key is refused, listing them)."""
        default, by_signal = DEFAULT, {}
        for item in items:
            key, sep, text = item.rpartition("=")
            try:
                value = float(text)
            except ValueError:
                raise ParameterError(f"--tolerance {item!r}: {text!r} is not a number") from None
            if not sep:
                default = _check("", value)
                continue
            if not any(k == key or k.endswith(("/" + key, "." + key)) or key.endswith(k) for k in known):
                raise ParameterError(f"--tolerance {item!r}: no signal {key!r}; the signals: {', '.join(known)}")
            by_signal[key] = _check(key, value)
        return cls(default, by_signal)

    @classmethod
    def of_value(cls, value: float | Tolerances) -> Tolerances:
        """``value`` as a :class:`Tolerances` (a number: every signal's)."""
        return value if isinstance(value, Tolerances) else cls(_check("", value))
