"""Domain exception hierarchy shared by every traction package.

Every error the project raises on purpose is a :class:`TractionError`. The
subclasses also derive from the matching built-in, so generic callers that
catch ``ValueError`` or ``OSError`` keep working. Node adapters catch
``TractionError`` at the boundary, log it and move to FAULT.
"""

from __future__ import annotations


class TractionError(Exception):
    """Base class of all errors raised by the traction packages."""


class ParameterError(TractionError, ValueError):
    """A parameter (file, dataclass field, ROS parameter) has a bad value.

    The message names the field and the offending value.
    """


class ModelError(TractionError, ValueError):
    """A model cannot be built or evaluated (e.g. a topology that is not a tree)."""


class SimulationError(TractionError, RuntimeError):
    """A simulation step received invalid input (NaN torque, wrong step, ...)."""


class LockstepError(SimulationError):
    """The lockstep protocol was violated (missing, late or out-of-step command)."""


class IdentificationError(TractionError, RuntimeError):
    """Identification or estimation failed (e.g. fewer than two modes excited)."""


class BagError(TractionError, OSError):
    """A bag cannot be written or read (truncated file, unknown topic, ...)."""


class ScenarioError(ParameterError):
    """A scenario file is unknown or malformed."""


class MessageError(TractionError, ValueError):
    """A message that does not hold its type (CDR bytes too short for it); names the topic and the length."""
