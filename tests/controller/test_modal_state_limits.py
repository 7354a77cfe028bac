"""Modal state control on the full plant: the stored tunings, the damping limits two ways, the noise budget."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Callable

import pytest

from tests._support.limit_targets import NOISE_BUDGET_NM, assert_limits_agree, damping_limit_json
from traction_contract.errors import ParameterError
from traction_controller.limits import IDEAL_SENSOR, SMALL_SIGNAL_KICK_NM, event_growth_rate_1_s
from traction_controller.linear_analysis import damping_limit, noise_torque_rms
from traction_controller.modal_state import ModalStateController, ModalStateDesign
from traction_controller.speed import PIParameters
from traction_controller.tuning import design_model_for, load_tuning
from traction_plant.params_io import load_drivetrain


def _factory(design: ModalStateDesign) -> Callable[[], Callable[[float, float, float], float]]:
    """A fresh controller per run; its observer starts at the first measured speed."""
    return lambda: ModalStateController(design).step


@pytest.mark.parametrize("name", ["branched", "unbranched_curved_tooth"])
def test_stored_tuning_reaches_its_recorded_figures(name: str) -> None:
    params = load_drivetrain(name)
    tuning = load_tuning(name)
    lc = ModalStateController(tuning.design(design_model_for(params))).linear()
    assert damping_limit(params, lc, tolerance_s_m=2e-4) == pytest.approx(tuning.linear_limit_s_per_m, abs=5e-4)
    assert noise_torque_rms(params, lc) == pytest.approx(tuning.noise_torque_rms_nm, rel=1e-5)  # solver rounding
    assert tuning.noise_torque_rms_nm <= NOISE_BUDGET_NM


@pytest.mark.slow
@pytest.mark.parametrize("name", ["unbranched_curved_tooth", "branched"])
def test_modal_state_damping_limit_two_ways(name: str) -> None:
    """Tab. 6.5 / Tab. 8.1: modal state control damps the drive to <= -0.10 s/m within the noise budget."""
    assert_limits_agree(damping_limit_json(name, "modal_state"), -0.10)


def test_a_large_event_clips_the_torque_and_grows_where_a_small_one_decays() -> None:
    """Why the encoder/large-event limit falls short of the small-signal one (limits.py), on the stiff drive.

    Ideal encoder at -0.144 s/m (beyond the large-event limit, inside the linear one): a 500 N*m kick decays,
    a 4 kN*m kick drives T* into the 10 kN*m torque limit and the clipped event keeps growing.
    """
    params = load_drivetrain("unbranched_curved_tooth")
    design = load_tuning(params.name).design(design_model_for(params))
    torques: list[float] = []

    def recording() -> Callable[[float, float, float], float]:
        step = ModalStateController(design).step

        def run(w_ref: float, w: float, te: float) -> float:
            torques.append(step(w_ref, w, te))
            return torques[-1]

        return run

    small = event_growth_rate_1_s(params, -0.144, recording, sensor=IDEAL_SENSOR, kick_nm=SMALL_SIGNAL_KICK_NM)
    small_peak = max(torques[2000:])
    torques.clear()
    large = event_growth_rate_1_s(params, -0.144, recording, sensor=IDEAL_SENSOR, kick_nm=4000.0)
    large_peak = max(torques[2000:])
    print(f"\n-0.144 s/m: small event {small:+.2f} 1/s (T* <= {small_peak:.0f}), large {large:+.2f} ({large_peak:.0f})")
    assert small < -0.5 and large > 0.0
    limit = PIParameters().torque_limit_nm
    assert small_peak < 0.95 * limit and large_peak == pytest.approx(limit)


def test_an_event_is_started_only_where_the_drive_holds_the_operating_point() -> None:
    """A loop that never reaches the demanded slip counts as unstable there: no growth rate off the curve.

    The branched drive's modal state design: at -0.12 s/m the slip settles and the started event decays
    about as fast as the linearised wheelset mode (-0.97 1/s); at -0.14 s/m its slow slip mode (8 rad/s,
    linearised unstable from -0.14) keeps the slip swinging between 0.1 and 1.4 m/s for good.
    """
    params = load_drivetrain("branched")
    design = load_tuning(params.name).design(design_model_for(params))
    rate = event_growth_rate_1_s(params, -0.12, _factory(design), sensor=IDEAL_SENSOR, kick_nm=SMALL_SIGNAL_KICK_NM)
    assert -1.5 < rate < -0.6
    assert (
        event_growth_rate_1_s(params, -0.14, _factory(design), sensor=IDEAL_SENSOR, kick_nm=SMALL_SIGNAL_KICK_NM)
        == math.inf
    )
    # no torque at all: the slip never leaves 0, the event is never started
    assert event_growth_rate_1_s(params, -0.05, lambda: lambda w_ref, w, te: 0.0, settle_max_s=3.0) == math.inf


def test_damping_limit_command() -> None:
    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "traction_bringup.cli", "damping-limit", *args],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )

    res = run("--drivetrain", "unbranched_curved_tooth", "--scheme", "modal_state", "--no-nonlinear", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["linear_limit_s_per_m"] <= -0.10 and out["noise_torque_rms_nm"] <= NOISE_BUDGET_NM
    assert out["nonlinear_limit_s_per_m"] is None and out["nonlinear_limit_with_encoder_s_per_m"] is None
    res = run("--drivetrain", "unbranched_curved_tooth", "--scheme", "standard", "--no-nonlinear", "--json")
    out = json.loads(res.stdout)
    assert out["stable_at_zero_gradient"] is True
    assert out["linear_limit_s_per_m"] == pytest.approx(-0.04, abs=0.002)  # the calibration of the stiff drive
    res = run("--scheme", "telepathy")
    assert res.returncode == 2 and "invalid choice: 'telepathy'" in res.stderr
    with pytest.raises(ParameterError, match="no file"):
        load_tuning("axle_hung")
