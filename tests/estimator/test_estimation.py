"""Parameter estimation (Sec. 4.4, Eq. 4.41-4.56) against the full plant models over wear and ageing."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from traction_contract.errors import IdentificationError, ParameterError
from traction_estimator.estimation import (
    DesignStage,
    estimate_arrays,
    estimation_shapes,
    held_wheelset_frequency_rad_s,
    load_design_stage,
)
from traction_estimator.estimation_fit import (
    PHI33_GRID,
    compute_design_stage,
    estimation_errors,
    information_bound,
    phi33_criterion,
    worst_information_bound,
)
from traction_estimator.reduced_model import full_model_reference, modal_algorithm
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain

WEAR = np.linspace(0.898, 1.0, 13)  # wheel wear 0-100 % (Eq. 4.37)
AGEING = np.linspace(1.0, 2.25, 7)  # rubber ageing (Eq. 4.36)
BAND = 0.005  # +-0.5 % identification error on omega2 and omega3 (Fig. 4.15)


def test_vectorised_algorithm_equals_modal_algorithm_and_keeps_the_frequencies() -> None:
    """Eq. 4.44-4.53 (Cramer's rule) equal the generic eigenvector solution; the model has omega2, omega3."""
    w2, w3, ws, phi33, js = 150.0, 420.0, 105.0, 0.7, 300.0
    j1, c1, j2, c2, j3 = (
        float(a[0]) for a in estimate_arrays(np.array([w2]), np.array([w3]), np.array([ws]), phi33, js)
    )
    ref = modal_algorithm(w2, w3, estimation_shapes(w2, w3, ws, phi33), j1_kgm2=js)
    np.testing.assert_allclose(
        [j1, c1, j2, c2, j3],
        [ref.j1_kgm2, ref.c1_nm_per_rad, ref.j2_kgm2, ref.c2_nm_per_rad, ref.j3_kgm2],
        rtol=1e-12,
    )
    np.testing.assert_allclose(ref.natural_frequencies_rad_s(), [w2, w3], rtol=1e-10)
    assert math.sqrt(c1 / j1) == pytest.approx(ws, rel=1e-12)  # Eq. 4.43


@pytest.mark.parametrize("name", ["branched", "unbranched_rubber", "unbranched_curved_tooth"])
def test_stored_design_stage_is_current(name: str) -> None:
    """data/design/<name>.yaml equals a fresh design stage of the drive-train file (tools/design_stage.py)."""
    stored = load_design_stage(name)
    fresh = compute_design_stage(load_drivetrain(name))
    assert stored.phi33 == pytest.approx(fresh.phi33, rel=1e-9)
    assert stored.calibration == fresh.calibration
    # J_s is an optimum (the decoupling fit) and the coefficients are fits through it: another machine's
    # floating-point kernels move them (unbranched_rubber J_s 529.7273 against the stored 529.7256 kg*m^2,
    # 3.1e-6; a c_r' coefficient by 4.4e-5), so they are held to 1e-4; what they give is held tighter below
    np.testing.assert_allclose(stored.js_kgm2, fresh.js_kgm2, rtol=1e-5)
    np.testing.assert_allclose(stored.omega_s_coefficients, fresh.omega_s_coefficients, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(stored.cr_coefficients, fresh.cr_coefficients, rtol=1e-4, atol=1e-6)
    ref = full_model_reference(DriveTrain(load_drivetrain(name)))
    a, b = stored.estimate(ref.omega2_rad_s, ref.omega3_rad_s), fresh.estimate(ref.omega2_rad_s, ref.omega3_rad_s)
    assert (a.cr_ratio, a.rw_ratio) == pytest.approx((b.cr_ratio, b.rw_ratio), rel=1e-5)
    np.testing.assert_allclose(
        stored.virtual_sensor_coefficients, fresh.virtual_sensor_coefficients, rtol=1e-5, atol=1e-7
    )


@pytest.mark.parametrize("name", ["branched", "unbranched_rubber"])
def test_phi33_at_the_grid_edge_is_where_the_criterion_is_flat(name: str) -> None:
    """Both rubber-jointed drives choose phi33 = 1.5, the upper edge of PHI33_GRID. The
    criterion (worst J_t error with the +-0.5 % band) falls monotonically along and beyond the grid towards a
    limit as phi33 -> inf, and 1.5 is within 0.01 percentage points of it: a wider grid buys nothing. The
    chosen value is the criterion's minimum over the grid, and the criterion is the J_t error the stage makes.
    """
    beyond = [1.9, 3.0, 10.0, 1000.0]  # 1000: 1 / phi33 -> 0, Eq. 4.46 / 4.52 at their limit
    crit = phi33_criterion(load_drivetrain(name), [*PHI33_GRID, *beyond])
    stage = load_design_stage(name)
    assert stage.phi33 == pytest.approx(PHI33_GRID[-1])
    assert all(b < a for a, b in itertools.pairwise(crit))  # monotone: the edge is not an interior optimum
    assert 0.0 < crit[len(PHI33_GRID) - 1] - crit[-1] < 1e-4  # 1.5 is within 0.01 pp of the limit
    errors = estimation_errors(stage, load_drivetrain(name), np.linspace(0.898, 1.0, 13), AGEING, BAND)
    assert abs(errors["jt"]) == pytest.approx(crit[len(PHI33_GRID) - 1], rel=1e-6)


@pytest.mark.parametrize(
    ("name", "ageing"),
    [("unbranched_curved_tooth", np.array([1.0])), ("branched", AGEING), ("unbranched_rubber", AGEING)],
)
def test_estimation_at_exact_frequencies_is_in_the_per_mil_range(
    name: str, ageing: np.ndarray, capsys: pytest.CaptureFixture[str]
) -> None:
    """Whole wear (and ageing) range, off the design grid: J_t and r_w' <= 0.2 %, c_r' <= 0.5 %."""
    params = load_drivetrain(name)
    err = estimation_errors(load_design_stage(name), params, WEAR, ageing, 0.0)
    with capsys.disabled():
        print(f"\n{name} exact: J_t {err['jt']:+.4%}, r_w' {err['rw']:+.4%}, c_r' {err['cr']:+.4%}")
    assert abs(err["jt"]) <= 0.002
    assert abs(err["rw"]) <= 0.002
    assert abs(err["cr"]) <= 0.005


@pytest.mark.parametrize(
    ("name", "ageing"),
    [("unbranched_curved_tooth", np.array([1.0])), ("branched", AGEING), ("unbranched_rubber", AGEING)],
)
def test_estimation_with_the_error_band_against_the_information_bound(
    name: str, ageing: np.ndarray, capsys: pytest.CaptureFixture[str]
) -> None:
    """+-0.5 % on both frequencies (Fig. 4.15): J_t, r_w' and c_r' within 1.2x what any estimator can do.

    The worst case over the wear (and ageing) range against the information bound over the
    same range (``worst_information_bound``: at each state no estimator beats that state's bound). Measured:
    branched 1.01 / 1.07 / 1.04, rubber 1.01 / 1.07 / 1.04, curved-tooth 1.00 / 1.01 (it reads omega3 alone,
    on the wear curve: 1.24 / 1.40 with both frequencies).
    """
    params = load_drivetrain(name)
    err = estimation_errors(load_design_stage(name), params, WEAR, ageing, BAND)
    bound = worst_information_bound(params, WEAR, ageing, BAND)
    with capsys.disabled():
        print(
            f"\n{name} band: J_t {err['jt']:+.3%} (bound {bound['jt']:.3%}), r_w' {err['rw']:+.3%} "
            f"(bound {bound['rw']:.3%}), c_r' {err['cr']:+.3%} (bound {bound['cr']:.3%})"
        )
    for key in ("jt", "rw", "cr"):
        assert abs(err[key]) <= 1.2 * bound[key] + 1e-9, key
        assert abs(err[key]) >= 0.95 * bound[key], key  # the bound holds: nothing beats it (first order)
    assert abs(err["rw"]) <= 0.005


def test_information_bound_by_finite_differences_of_a_perturbed_estimate() -> None:
    """The bound is the linear error propagation: check it against brute force on the curved-tooth drive."""
    params = load_drivetrain("unbranched_curved_tooth")
    bound = information_bound(params, BAND)
    # an ideal estimator inverting omega3 alone: perturb omega3 by +0.5 % and solve for J_w on the full model
    ref = full_model_reference(DriveTrain(params))
    target = ref.omega3_rad_s * (1 + BAND)
    lo, hi = 0.85, 1.0
    for _ in range(60):  # bisection on r_w' so that omega3(r_w') = target
        mid = 0.5 * (lo + hi)
        w3 = full_model_reference(DriveTrain(params.with_wear(mid, 1.0))).omega3_rad_s
        lo, hi = (mid, hi) if w3 > target else (lo, mid)  # omega3 falls as the wheels grow
    rw = 0.5 * (lo + hi)
    jt = full_model_reference(DriveTrain(params.with_wear(rw, 1.0))).total_inertia_kgm2
    assert abs(jt / ref.total_inertia_kgm2 - 1.0) == pytest.approx(bound["jt"], rel=0.05)
    assert abs(math.log(rw)) == pytest.approx(bound["rw"], rel=0.05)  # the wheel law's hub part included
    assert bound["jt"] > 0.0035  # J_t within 0.35 % is out of reach with +-0.5 % frequency errors


def test_fitted_decoupling_values_beat_the_literal_ones() -> None:
    """Why J_s and omega_s are fitted (module docstring): the literal values leave twice the band error on J_t."""
    from traction_estimator.estimation_fit import wear_sweep

    params = load_drivetrain("unbranched_curved_tooth")
    dt = DriveTrain(params)
    rel = dt.rigid_mode / dt.rigid_mode[params.indirect_wheel - 1]
    wheels = [params.direct_wheel - 1, params.indirect_wheel - 1]
    js = float(np.sum(np.delete(dt.j_kgm2 * rel**2, wheels)))
    ws = held_wheelset_frequency_rad_s(dt)  # constant: no rubber joints
    sweep = wear_sweep(params, WEAR[::2], [1.0])
    best = math.inf
    for phi33 in np.linspace(0.6, 1.2, 121):
        worst = 0.0
        for e2 in (-BAND, 0.0, BAND):
            for e3 in (-BAND, 0.0, BAND):
                w2, w3 = sweep.omega2_rad_s * (1 + e2), sweep.omega3_rad_s * (1 + e3)
                j1, _c1, j2, _c2, j3 = estimate_arrays(w2, w3, np.full(w2.size, ws), float(phi33), js)
                worst = max(worst, float(np.max(np.abs((j1 + j2 + j3) / sweep.total_inertia_kgm2 - 1.0))))
        best = min(best, worst)
    fitted = estimation_errors(load_design_stage("unbranched_curved_tooth"), params, WEAR[::2], [1.0], BAND)
    assert best > 0.009
    assert abs(fitted["jt"]) < 0.6 * best


def test_fully_worn_and_aged_branched_drive() -> None:
    """Eq. 4.36-4.37 (c_r' = 2.25, r_w' = 0.898): the estimate from the full model's 30.9 / 81.6 Hz."""
    params = load_drivetrain("branched", 0.898, 2.25)
    ref = full_model_reference(DriveTrain(params))
    est = load_design_stage("branched").estimate(ref.omega2_rad_s, ref.omega3_rad_s)
    assert est.rw_ratio == pytest.approx(0.898, rel=0.002)
    assert est.cr_ratio == pytest.approx(2.25, rel=0.005)
    assert est.total_inertia_kgm2 == pytest.approx(ref.total_inertia_kgm2, rel=0.002)
    m = est.model
    assert m.j1_kgm2 > m.j2_kgm2 > m.j3_kgm2


def test_bad_inputs_name_the_field(tmp_path: Path) -> None:
    stage = load_design_stage("branched")
    with pytest.raises(ParameterError, match="omega2_rad_s"):
        stage.estimate(float("nan"), 400.0)
    with pytest.raises(ParameterError, match="below omega3"):
        stage.estimate(400.0, 150.0)
    with pytest.raises(IdentificationError):
        stage.estimate(5.0, 6.0)
    bad = tmp_path / "design.yaml"
    bad.write_text(stage.to_yaml().replace("phi33:", "phi_33:"), encoding="utf-8")
    with pytest.raises(ParameterError, match="phi_33"):
        load_design_stage(bad)
    bad.write_text(stage.to_yaml().replace(f"js_kgm2: {stage.js_kgm2}", "js_kgm2: -1.0"), encoding="utf-8")
    with pytest.raises(ParameterError, match="js_kgm2"):
        load_design_stage(bad)
    bad.write_text("schema_version: 1\nname: [\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="YAML"):
        load_design_stage(bad)
    with pytest.raises(ParameterError, match="no file"):
        load_design_stage("no_such_drive")
    # a round trip through YAML is lossless
    again = tmp_path / "ok.yaml"
    again.write_text(stage.to_yaml(), encoding="utf-8")
    assert load_design_stage(again) == stage
    assert isinstance(stage, DesignStage)


def test_the_wear_estimate_sigma_matches_a_monte_carlo_of_the_frequency_errors() -> None:
    """``DesignStage.estimate_sigma`` (first-order, central differences) against the scatter of
    ``estimate`` over 4000 draws of independent normal errors on omega2 and omega3."""
    stage = load_design_stage("branched")
    w2, w3, s2, s3 = stage.omega2_new_rad_s * 0.97, stage.omega3_new_rad_s * 1.01, 0.8, 1.5
    sig = stage.estimate_sigma(w2, w3, s2, s3)
    rng = np.random.default_rng(1)
    draws = [stage.estimate(w2 + s2 * a, w3 + s3 * b).as_dict() for a, b in rng.standard_normal((4000, 2))]
    for key in ("jt_ratio", "cr_ratio", "rw_ratio"):
        mc = float(np.std([d[key] for d in draws]))
        assert sig[f"{key}_sigma"] == pytest.approx(mc, rel=0.08), key
    assert all(math.isnan(v) for v in stage.estimate_sigma(w2, w3, math.nan, s3).values())


def test_the_literal_law_misses_wear_and_ageing_where_the_calibrated_one_holds() -> None:
    """Eq. 4.55-4.56 as written (``EstimationLaw.LITERAL``) beside the calibration.

    On the worn-and-aged branched drive (r_w' 0.898, c_r' 2.25) the literal law reads c_r' = c1 / c1,new = 1.14
    and r_w' = ((J2 + J3) / (J2 + J3)_new)^(1/4) = 0.845, the calibrated one 2.251 and 0.898: the reduced
    model's J2 + J3 (262 kg*m^2 new) is not the physical wheelset (370), and its c1 is not the rubber joint.
    """
    from traction_estimator.estimation import EstimationLaw

    params = load_drivetrain("branched")
    stage = load_design_stage("branched")
    ref = full_model_reference(DriveTrain(params.with_wear(0.898, 2.25)))
    w2, w3 = ref.omega2_rad_s, ref.omega3_rad_s
    cal = stage.estimate(w2, w3)
    lit = stage.estimate(w2, w3, EstimationLaw.LITERAL)
    m, new = stage.model(w2, w3), stage.model(stage.omega2_new_rad_s, stage.omega3_new_rad_s)
    assert lit.cr_ratio == pytest.approx(m.c1_nm_per_rad / new.c1_nm_per_rad, rel=1e-12)  # Eq. 4.55 literally
    assert lit.rw_ratio == pytest.approx(((m.j2_kgm2 + m.j3_kgm2) / (new.j2_kgm2 + new.j3_kgm2)) ** 0.25, rel=1e-12)
    assert lit.total_inertia_kgm2 == cal.total_inertia_kgm2  # Eq. 4.54 is the same either way
    assert cal.cr_ratio == pytest.approx(2.25, rel=0.005) and cal.rw_ratio == pytest.approx(0.898, rel=0.001)
    assert lit.cr_ratio == pytest.approx(1.14, abs=0.01) and lit.rw_ratio == pytest.approx(0.845, abs=0.002)
    assert new.j2_kgm2 + new.j3_kgm2 == pytest.approx(262.1, abs=0.1)
    assert stage.wheelset_inertia_new_kgm2 == pytest.approx(369.85)


def test_the_literal_decoupling_values_estimate_the_indirect_driven_wheel() -> None:
    """The seed's "J7 = 110.7 kg*m^2 is estimated in the worst case as 110.2" (Sec. 4.4.4).

    With the literal decoupling values (J_s the sum of the non-wheel inertias, omega_s the held-wheelset
    frequency) and phi33 = 0.8, the estimation model's J3 is the curved-tooth drive's indirect-driven wheel
    (110.7 kg*m^2 new) within 0.6 kg*m^2 over the whole wheel wear; the calibrated design stage, fitted for
    J_t, gives J3 = 126.2 kg*m^2 (J2 + J3 is the wheelset, the split is not the wheels').
    """
    params = load_drivetrain("unbranched_curved_tooth")
    dt = DriveTrain(params)
    rel = dt.rigid_mode / dt.rigid_mode[params.indirect_wheel - 1]
    wheels = [params.direct_wheel - 1, params.indirect_wheel - 1]
    js = float(np.sum(np.delete(dt.j_kgm2 * rel**2, wheels)))
    ws = held_wheelset_frequency_rad_s(dt)
    assert dt.j_kgm2[params.indirect_wheel - 1] == pytest.approx(110.7)  # the seed's J7
    j7, j3 = [], []
    for rw in WEAR:
        worn = DriveTrain(params.with_wear(float(rw), 1.0))
        ref = full_model_reference(worn)
        r = worn.rigid_mode / worn.rigid_mode[params.indirect_wheel - 1]
        j7.append(float(worn.j_kgm2[params.indirect_wheel - 1] * r[params.indirect_wheel - 1] ** 2))
        out = estimate_arrays(np.array([ref.omega2_rad_s]), np.array([ref.omega3_rad_s]), np.array([ws]), 0.8, js)
        j3.append(float(out[4][0]))
    worst = max(abs(a - b) for a, b in zip(j3, j7, strict=True))
    print(f"\nJ3 literal at phi33 0.8: new {j3[-1]:.1f} (J7 {j7[-1]:.1f}), worst |J3 - J7| {worst:.2f} kg*m^2")
    assert worst < 0.6
    stage = load_design_stage("unbranched_curved_tooth")
    new = stage.model(stage.omega2_new_rad_s, stage.omega3_new_rad_s)
    # the calibrated stage (omega3 on the wear curve) keeps the wheelset's inertia in J2 + J3
    # (249.5 against 248.7 kg*m^2) but splits it 123 / 126 against the wheels' 138 / 111
    assert new.j2_kgm2 + new.j3_kgm2 == pytest.approx(stage.wheelset_inertia_new_kgm2, rel=0.01)
    assert new.j3_kgm2 == pytest.approx(126.2, abs=0.1)


def test_the_readme_table_of_the_two_laws_is_what_the_tool_prints(capsys: pytest.CaptureFixture[str]) -> None:
    """The estimator README's calibrated-vs-literal table is ``tools/estimation_laws.py``'s output, line for line."""
    from tests._support.tools import ROOT, load_tool

    assert load_tool("estimation_laws").main() == 0
    printed = capsys.readouterr().out.strip().splitlines()
    readme = [line.strip() for line in (ROOT / "src/traction_estimator/README.md").read_text().splitlines()]
    start = readme.index(printed[0])
    assert readme[start : start + len(printed)] == printed


def test_a_malformed_design_stage_file_names_the_file_and_the_field(tmp_path: Path) -> None:
    """The design stage's YAML is read field by field (``params_io.dataclass_from_mapping``): an unknown or a
    missing field, or a bad value, is refused naming the file and the field; the optional fields may go."""
    import yaml

    from traction_estimator.estimation import DESIGN_DIR

    good = yaml.safe_load((DESIGN_DIR / "branched.yaml").read_text())
    path = tmp_path / "stage.yaml"
    for edit, message in (
        (lambda d: d.update(extra=1), "unknown field(s) extra"),
        (lambda d: d.pop("js_kgm2"), "missing field(s) js_kgm2"),
        (lambda d: d.update(schema_version=9), "schema_version must be 1, got 9"),
    ):
        data = dict(good)
        edit(data)
        path.write_text(yaml.safe_dump(data))
        with pytest.raises(ParameterError) as exc:
            load_design_stage(path)
        assert str(path) in str(exc.value) and message in str(exc.value), str(exc.value)
    data = dict(good)
    data.pop("wear_curve_coefficients", None)
    path.write_text(yaml.safe_dump(data))
    assert load_design_stage(path).js_kgm2 == good["js_kgm2"]
