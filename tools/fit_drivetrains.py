"""Derive the drive-train parameter files from the seed's eigenfrequencies.

The seed gives eigenfrequencies and mode shapes, not parameters. This script
fits the inertias and stiffnesses of each topology by a constrained
least-squares problem over log-parameters (scipy.optimize.least_squares):

* residuals ``log(f_i / f_i,seed)`` for the target eigenfrequencies of the free,
  undamped drive-train (Sec. 3.1.1), new and (branched) worn and aged
  (``c_r' = 2.25``, ``r_w' = 0.898``, Eq. 4.36-4.37: 30.9 and 81.6 Hz);
* a hinge penalty that makes the stiffness named in Tab. 3.1 the most
  stressed one (largest potential-energy share) in each mode;
* a hinge penalty for the inertia order of Fig. 4.3a: referred to one speed,
  motor rotor > direct-driven wheel > indirect-driven wheel;
* weak priors ``w log(p / p_prior)`` keeping every value near the
  plausibility frame of docs/design.md (class 1016/1116 locomotive:
  1150 mm wheels, gear ratio 4, rotor the largest inertia referred to the
  wheelset, J7 = 110.7 kg*m^2 for the curved-tooth drive).

Damping (Sec. 2.1.2: "a constant value related to the occurring vibration
frequency") is set per stiffness to ``d_k = 2 zeta_k c_k / omega_k`` with
``omega_k`` the mode in which shaft ``k`` is most stressed, ``zeta`` 0.0055 for
steel and 0.08 for rubber joints (``ZETA_STEEL``, ``ZETA_RUBBER``: calibrated so
that the branched drive's 2nd mode goes unstable near -0.048 s/m with the
standard PI).

Run ``python tools/fit_drivetrains.py`` to regenerate
``src/traction_plant/traction_plant/data/drivetrains/*.yaml``; it prints the
achieved frequencies and errors.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from traction_plant.drivetrain import DriveTrain, DriveTrainParameters, Shaft
from traction_plant.params_io import dump_drivetrain

OUT = Path(__file__).resolve().parent.parent / "src/traction_plant/traction_plant/data/drivetrains"
GEAR_U1 = 0.25  # motor -> wheelset: gear ratio 4 (docs/design.md)
GEAR_U2 = 1.6  # gear wheel -> brake shaft (speed-up of the separate brake shaft)
ZETA_STEEL, ZETA_RUBBER = 0.0055, 0.08
WORN = {"wheel_radius_ratio": 0.898, "rubber_stiffness_ratio": 2.25}

BRANCHED_TARGETS_HZ = [22.78, 65.31, 117.5, 138.4, 204.5, 241.3, 391.6, 1045.0, 1130.0]
BRANCHED_STRESSED = ["5-6", "6-7", "8-9", "3-4", "4-5", "1-2", "9-10", "2-3", "3-8"]  # Tab. 3.1
BRANCHED_WORN_HZ = [30.9, 81.6]
CURVED_TARGETS_HZ = [31.39, 68.22, 193.61, 560.84, 577.97, 1059.61]
CURVED_J7_KGM2 = 110.7

BRANCHED_NAMES = (
    "motor rotor",
    "pinion",
    "gear wheel",
    "hollow shaft (gear side)",
    "hollow shaft (wheel side)",
    "direct-driven wheel",
    "indirect-driven wheel",
    "brake-shaft gear",
    "brake shaft",
    "brake disc",
)
BRANCHED_SHAFTS = [  # (a, b, ratio, rubber)
    (1, 2, 1.0, False),
    (2, 3, GEAR_U1, False),
    (3, 4, 1.0, True),
    (4, 5, 1.0, False),
    (5, 6, 1.0, True),
    (6, 7, 1.0, False),
    (3, 8, GEAR_U2, False),
    (8, 9, 1.0, False),
    (9, 10, 1.0, False),
]
BRANCHED_PRIOR_J = [20.0, 0.6, 60.0, 25.0, 25.0, 160.0, 110.0, 2.0, 3.0, 12.0]
BRANCHED_PRIOR_C = [1.5e7, 4e9, 1.0e7, 2.0e7, 6.0e6, 1.1e7, 1.5e9, 2.0e6, 3.0e6]

CURVED_NAMES = (
    "motor rotor",
    "motor-side coupling",
    "pinion",
    "gear wheel",
    "hollow shaft",
    "direct-driven wheel",
    "indirect-driven wheel",
)
CURVED_SHAFTS = [
    (1, 2, 1.0, False),
    (2, 3, 1.0, False),
    (3, 4, GEAR_U1, False),
    (4, 5, 1.0, False),
    (5, 6, 1.0, False),
    (6, 7, 1.0, False),
]
CURVED_PRIOR_J = [20.0, 1.0, 0.6, 60.0, 40.0, 150.0, CURVED_J7_KGM2]
CURVED_PRIOR_C = [2e7, 2e7, 4e9, 3e7, 8e6, 1.1e7]


def build(
    name: str,
    names: tuple[str, ...],
    shafts: list[tuple[int, int, float, bool]],
    j: NDArray[np.float64],
    c: NDArray[np.float64],
    wheels: tuple[int, int],
    brakes: tuple[int, ...],
    disc_fraction: float,
    hollow: str,
    wheelset: str,
) -> DriveTrainParameters:
    return DriveTrainParameters(
        name=name,
        inertias_kgm2=tuple(float(x) for x in j),
        inertia_names=names,
        shafts=tuple(
            Shaft(a, b, float(ck), 0.0, ratio=u, rubber=rub) for (a, b, u, rub), ck in zip(shafts, c, strict=True)
        ),
        direct_wheel=wheels[0],
        indirect_wheel=wheels[1],
        brakes=brakes,
        wheel_radius_new_m=0.575,
        wheel_disc_inertia_fraction=disc_fraction,
        hollow_shaft=hollow,
        wheelset_shaft=wheelset,
    )


def with_damping(p: DriveTrainParameters, zeta_by_shaft: dict[str, float] | None = None) -> DriveTrainParameters:
    """Set ``d_k = 2 zeta c_k / omega_k`` at the mode where shaft ``k`` is most stressed."""
    modal = DriveTrain(p).modal_analysis()
    omega = 2 * np.pi * modal.frequencies_hz
    new = []
    for k, s in enumerate(p.shafts):
        mode = 1 + int(np.argmax(modal.energy_shares[k, 1:]))
        zeta = ZETA_RUBBER if s.rubber else ZETA_STEEL
        if zeta_by_shaft and s.name in zeta_by_shaft:
            zeta = zeta_by_shaft[s.name]
        new.append(replace(s, damping_nms_per_rad=2 * zeta * s.stiffness_nm_per_rad / omega[mode]))
    return replace(p, shafts=tuple(new))


ZETA_MOTOR_COUPLING = 0.05  # motor-side curved-tooth coupling (2-3) of the stiff drive
STIFF_STANDARD_LIMIT_S_M = -0.040  # the seed's standard scheme on the highly-stiff drive (Tab. 6.5, 8.1)


def calibrate_curved_tooth(p: DriveTrainParameters) -> tuple[DriveTrainParameters, float]:
    """Coupling damping of the stiff drive: 2-3 fixed, 5-6 so that the standard PI's limit is the target."""
    from traction_controller.linear_analysis import damping_limit, pi_controller

    ctrl = pi_controller(2000.0, 0.05)

    def limit(zc: float) -> float:
        q = with_damping(p, {"2-3": ZETA_MOTOR_COUPLING, "5-6": zc})
        return damping_limit(q, ctrl, tolerance_s_m=2e-5)

    lo, hi = 0.0055, 0.08  # limit(lo) above the target (less negative), limit(hi) below
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if limit(mid) > STIFF_STANDARD_LIMIT_S_M else (lo, mid)
    zc = 0.5 * (lo + hi)
    return with_damping(p, {"2-3": ZETA_MOTOR_COUPLING, "5-6": zc}), zc


