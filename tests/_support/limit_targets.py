"""Shared by the scheme tests: the damping limits two ways, through ``traction damping-limit``
(in process)."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

from tests._support.shared import once

#: Linearised limit vs the nonlinear plant's small-signal limit (ideal encoder, 500 N*m kick), s/m.
AGREEMENT_S_M = 0.01
#: A large started event (4 kN*m kick) with the plant's encoder can only lose damping: T* clips at the torque
#: limit and the encoder holds a background in the wheelset mode (traction_controller/limits.py). It may fall
#: short of the small-signal limit by this much (measured, modal state: 0.011 s/m on the curved-tooth drive,
#: 0.019 on the branched one, whose slow slip mode settles slowly; virtual absorber 0.004 on both).
ENCODER_SHORTFALL_S_M = 0.025
#: The large-event limit with the encoder comes from noisy nonlinear runs at the edge of stability, bisected:
#: the last bits of the arithmetic move it. Measured on one AMD EPYC machine under three OpenBLAS kernels
#: (``OPENBLAS_CORETYPE``), branched modal state: -0.110 (Haswell, Zen: its default), -0.119 (Nehalem),
#: -0.125 s/m (Sandybridge); the README's -0.114 was made on another machine; curved-tooth virtual absorber
#: -0.138 here against the README's -0.127. The other columns (eigenvalues, small-signal runs) do not move.
NUMERICS_SPREAD_S_M = 0.015
#: 5 % of the 10 kN*m torque limit: the encoder-noise T_e RMS a damping limit counts under.
NOISE_BUDGET_NM = 500.0


def damping_limit_json(drivetrain: str, scheme: str, *extra: str) -> dict[str, Any]:
    """``traction damping-limit --drivetrain D --scheme S --json``, run in a test process (the command's own
    ``main``; its stdout captured), parsed. Run once per test run: the README's table and the schemes' limit
    tests read the same command's output (:func:`tests._support.shared.once`)."""
    args = ["damping-limit", "--drivetrain", drivetrain, "--scheme", scheme, "--json", *extra]

    def make(directory: Path) -> None:
        from traction_bringup.cli import main

        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = main(args)
        assert code == 0, buf.getvalue()[-2000:]
        (directory / "stdout.txt").write_text(buf.getvalue())

    stdout = (once(" ".join(args), make) / "stdout.txt").read_text()
    out: dict[str, Any] = json.loads(stdout.strip().splitlines()[-1])
    print(f"\n{scheme}, {drivetrain}: {out}")
    return out


def assert_limits_agree(out: dict[str, Any], target_s_m: float, encoder_target: bool = True) -> None:
    """The linearised and the small-signal limit reach ``target_s_m`` and agree within ``AGREEMENT_S_M``.

    The large-event limit with the plant's encoder never damps better than the small-signal one; with
    ``encoder_target`` it reaches ``target_s_m`` too, within ``ENCODER_SHORTFALL_S_M`` of the small-signal
    limit (the yellow virtual filter has no target of its own for large events: ``encoder_target=False``).
    """
    lin = out["linear_limit_s_per_m"]
    small = out["nonlinear_limit_s_per_m"]
    encoder = out["nonlinear_limit_with_encoder_s_per_m"]
    assert lin <= target_s_m and small <= target_s_m
    assert abs(lin - small) <= AGREEMENT_S_M
    # never better than the small-signal limit but for the numerics' spread of the encoder runs
    assert encoder is not None and encoder >= small - NUMERICS_SPREAD_S_M
    if encoder_target:
        assert encoder <= target_s_m
        assert encoder - small <= ENCODER_SHORTFALL_S_M
    assert out["noise_torque_rms_nm"] <= NOISE_BUDGET_NM
