"""Versioned YAML parameter files of the drive-trains.

A drive-train is named (``branched``, ``unbranched_rubber``,
``unbranched_curved_tooth``, ``axle_hung``: files shipped in
``traction_plant/data/drivetrains/``) or given as a path to a YAML file of the
same schema. Unknown keys and bad values raise :class:`ParameterError`
naming the file, the key and the value.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from traction_contract.errors import ParameterError
from traction_plant.drivetrain import DriveTrainParameters, Shaft

SCHEMA_VERSION = 1
DRIVETRAIN_NAMES = ("branched", "unbranched_rubber", "unbranched_curved_tooth", "axle_hung")

_TOP_KEYS = {
    "schema_version",
    "name",
    "description",
    "derivation",
    "motor",
    "direct_wheel",
    "indirect_wheel",
    "brakes",
    "wheel_radius_new_m",
    "wheel_disc_inertia_fraction",
    "hollow_shaft",
    "wheelset_shaft",
    "inertias",
    "shafts",
    "reference",
}
_INERTIA_KEYS = {"number", "name", "j_kgm2"}
_SHAFT_KEYS = {"name", "c_nm_per_rad", "d_nms_per_rad", "ratio", "backlash_rad", "rubber", "note"}


#: Directory of the shipped drive-train parameter files.
DRIVETRAIN_DIR = Path(str(resources.files("traction_plant") / "data" / "drivetrains"))


def is_path(name_or_path: str | Path) -> bool:
    """Whether a name-or-path text names a file (ends in ``.yaml``/``.yml`` or holds a ``/``)."""
    text = str(name_or_path)
    return text.endswith((".yaml", ".yml")) or "/" in text


def read_named_yaml(
    name_or_path: str | Path, directory: Path, what: str, error: type[ParameterError] = ParameterError
) -> tuple[Path, Any]:
    """A YAML file by built-in name (``directory/<name>.yaml``) or by path, parsed with ``yaml.safe_load``.

    Shared by the drive-train parameters, the estimator's design stage, the controller's tunings, the
    scenarios and the graph files, so that all of them resolve names and report a missing or malformed file
    in the same words.

    Parameters
    ----------
    name_or_path
        A built-in name, or a path (see :func:`is_path`).
    directory
        Where the built-in files are.
    what
        What the file is, for the error messages (``"modal state tuning"``).
    error
        The :class:`ParameterError` subclass to raise (``ScenarioError``, ``GraphFileError``).

    Returns
    -------
    tuple of (Path, Any)
        The file's path and its parsed content (not yet validated).

    Raises
    ------
    ParameterError
        No such file (naming ``what``, the text, the path and the built-in names), or not valid YAML.
    """
    text = str(name_or_path)
    path = Path(text) if is_path(text) else directory / f"{text}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in directory.glob("*.yaml")))
        raise error(f"no {what} {text!r}: no file {path} (built-in: {known})")
    try:
        return path, yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML: {exc}") from exc


def builtin_path(name: str) -> Path:
    """Path of the shipped parameter file of drive-train ``name``."""
    if name not in DRIVETRAIN_NAMES:
        raise ParameterError(
            f"unknown drive-train {name!r}; choose one of {', '.join(DRIVETRAIN_NAMES)} "
            "or give a path to a parameter file"
        )
    return DRIVETRAIN_DIR / f"{name}.yaml"


def _check_keys(where: str, data: Any, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise ParameterError(f"{where}: expected a mapping, got {type(data).__name__}")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ParameterError(f"{where}: unknown key(s) {', '.join(unknown)}")
    return data


def dataclass_from_mapping(
    kind: Any, data: Any, where: str, *, optional: Iterable[str] = (), ignore: Iterable[str] = ()
) -> Any:
    """``kind(**data)`` for a (frozen) dataclass read from a YAML mapping, every error naming ``where``.

    An unknown key (not a field, not in ``ignore``) or a missing field (without a default the caller names
    in ``optional``) is refused naming them; lists become tuples; the dataclass's own validation errors
    (and a ``TypeError``) are prefixed with ``where``.
    """
    if not isinstance(data, dict):
        raise ParameterError(f"{where} must be a mapping, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(kind) if f.init}
    skip = set(ignore)
    unknown = set(data) - names - skip
    if unknown:
        raise ParameterError(f"{where}: unknown field(s) {', '.join(sorted(unknown))}")
    missing = names - set(data) - set(optional)
    if missing:
        raise ParameterError(f"{where}: missing field(s) {', '.join(sorted(missing))}")
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items() if k not in skip}
    try:
        return kind(**kwargs)
    except (ParameterError, TypeError) as exc:
        raise ParameterError(f"{where}: {exc}") from exc


def load_drivetrain(
    name_or_path: str | Path,
    wheel_radius_ratio: float = 1.0,
    rubber_stiffness_ratio: float = 1.0,
) -> DriveTrainParameters:
    """Load a drive-train by name or from a YAML path, at a wear and ageing state.

    Parameters
    ----------
    name_or_path
        A shipped drive-train (``branched``, ``unbranched_rubber``, ``unbranched_curved_tooth``,
        ``axle_hung``: ``data/drivetrains/<name>.yaml``) or the path of a parameter file.
    wheel_radius_ratio
        ``r_w'``, the worn wheel radius over the new one (Eq. 4.36): the wheel inertias follow the wear law.
    rubber_stiffness_ratio
        ``c_r'``, the aged rubber-joint stiffness over the new one (Eq. 4.37).

    Returns
    -------
    DriveTrainParameters
        The validated parameters at that state.

    Raises
    ------
    ParameterError
        An unknown name (the known ones named), a file that is not YAML, an unknown or missing key, a wrong
        ``schema_version``, inertias out of order, or a value the dataclasses refuse; the message names the
        file and the field.
    """
    if not is_path(name_or_path):
        builtin_path(str(name_or_path))  # an unknown name fails here, naming the known ones
    path, raw = read_named_yaml(name_or_path, DRIVETRAIN_DIR, "drive-train parameter file")
    where = str(path)
    data = _check_keys(where, raw, _TOP_KEYS)
    try:
        if data.get("schema_version") != SCHEMA_VERSION:
            raise ParameterError(
                f"{where}: schema_version must be {SCHEMA_VERSION}, got {data.get('schema_version')!r}"
            )
        inertias = data["inertias"]
        if not isinstance(inertias, list):
            raise ParameterError(f"{where}: inertias must be a list")
        for i, item in enumerate(inertias, start=1):
            _check_keys(f"{where}: inertias[{i}]", item, _INERTIA_KEYS)
            if item["number"] != i:
                raise ParameterError(f"{where}: inertias[{i}].number is {item['number']!r}, expected {i}")
        shafts = []
        for k, item in enumerate(data["shafts"], start=1):
            _check_keys(f"{where}: shafts[{k}]", item, _SHAFT_KEYS)
            a_str, b_str = str(item["name"]).split("-")
            shafts.append(
                Shaft(
                    a=int(a_str),
                    b=int(b_str),
                    stiffness_nm_per_rad=float(item["c_nm_per_rad"]),
                    damping_nms_per_rad=float(item.get("d_nms_per_rad", 0.0)),
                    ratio=float(item.get("ratio", 1.0)),
                    backlash_rad=float(item.get("backlash_rad", 0.0)),
                    rubber=bool(item.get("rubber", False)),
                )
            )
        return DriveTrainParameters(
            name=str(data["name"]),
            inertias_kgm2=tuple(float(item["j_kgm2"]) for item in inertias),
            inertia_names=tuple(str(item["name"]) for item in inertias),
            shafts=tuple(shafts),
            motor=int(data.get("motor", 1)),
            direct_wheel=int(data["direct_wheel"]),
            indirect_wheel=int(data["indirect_wheel"]),
            brakes=tuple(int(b) for b in data.get("brakes", [])),
            wheel_radius_new_m=float(data["wheel_radius_new_m"]),
            wheel_disc_inertia_fraction=float(data.get("wheel_disc_inertia_fraction", 1.0)),
            hollow_shaft=str(data.get("hollow_shaft", "4-5")),
            wheelset_shaft=str(data.get("wheelset_shaft", "6-7")),
            wheel_radius_ratio=float(wheel_radius_ratio),
            rubber_stiffness_ratio=float(rubber_stiffness_ratio),
            description=str(data.get("description", "")),
        )
    except KeyError as exc:
        raise ParameterError(f"{where}: missing key {exc.args[0]!r}") from exc
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise ParameterError(f"{where}: {exc}") from exc
        raise ParameterError(f"{where}: bad value: {exc}") from exc


def dump_drivetrain(params: DriveTrainParameters, description: str, derivation: str, reference: dict[str, Any]) -> str:
    """YAML text of ``params`` (new condition) with its derivation and reference values."""
    data: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "name": params.name,
        "description": description,
        "derivation": derivation,
        "motor": params.motor,
        "direct_wheel": params.direct_wheel,
        "indirect_wheel": params.indirect_wheel,
        "brakes": list(params.brakes),
        "wheel_radius_new_m": params.wheel_radius_new_m,
        "wheel_disc_inertia_fraction": round(params.wheel_disc_inertia_fraction, 6),
        "hollow_shaft": params.hollow_shaft,
        "wheelset_shaft": params.wheelset_shaft,
        "inertias": [
            {"number": i, "name": nm, "j_kgm2": float(f"{j:.6g}")}
            for i, (nm, j) in enumerate(zip(params.inertia_names, params.inertias_kgm2, strict=True), 1)
        ],
        "shafts": [
            {
                "name": s.name,
                "c_nm_per_rad": float(f"{s.stiffness_nm_per_rad:.6g}"),
                "d_nms_per_rad": float(f"{s.damping_nms_per_rad:.4g}"),
                "ratio": s.ratio,
                "backlash_rad": s.backlash_rad,
                "rubber": s.rubber,
            }
            for s in params.shafts
        ],
        "reference": reference,
    }
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=100)