def fit(
    name: str,
    names: tuple[str, ...],
    shafts: list[tuple[int, int, float, bool]],
    prior_j: list[float],
    prior_c: list[float],
    targets_hz: list[float],
    stressed: list[str] | None,
    worn_hz: list[float] | None,
    wheels: tuple[int, int],
    brakes: tuple[int, ...],
    fixed_j: dict[int, float],
    hollow: str,
    wheelset: str,
    seed: int = 0,
) -> DriveTrainParameters:
    nj, nc = len(prior_j), len(prior_c)
    p0 = np.log(np.r_[prior_j, prior_c, 0.8])
    prior = p0.copy()
    t = np.log(targets_hz)

    def unpack(p: NDArray[np.float64]) -> DriveTrainParameters:
        j = np.exp(p[:nj])
        for num, val in fixed_j.items():
            j[num - 1] = val
        frac = float(np.clip(np.exp(p[-1]), 0.05, 1.0))
        return build(name, names, shafts, j, np.exp(p[nj : nj + nc]), wheels, brakes, frac, hollow, wheelset)

    def residuals(p: NDArray[np.float64]) -> NDArray[np.float64]:
        params = unpack(p)
        modal = DriveTrain(params).modal_analysis()
        res = [20.0 * (np.log(np.maximum(modal.frequencies_hz[1:], 1e-3)) - t)]
        if stressed is not None:
            idx = [params.shaft_names.index(s) for s in stressed]
            pen = []
            for i, k in enumerate(idx, start=1):
                sh = modal.energy_shares[:, i]
                others = np.delete(sh, k)
                pen.append(max(0.0, float(others.max() - sh[k] + 0.05)))
            res.append(10.0 * np.array(pen))
        if worn_hz is not None:
            worn = DriveTrain(params.with_wear(**WORN)).modal_analysis()
            wf = np.maximum(worn.frequencies_hz[1 : 1 + len(worn_hz)], 1e-3)
            res.append(20.0 * (np.log(wf) - np.log(worn_hz)))
        # Fig. 4.3a: referred to one speed the dominant inertias order as J1 > J6 > J7
        jr = np.array(params.effective_inertias_kgm2()) * DriveTrain(params).rigid_mode ** 2
        jm, jd, ji = jr[params.motor - 1], jr[wheels[0] - 1], jr[wheels[1] - 1]
        res.append(10.0 * np.maximum(0.0, [np.log(jd / jm) + 0.1, np.log(ji / jd) + 0.1]))
        res.append(0.05 * (p - prior))
        return np.concatenate(res)

    rng = np.random.default_rng(seed)
    best = None
    for attempt in range(12):
        start = p0 + (0 if attempt == 0 else rng.normal(0, 0.3, p0.size))
        sol = least_squares(residuals, start, method="trf", x_scale=1.0, max_nfev=4000)
        if best is None or sol.cost < best.cost:
            best = sol
        err = np.max(np.abs(np.exp(residuals(sol.x)[: len(targets_hz)] / 20.0) - 1.0))
        if err < 0.002:
            break
    assert best is not None
    return with_damping(unpack(best.x))


