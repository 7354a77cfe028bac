"""The parameters a resimulation runs the controller and estimator with (:mod:`traction_bringup.resim`).

Each node's defaults, the values the bag recorded (its provenance's ``parameters.yaml``: ``controller`` or, in a
vehicle's bag, ``axle<i>/controller``) over them, a ``--controller-params`` file over those, and the ``--set``
overrides (``estimator.<name>=VALUE`` for the estimator) over all.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from traction_contract.errors import ParameterError

#: the prefix of an ``--set`` key that names an estimator parameter (``estimator.observer.zeta=0.9``)
ESTIMATOR_PREFIX = "estimator."


def _parse(key: str, text: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"--set {key}={text}: not a value ({exc})") from None


def _recorded(provenance_parameters: str, node: str, namespace: str) -> dict[str, Any]:
    """The recorded parameters of ``node`` (``axle2/controller`` in a vehicle's bag, else ``controller``)."""
    files = yaml.safe_load(provenance_parameters) or {}
    key = f"{namespace.strip('/')}/{node}" if f"{namespace.strip('/')}/{node}" in files else node
    return dict(files.get(key, {}).get("ros__parameters", {}))


def estimator_values(
    provenance_parameters: str | None, overrides: Mapping[str, str] | None = None, namespace: str = ""
) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
    """The estimator's parameter values for a resimulation: its defaults, the recorded ones (of the estimator
    in ``namespace``) over them, the ``--set estimator.<name>=VALUE`` overrides over both; returns
    ``(values, assumed, overrides)``."""
    from traction_estimator.session import PARAMETERS

    values = {k: default for k, (default, _) in PARAMETERS.items()}
    assumed = []
    if provenance_parameters is None:
        assumed.append("the bag records no parameters: the estimator's defaults")
    else:
        recorded = _recorded(provenance_parameters, "estimator", namespace)
        values.update({k: v for k, v in recorded.items() if k in PARAMETERS})
    parsed = {}
    for key, text in (overrides or {}).items():
        name = key.removeprefix(ESTIMATOR_PREFIX)
        if name not in PARAMETERS:
            raise ParameterError(f"--set {key}: no such estimator parameter; known: {', '.join(sorted(PARAMETERS))}")
        parsed[key] = _parse(key, text)
    values.update({k.removeprefix(ESTIMATOR_PREFIX): v for k, v in parsed.items()})
    return values, assumed, parsed


#: what a node's parameter file may hold beside the session's parameters (the node's own, not resimulated)
NODE_KEYS = frozenset({"autostart", "use_sim_time"})


def params_file_values(path: str | Path, node: str = "controller") -> dict[str, Any]:
    """The parameters of ``node`` in a ROS 2 parameter file (``--controller-params``): its ``/**``, ``node`` or
    ``/node`` entry, nested names joined by dots (``slip_reference.times_s``).

    Raises
    ------
    ParameterError
        The file is missing, not YAML, or holds no such entry with a ``ros__parameters`` mapping (named).
    """
    p = Path(path)
    try:
        files = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ParameterError(f"--controller-params {p}: cannot read it ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ParameterError(f"--controller-params {p}: not YAML ({exc})") from None
    entry = next((files[k] for k in ("/**", node, f"/{node}") if isinstance(files, dict) and k in files), None)
    params = entry.get("ros__parameters") if isinstance(entry, dict) else None
    if not isinstance(params, dict):
        raise ParameterError(
            f"--controller-params {p}: no '/**', '{node}' or '/{node}' entry with a ros__parameters mapping"
        )
    flat: dict[str, Any] = {}

    def walk(prefix: str, d: Mapping[str, Any]) -> None:
        for k, v in d.items():
            name = f"{prefix}{k}"
            if isinstance(v, dict):
                walk(f"{name}.", v)
            else:
                flat[name] = v

    walk("", params)
    return flat


def controller_values(
    provenance_parameters: str | None,
    overrides: Mapping[str, str],
    namespace: str = "",
    file_values: Mapping[str, Any] | None = None,
) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
    """The controller's parameter values for a resimulation: its defaults, the recorded ones (of the controller
    in ``namespace``) over them, the
    overrides over both (each text read as YAML: ``0.5``, ``true``, ``[0.0, 0.4]``, ``modal_state``).

    Returns ``(values, assumed, overrides)``; an override naming no controller parameter raises, listing them.
    """
    from traction_controller.session import PARAMETERS

    values = {k: default for k, (default, _) in PARAMETERS.items()}
    assumed = []
    if provenance_parameters is None:
        assumed.append("the bag records no parameters: the controller's defaults")
    else:
        recorded = _recorded(provenance_parameters, "controller", namespace)
        values.update({k: v for k, v in recorded.items() if k in PARAMETERS})
    parsed: dict[str, Any] = {}
    for key, value in (file_values or {}).items():  # --controller-params, under --set
        if key in NODE_KEYS:
            continue
        if key not in PARAMETERS:
            raise ParameterError(
                f"--controller-params: {key}: no such controller parameter; known: {', '.join(sorted(PARAMETERS))}"
            )
        parsed[key] = value
    for key, text in overrides.items():
        if key.startswith(ESTIMATOR_PREFIX):
            continue  # estimator_values'
        if key not in PARAMETERS:
            raise ParameterError(
                f"--set {key}: no such controller parameter (an estimator's is {ESTIMATOR_PREFIX}<name>); known: "
                f"{', '.join(sorted(PARAMETERS))}"
            )
        parsed[key] = _parse(key, text)
    values.update(parsed)
    return values, assumed, parsed
