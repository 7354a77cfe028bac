"""The identification run's own bias, calibrated at the design stage and removed."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from tests._support.closed_loop import ramp_hold, run_pi
from traction_contract.errors import ParameterError
from traction_estimator.estimation import load_design_stage
from traction_estimator.identification import natural_identification
from traction_estimator.identification_calibration import (
    CALIBRATION_DIR,
    IdentificationCalibration,
    load_identification_calibration,
)
from traction_estimator.reduced_model import full_model_reference
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig

STATES = ((1.0, 1.0), (0.949, 1.625), (0.898, 2.25))


def _stored() -> dict[str, Any]:
    path = CALIBRATION_DIR / "branched.yaml"
    data = yaml.safe_load(path.read_text())
    assert isinstance(data, dict)
    return data


def test_the_stored_calibration_is_the_branched_drives_and_round_trips() -> None:
    cal = load_identification_calibration("branched")
    assert cal.name == "branched" and len(cal.points) == 4
    # the seed's lever (Fig. 4.18): K_p lowered well below the standard 2000 N*m*s/rad
    assert cal.run.kp_nms_per_rad < 2000.0 and cal.run.records >= 2
    assert cal.points[0].rubber_stiffness_ratio == 1.0 and cal.points[-1].rubber_stiffness_ratio == 2.25
    for p in cal.points:  # each bias is known far better than the scatter of one identification
        assert p.omega2_bias_standard_error < 0.002 and abs(p.omega2_bias) < 0.02 and abs(p.omega3_bias) < 0.005
    assert IdentificationCalibration.from_mapping(cal.as_mapping(), "round trip") == cal


def test_bias_interpolates_between_the_points_and_holds_at_the_ends() -> None:
    cal = load_identification_calibration("branched")
    a, b = cal.points[1], cal.points[2]
    mid = 0.5 * (a.rubber_stiffness_ratio + b.rubber_stiffness_ratio)
    assert cal.bias(mid) == pytest.approx(
        (0.5 * (a.omega2_bias + b.omega2_bias), 0.5 * (a.omega3_bias + b.omega3_bias))
    )
    assert cal.bias(0.5) == (cal.points[0].omega2_bias, cal.points[0].omega3_bias)
    assert cal.bias(9.0) == (cal.points[-1].omega2_bias, cal.points[-1].omega3_bias)


@pytest.mark.parametrize(("rw", "cr"), STATES)
def test_correct_recovers_frequencies_that_carry_the_calibrated_bias(rw: float, cr: float) -> None:
    """The fixed point: frequencies biased by the calibration at the state the design stage estimates from the
    true ones come back to the true ones (to 1e-9), and the estimate with them."""
    cal = load_identification_calibration("branched")
    stage = load_design_stage("branched")
    ref = full_model_reference(DriveTrain(load_drivetrain("branched", rw, cr)))
    b2, b3 = cal.bias(stage.estimate(ref.omega2_rad_s, ref.omega3_rad_s).cr_ratio)
    w2, w3 = cal.correct(ref.omega2_rad_s * (1 + b2), ref.omega3_rad_s * (1 + b3), stage, iterations=6)
    assert w2 == pytest.approx(ref.omega2_rad_s, rel=1e-9) and w3 == pytest.approx(ref.omega3_rad_s, rel=1e-9)


def test_a_calibration_for_another_drive_is_refused() -> None:
    cal = load_identification_calibration("branched")
    with pytest.raises(ParameterError, match="does not hold for the design stage 'unbranched_rubber'"):
        cal.correct(150.0, 420.0, load_design_stage("unbranched_rubber"))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(extra=1), "unknown field(s) extra"),
        (lambda d: d["run"].update(kp=1.0), "run: unknown field(s) kp"),
        (lambda d: d["run"].pop("tn_s"), "run: missing field(s) tn_s"),
        (
            lambda d: d["run"].update(kp_nms_per_rad=float("nan")),
            "kp_nms_per_rad must be finite and > 0, got nan",
        ),
        (lambda d: d["run"].update(adhesion_condition="IV"), "adhesion_condition must be one of I, II, III, got 'IV'"),
        (lambda d: d["run"].update(records=0), "records must be an int in [1, 64], got 0"),
        (lambda d: d["points"][1].update(omega2_bias=0.5), "points[1]: CalibrationPoint.omega2_bias must be"),
        (lambda d: d["points"].reverse(), "rubber_stiffness_ratio must increase"),
        (lambda d: d.update(points=d["points"][:1]), "needs >= 2 points, got 1"),
        (lambda d: d.update(schema_version=2), "schema_version must be 1, got 2"),
    ],
)
def test_a_malformed_calibration_file_names_the_file_and_the_field(tmp_path: Path, edit: Any, message: str) -> None:
    data = copy.deepcopy(_stored())
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ParameterError) as exc:
        load_identification_calibration(path)
    assert str(path) in str(exc.value) and message in str(exc.value), str(exc.value)


@pytest.mark.slow
def test_the_calibrated_identification_of_several_events_finds_the_worn_rubber() -> None:
    """End to end on the plant, at the fully worn and aged state (r_w' 0.898, c_r' 2.25): the calibration's
    own run (K_p lowered, curve I with a fluctuating contact), as many records as one identification averages
    (seeds 0.., apart from the calibration's), their spectra averaged and the bias removed. c_r' comes out
    within 4 % (the study's p95 is the figure: estimator README), and nearer than without the correction
    would allow for; one record under the old K_p 700 missed by 6.4 % here."""
    cal = load_identification_calibration("branched")
    run = cal.run
    rw, cr = STATES[2]
    params = load_drivetrain("branched", rw, cr)
    segs = AdhesionProfile.constant(AdhesionCondition[f"CURVE_{run.adhesion_condition}"]).segments
    profile = AdhesionProfile(
        segs, fluctuation_std=run.fluctuation_std, fluctuation_time_constant_s=run.fluctuation_time_constant_s
    )
    settle = 1000
    recs = []
    for seed in range(run.records):
        out = run_pi(
            PlantConfig(params, adhesion=profile, seed=seed),
            1.0 + run.record_s,
            ramp_hold(run.slip_m_s),
            kp=run.kp_nms_per_rad,
            tn_s=run.tn_s,
        )
        recs.append(np.asarray(out["w1_meas"][settle:]))
    stage = load_design_stage("branched")
    ident = natural_identification(recs, 1e-3)
    w2, w3 = cal.correct(ident.omega2_rad_s, ident.omega3_rad_s, stage)
    est = stage.estimate(w2, w3)
    assert est.cr_ratio == pytest.approx(cr, rel=0.04)
    assert est.rw_ratio == pytest.approx(rw, rel=0.005)
