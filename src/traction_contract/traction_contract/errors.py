"""The project's one error tree: every error a traction package raises on purpose.

Every class is a :class:`TractionError` and also derives from the matching built-in, so a generic caller
that catches ``ValueError``, ``LookupError`` or ``OSError`` keeps working. Node adapters catch
:class:`TractionError` at the boundary, log it and move to FAULT; a wrapper that adds context (a bag's
path, a scenario's file) raises ``from`` the original, so the cause stays on the exception.

The tree lives in the contract because the contract is the bottom of the import graph (contract, runtime,
then the node packages, then bringup): its message readers raise :class:`MessageError` and
:class:`UnknownMessageTypeError` themselves. This module imports nothing, so a numerical core that
raises :class:`ParameterError` imports no ROS.

::

    TractionError
    ├── ParameterError (ValueError)
    │   └── ScenarioError
    ├── ModelError (ValueError)
    ├── MessageError (ValueError)
    ├── UnknownMessageTypeError (LookupError)
    ├── SimulationError (RuntimeError)
    │   └── LockstepError
    ├── IdentificationError (RuntimeError)
    └── BagError (OSError)
"""

from __future__ import annotations


class TractionError(Exception):
    """Base class of all errors raised by the traction packages."""


class ParameterError(TractionError, ValueError):
    """A parameter (file, dataclass field, ROS parameter) has a bad value.

    The message names the field and the offending value.
    """


class ScenarioError(ParameterError):
    """A scenario file is unknown or malformed."""


class ModelError(TractionError, ValueError):
    """A model cannot be built or evaluated (e.g. a topology that is not a tree)."""


class MessageError(TractionError, ValueError):
    """Bytes that do not hold a message of their type: CDR too short for it or for its strings, or an
    encapsulation other than plain CDR. The message names the topic, the length and the reason."""


class UnknownMessageTypeError(TractionError, LookupError):
    """A ``pkg/msg/Type`` whose Python class is not installed, or a malformed type name (the message names it)."""


class SimulationError(TractionError, RuntimeError):
    """A simulation step received invalid input (NaN torque, wrong step, ...)."""


class LockstepError(SimulationError):
    """The lockstep protocol was violated (missing, late or out-of-step command)."""


class IdentificationError(TractionError, RuntimeError):
    """Identification or estimation failed (e.g. fewer than two modes excited)."""


class BagError(TractionError, OSError):
    """A bag cannot be written or read (truncated file, unknown topic, ...)."""
