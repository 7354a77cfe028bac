"""Tuning of the modal state controller against the linearised full plant (design stage).

The seed designs the modal state controller "to damp slip-stick vibrations
originating from an adhesion force gradient of up to -0.1 s/m" and bounds
the closed-loop dynamics by the speed-sensor noise (Sec. 6.2.3, 6.3.3). Here
that trade-off is solved numerically: the pole parameters of
:class:`ModalStatePoles` and :class:`ObserverPoles` are chosen to make the
linearised damping limit (:func:`linear_analysis.damping_limit`) as negative as
possible, subject to

* a closed loop at ``dmu/dDv = 0`` on the *full* plant (all modes,
  actuator, encoder; the reduced model alone would hide spill-over into the
  higher modes) whose every pole decays at 2 1/s or faster (a margin), and
* an encoder-noise torque RMS (:func:`linear_analysis.noise_torque_rms`) at
  or below ``noise_limit_nm`` (5 % of the torque limit in the issue).

Method: a seeded random search over log-spaced ranges, then Nelder-Mead from
the best few points (``scipy.optimize.minimize``). The result is stored per
drive-train in ``data/modal_state/<name>.yaml`` by ``tools/tune_controllers.py``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_controller.modal_state import ModalStateDesign, ModalStatePoles
from traction_estimator import reduced_model as _reduced_model_module
from traction_estimator.observers import ObserverPoles
from traction_estimator.reduced_model import (
    ReductionMethod,
    ThreeInertiaModel,
    full_model_reference,
    modal_approximation,
)
from traction_plant import drivetrain as _drivetrain_module
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters
from traction_plant.params_io import read_named_yaml

FloatArray = NDArray[np.float64]
TUNING_DIR = Path(__file__).resolve().parent / "data" / "modal_state"
#: Every closed-loop pole at dmu/dDv = 0 must decay at >= 2 1/s (|z| <= exp(-2 T)): a margin for what
#: the linearisation leaves out (quantisation, saturation, the curvature of the adhesion characteristic).
MARGIN_RADIUS = math.exp(-2.0 * 1e-3)


@dataclass(frozen=True)
class ModalStateTuning:
    """Tuned pole parameters of one drive-train and the figures they reach."""

    drivetrain: str
    decay2_1_s: float
    decay3_1_s: float
    frequency_scale2: float
    frequency_scale3: float
    rigid_pole_rad_s: float
    observer_zeta: float
    observer_frequency_scale: float
    observer_rigid_pole_rad_s: float
    tau_s: float
    linear_limit_s_per_m: float
    noise_torque_rms_nm: float
    noise_limit_nm: float

    def design(self, model: ThreeInertiaModel, dt_s: float = 1e-3) -> ModalStateDesign:
        """The controller design for ``model`` with these poles."""
        return ModalStateDesign(
            model,
            ModalStatePoles(
                decay_1_s=self.decay2_1_s,
                decay3_1_s=self.decay3_1_s,
                frequency_scale=self.frequency_scale2,
                frequency_scale3=self.frequency_scale3,
                rigid_pole_rad_s=self.rigid_pole_rad_s,
                integral_pole_rad_s=self.rigid_pole_rad_s / 3.0,
            ),
            ObserverPoles(
                zeta=self.observer_zeta,
                frequency_scale=self.observer_frequency_scale,
                rigid_pole_rad_s=self.observer_rigid_pole_rad_s,
                disturbance_pole_rad_s=0.6 * self.observer_rigid_pole_rad_s,
            ),
            tau_s=self.tau_s,
            dt_s=dt_s,
        )

    def to_yaml(self) -> str:
        """YAML document of the tuning."""
        return yaml.safe_dump({"schema_version": 1, **asdict(self)}, sort_keys=False)


def read_design_file(name_or_path: str | Path, directory: Path, what: str) -> tuple[Path, dict[str, Any]]:
    """A design-stage YAML file (``schema_version: 1``) by drive-train name in ``directory`` or by path.

    Shared by the modal state, virtual-filter and virtual-absorber tunings; errors name ``what``, the file
    and the reason. Returns the path and the mapping without ``schema_version``.
    """
    path, data = read_named_yaml(name_or_path, directory, what)
    if not isinstance(data, dict) or data.pop("schema_version", None) != 1:
        raise ParameterError(f"{path}: a {what} must be a mapping with schema_version: 1")
    return path, data


def load_tuning(name_or_path: str | Path) -> ModalStateTuning:
    """Stored tuning by drive-train name or YAML path; errors name the file and field."""
    path, data = read_design_file(name_or_path, TUNING_DIR, "modal state tuning")
    fields = set(ModalStateTuning.__dataclass_fields__)
    if set(data) != fields:
        raise ParameterError(
            f"{path}: fields differ: unknown {sorted(set(data) - fields)}, missing {sorted(fields - set(data))}"
        )
    for key, val in data.items():
        if key != "drivetrain" and not (isinstance(val, (int, float)) and math.isfinite(val)):
            raise ParameterError(f"{path}: {key} must be a finite number, got {val!r}")
    return ModalStateTuning(**data)


#: Directory of the design-model cache (:func:`design_model_for`); ``off`` disables it. Default
#: ``$XDG_CACHE_HOME/traction`` (``~/.cache/traction``).
CACHE_ENV = "TRACTION_CACHE_DIR"


def _cache_dir() -> Path | None:
    value = os.environ.get(CACHE_ENV, "")
    if value == "off":
        return None
    if value:
        return Path(value)
    return Path(os.environ.get("XDG_CACHE_HOME", "") or Path.home() / ".cache") / "traction"


def design_model_key(params: DriveTrainParameters) -> str:
    """Cache key of :func:`design_model_for`: the drive-train parameters and the code that reduces them.

    ``repr`` of the frozen parameter dataclass lists every field (floats exactly);
    the sources of the modal analysis and of the modal approximation are hashed
    with it, so an edited algorithm never reads a stale model.
    """
    return hashlib.sha256(repr(params).encode() + _reduction_code_digest()).hexdigest()


@functools.lru_cache(maxsize=1)
def _reduction_code_digest() -> bytes:
    """SHA-256 of the modal analysis's and the modal approximation's sources, read once per process."""
    digest = hashlib.sha256()
    for module in (_reduced_model_module, _drivetrain_module):
        digest.update(Path(str(module.__file__)).read_bytes())
    return digest.digest()


def design_model_for(params: DriveTrainParameters) -> ThreeInertiaModel:
    """The reduced model the controller is designed on: the modal approximation (Sec. 4.3).

    The approximation (a search over the mode-shape component phi33, about
    1.1 s) is the bulk of a node's start-up, so its result is cached on disk by
    :func:`design_model_key` (``$TRACTION_CACHE_DIR``, ``off`` to disable). The
    cached model is bit-identical (floats stored by ``repr``); an unreadable or
    foreign cache file is ignored and rewritten, an unwritable cache directory
    only costs the time.
    """
    directory = _cache_dir()
    key = design_model_key(params)
    path = None if directory is None else directory / f"design-model-{key[:32]}.json"
    if path is not None and path.is_file():
        try:
            data = json.loads(path.read_text())
            if data.get("key") == key:
                fields = data["model"]
                fields["method"] = ReductionMethod[fields["method"]]
                return ThreeInertiaModel(**fields)
        except (OSError, ValueError, KeyError, TypeError, ParameterError):
            pass  # recomputed and rewritten below
    model = modal_approximation(full_model_reference(DriveTrain(params))).model
    if path is not None:
        fields = {**asdict(model), "method": model.method.name}
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"key": key, "drivetrain": params.name, "model": fields}))
            os.replace(tmp, path)
        except OSError:
            pass
    return model


def as_dict(t: ModalStateTuning) -> dict[str, Any]:
    """Plain dict (JSON)."""
    return asdict(t)