def report(p: DriveTrainParameters, targets: list[float], stressed: list[str] | None) -> dict[str, object]:
    modal = DriveTrain(p).modal_analysis()
    f = modal.frequencies_hz[1:]
    err = (f / np.array(targets) - 1.0) * 100
    ms = modal.most_stressed()[1:]
    print(f"{p.name}:")
    for i, (fi, ti, ei) in enumerate(zip(f, targets, err, strict=True)):
        want = f" (Tab. 3.1: {stressed[i]})" if stressed else ""
        print(f"  {fi:9.3f} Hz  seed {ti:8.2f} Hz  {ei:+.3f} %  most stressed {ms[i]}{want}")
    return {
        "seed_frequencies_hz": [float(x) for x in targets],
        "model_frequencies_hz": [round(float(x), 3) for x in f],
        "max_abs_error_percent": round(float(np.max(np.abs(err))), 4),
    }


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    common = (
        "Fitted by tools/fit_drivetrains.py: least squares over log-parameters on the seed's "
        "eigenfrequencies of the free undamped drive-train, with weak priors from the class "
        "1016/1116 plausibility frame (docs/design.md). Damping d = 2 zeta c / omega at the "
        "mode where the shaft is most stressed (zeta 0.0055 steel, 0.08 rubber, calibrated to a 2nd-mode stability limit of about -0.048 s/m). Inertias and "
        "stiffnesses are on their own shafts (gear ratios in the shaft entries)."
    )
    br = fit(
        "branched",
        BRANCHED_NAMES,
        BRANCHED_SHAFTS,
        BRANCHED_PRIOR_J,
        BRANCHED_PRIOR_C,
        BRANCHED_TARGETS_HZ,
        BRANCHED_STRESSED,
        BRANCHED_WORN_HZ,
        (6, 7),
        (9, 10),
        {},
        "4-5",
        "6-7",
    )
    ref = report(br, BRANCHED_TARGETS_HZ, BRANCHED_STRESSED)
    worn = DriveTrain(br.with_wear(**WORN)).modal_analysis().frequencies_hz[1:3]
    print(f"  worn/aged: {worn[0]:.3f} Hz (seed 30.9), {worn[1]:.3f} Hz (seed 81.6)")
    ref["worn_aged_frequencies_hz"] = [round(float(x), 3) for x in worn]
    ref["seed_worn_aged_frequencies_hz"] = BRANCHED_WORN_HZ
    ref["most_stressed_tab_3_1"] = BRANCHED_STRESSED
    (OUT / "branched.yaml").write_text(
        dump_drivetrain(
            br,
            "Branched ten-inertia cardan hollow-shaft drive with separate brake shaft "
            "(seed Fig. 2.11/2.12, 4.1b; Tab. 3.1).",
            common + " Targets: Tab. 3.1 frequencies and "
            "most-stressed stiffnesses; worn and aged (c_r' = 2.25, r_w' = 0.898) 30.9 and 81.6 Hz "
            "(Sec. 4.3.4); the wheel-disc inertia fraction of the wear law is fitted too.",
            ref,
        )
    )

    # unbranched with rubber joints (Fig. 4.1a): the branched drive without its brake shaft
    keep = [s for s in br.shafts if s.a <= 7 and s.b <= 7]
    ub = replace(
        br,
        name="unbranched_rubber",
        inertias_kgm2=br.inertias_kgm2[:7],
        inertia_names=br.inertia_names[:7],
        shafts=tuple(keep),
        brakes=(6, 7),
    )
    ub = with_damping(ub)
    modal = DriveTrain(ub).modal_analysis()
    print("unbranched_rubber:", np.round(modal.frequencies_hz, 2), modal.most_stressed())
    (OUT / "unbranched_rubber.yaml").write_text(
        dump_drivetrain(
            ub,
            "Unbranched seven-inertia cardan hollow-shaft drive with rubber joints (seed Fig. 4.1a): "
            "braking forces act directly on the wheel discs.",
            "Derived from the branched drive by "
            "removing the brake shaft (inertias 8-10 and shafts 3-8, 8-9, 9-10); all other values are "
            "the branched drive's. The seed gives no frequencies for this drive.",
            {"model_frequencies_hz": [round(float(x), 3) for x in modal.frequencies_hz[1:]]},
        )
    )

    ct = fit(
        "unbranched_curved_tooth",
        CURVED_NAMES,
        CURVED_SHAFTS,
        CURVED_PRIOR_J,
        CURVED_PRIOR_C,
        CURVED_TARGETS_HZ,
        None,
        None,
        (6, 7),
        (6, 7),
        {7: CURVED_J7_KGM2},
        "4-5",
        "6-7",
    )
    ct, zeta_ct = calibrate_curved_tooth(ct)
    ref = report(ct, CURVED_TARGETS_HZ, None)
    ref["j7_kgm2"] = CURVED_J7_KGM2
    ref["motor_side_coupling_damping_ratio"] = ZETA_MOTOR_COUPLING
    ref["wheel_side_coupling_damping_ratio"] = round(zeta_ct, 5)
    (OUT / "unbranched_curved_tooth.yaml").write_text(
        dump_drivetrain(
            ct,
            "Unbranched seven-inertia drive with highly stiff curved-tooth couplings "
            "(seed Fig. 4.1c, A.3, A.4; Sec. 4.4.4).",
            common
            + " Targets: Fig. A.4 frequencies with J7 = 110.7 kg*m^2 held fixed. Damping of the curved-tooth"
            + f" couplings: motor side (2-3) zeta {ZETA_MOTOR_COUPLING} (with steel damping the 194 Hz mode it"
            + " carries is driven unstable by the standard PI's phase lag), wheel side (5-6) zeta"
            + f" {zeta_ct:.4f}, calibrated (bisection on the linearised full plant with the standard PI) to a"
            + f" standard-scheme damping limit of {STIFF_STANDARD_LIMIT_S_M} s/m (Tab. 6.5 / 8.1).",
            ref,
        )
    )

    # axle-hung (Fig. 2.13): motor, pinion, gear wheel on the axle, two wheels
    ah_shafts = [(1, 2, 1.0, False), (2, 3, GEAR_U1, False), (3, 4, 1.0, False), (4, 5, 1.0, False)]
    j = np.array([20.0, 0.6, 60.0, 160.0, 110.0])
    c = np.array([2.0e7, 4.0e9, 6.0e7, 1.1e7])
    ah = with_damping(
        build(
            "axle_hung",
            ("motor rotor", "pinion", "gear wheel", "direct-driven wheel", "indirect-driven wheel"),
            ah_shafts,
            j,
            c,
            (4, 5),
            (4, 5),
            br.wheel_disc_inertia_fraction,
            "3-4",
            "4-5",
        )
    )
    modal = DriveTrain(ah).modal_analysis()
    print("axle_hung:", np.round(modal.frequencies_hz, 2), modal.most_stressed())
    (OUT / "axle_hung.yaml").write_text(
        dump_drivetrain(
            ah,
            "Axle-hung five-inertia drive without rubber elements (seed Fig. 2.13).",
            "Plausibility values, not fitted: the seed gives no frequencies for this drive. Motor, "
            "pinion and wheel inertias as the branched drive's priors; steel stiffnesses; the gear "
            "wheel sits on the axle next to the direct-driven wheel (shaft 3-4), the wheelset shaft "
            "is 4-5.",
            {"model_frequencies_hz": [round(float(x), 3) for x in modal.frequencies_hz[1:]]},
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
