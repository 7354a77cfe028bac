"""General torsional multi-inertia drive-train: topology, state space, modal analysis.

The drive-train is a tree of inertias connected by torsional shafts (seed
Sec. 2.1.2, Fig. 2.11-2.13). A shaft ``k`` from inertia ``a`` to inertia ``b``
with gear ratio ``u_k`` (``omega_b = u_k * omega_a`` in rigid motion) carries
the torque (Eq. 2.4, 2.6, 2.9)

.. math:: T_k = c_k \\, \\mathrm{db}(\\theta_k) + d_k \\, \\dot\\theta_k,
          \\qquad \\theta_k = u_k \\varphi_a - \\varphi_b = g_k^T \\varphi,

where ``db`` is the backlash dead band of Eq. 2.8 (identity for shafts without
backlash) and ``g_k = u_k e_a - e_b``. Inertia ``a`` receives ``-u_k T_k``
and inertia ``b`` receives ``+T_k`` (Eq. 2.3, 2.5, 2.7), i.e. the node
torques of all shafts are ``-G T`` with ``G = [g_1 ... g_m]``.

Internal state: ``x = [omega (n), theta (m)]`` (angular speeds of every
inertia on its own shaft, twist of every shaft), ``n + m`` states (19 for the
branched drive, Eq. 2.10). The seed's state vector uses the shaft torques
``T`` instead of the twists; :meth:`DriveTrain.seed_state_space` returns that
form, related by the similarity transform ``T = C theta + D G^T omega``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from traction_contract.errors import ModelError, ParameterError
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]


#: Valid wear state: wheel radius ratio ``r_w'`` (worn to 80 % of new) ...
WHEEL_RADIUS_RATIO_RANGE = (0.8, 1.0)
#: ... and rubber-joint stiffness ratio ``c_r'`` (aged up to 4 times as stiff).
RUBBER_STIFFNESS_RATIO_RANGE = (1.0, 4.0)


@dataclass(frozen=True)
class Shaft:
    """One torsional stiffness of the drive-train.

    Parameters
    ----------
    a, b
        Inertia numbers as in the seed's figures (1-based): the shaft runs from
        ``a`` (driving side) to ``b``.
    stiffness_nm_per_rad
        Torsional stiffness ``c_k`` referred to the ``b`` side, N*m/rad.
    damping_nms_per_rad
        Constant damping ``d_k`` (Sec. 2.1.2: one value per stiffness), N*m*s/rad.
    ratio
        Gear ratio ``u_k`` with ``omega_b = u_k omega_a`` in rigid motion (1 for a shaft).
    backlash_rad
        Full dead-band width ``Delta phi_b`` of Eq. 2.8, rad (0: none).
    rubber
        True for rubber joints, whose stiffness ages with ``c_r'`` (Eq. 4.36).
    """

    a: int
    b: int
    stiffness_nm_per_rad: float
    damping_nms_per_rad: float = 0.0
    ratio: float = 1.0
    backlash_rad: float = 0.0
    rubber: bool = False

    def __post_init__(self) -> None:
        if self.a < 1 or self.b < 1 or self.a == self.b:
            raise ParameterError(f"shaft {self.a}-{self.b}: inertia numbers must be distinct and >= 1")
        require_positive(f"shaft {self.name}.stiffness_nm_per_rad", self.stiffness_nm_per_rad)
        require_positive(f"shaft {self.name}.damping_nms_per_rad", self.damping_nms_per_rad, allow_zero=True)
        require_positive(f"shaft {self.name}.ratio", self.ratio)
        require_positive(f"shaft {self.name}.backlash_rad", self.backlash_rad, allow_zero=True)

    @property
    def name(self) -> str:
        """Seed-style name ``"a-b"``, e.g. ``"6-7"`` for the wheelset shaft."""
        return f"{self.a}-{self.b}"


@dataclass(frozen=True)
class DriveTrainParameters:
    """Parameters of one drive-train at a given wear and ageing state.

    Parameters
    ----------
    name
        Drive-train name (``branched``, ``unbranched_rubber``, ...).
    inertias_kgm2
        Inertias ``J_1..J_n`` on their own shafts at new condition, kg*m^2 (seed numbering).
    inertia_names
        Human-readable names, same length.
    shafts
        The stiffnesses; together they must form a tree over all inertias.
    motor
        Number of the motor rotor inertia (input ``T_e``, measured ``omega_r``).
    direct_wheel, indirect_wheel
        Numbers of the direct- and indirect-driven wheel discs (adhesion torques z1, z2).
    brakes
        Numbers of inertias that can receive brake torques (f1, f2).
    wheel_radius_new_m
        Wheel radius at new condition, m.
    wheel_disc_inertia_fraction
        Share ``f`` of each wheel's inertia that belongs to the worn disc; the wear
        law is ``J_w(r_w') = J_w,new ((1 - f) + f r_w'^4)`` (solid disc of constant
        width: ``J = rho pi w r^4 / 2``; the hub and the wheelset-shaft share keep
        their inertia).
    wheel_radius_ratio
        Wear ``r_w' = r_w / r_w,new`` in (0.8, 1] (Eq. 4.37: 0.898 fully worn).
    rubber_stiffness_ratio
        Ageing ``c_r' = c_r / c_r,new`` in [1, 4] (Eq. 4.36: 2.25 fully aged).
    """

    name: str
    inertias_kgm2: tuple[float, ...]
    inertia_names: tuple[str, ...]
    shafts: tuple[Shaft, ...]
    motor: int = 1
    direct_wheel: int = 6
    indirect_wheel: int = 7
    brakes: tuple[int, ...] = ()
    wheel_radius_new_m: float = 0.575
    wheel_disc_inertia_fraction: float = 1.0
    wheel_radius_ratio: float = 1.0
    rubber_stiffness_ratio: float = 1.0
    hollow_shaft: str = "4-5"
    wheelset_shaft: str = "6-7"
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        n = len(self.inertias_kgm2)
        if n < 2:
            raise ParameterError(f"{self.name}: a drive-train needs >= 2 inertias, got {n}")
        if len(self.inertia_names) != n:
            raise ParameterError(
                f"{self.name}: inertia_names has {len(self.inertia_names)} entries, inertias_kgm2 has {n}"
            )
        for i, j in enumerate(self.inertias_kgm2, start=1):
            require_positive(f"{self.name}.inertias_kgm2[{i}]", j)
        for label, num in (
            ("motor", self.motor),
            ("direct_wheel", self.direct_wheel),
            ("indirect_wheel", self.indirect_wheel),
            *(("brakes", b) for b in self.brakes),
        ):
            if not 1 <= num <= n:
                raise ParameterError(f"{self.name}.{label} = {num} is not an inertia number 1..{n}")
        if len(self.shafts) != n - 1:
            raise ModelError(f"{self.name}: {n} inertias need {n - 1} shafts for a tree, got {len(self.shafts)}")
        for label, shaft in (
            ("hollow_shaft", self.hollow_shaft),
            ("wheelset_shaft", self.wheelset_shaft),
        ):
            if shaft not in self.shaft_names:
                raise ParameterError(f"{self.name}.{label} = {shaft!r} is not one of {self.shaft_names}")
        for s in self.shafts:
            if s.a > n or s.b > n:
                raise ParameterError(f"{self.name}: shaft {s.name} names an inertia beyond {n}")
        # tree check: union-find over the shafts
        parent = list(range(n + 1))

        def root(i: int) -> int:
            while parent[i] != i:
                i = parent[i]
            return i

        for s in self.shafts:
            ra, rb = root(s.a), root(s.b)
            if ra == rb:
                raise ModelError(f"{self.name}: shaft {s.name} closes a loop; topology must be a tree")
            parent[ra] = rb
        require_positive(f"{self.name}.wheel_radius_new_m", self.wheel_radius_new_m)
        if not 0.0 <= self.wheel_disc_inertia_fraction <= 1.0:
            raise ParameterError(
                f"{self.name}.wheel_disc_inertia_fraction must be in [0, 1], got {self.wheel_disc_inertia_fraction!r}"
            )
        lo, hi = WHEEL_RADIUS_RATIO_RANGE
        if not (np.isfinite(self.wheel_radius_ratio) and lo <= self.wheel_radius_ratio <= hi):
            raise ParameterError(
                f"{self.name}.wheel_radius_ratio (r_w') must be in [{lo}, {hi}], got {self.wheel_radius_ratio!r}"
            )
        lo, hi = RUBBER_STIFFNESS_RATIO_RANGE
        if not (np.isfinite(self.rubber_stiffness_ratio) and lo <= self.rubber_stiffness_ratio <= hi):
            raise ParameterError(
                f"{self.name}.rubber_stiffness_ratio (c_r') must be in [{lo}, {hi}], "
                f"got {self.rubber_stiffness_ratio!r}"
            )

    @property
    def n_inertias(self) -> int:
        """Number of inertias ``n``."""
        return len(self.inertias_kgm2)

    @property
    def shaft_names(self) -> tuple[str, ...]:
        """Seed-style shaft names, in shaft order."""
        return tuple(s.name for s in self.shafts)

    def shaft_index(self, name: str) -> int:
        """Index of the shaft called ``name`` (e.g. ``"6-7"``)."""
        try:
            return self.shaft_names.index(name)
        except ValueError:
            raise ParameterError(f"{self.name}: no shaft {name!r}; shafts are {', '.join(self.shaft_names)}") from None

    @property
    def wheel_radius_m(self) -> float:
        """Current wheel radius ``r_w = r_w' r_w,new``, m."""
        return self.wheel_radius_ratio * self.wheel_radius_new_m

    def effective_inertias_kgm2(self) -> FloatArray:
        """Inertias at the current wear state (wheel law in the class docstring)."""
        j = np.array(self.inertias_kgm2, dtype=float)
        f = self.wheel_disc_inertia_fraction
        scale = (1.0 - f) + f * self.wheel_radius_ratio**4
        for w in {self.direct_wheel, self.indirect_wheel}:
            j[w - 1] *= scale
        return j

    def effective_stiffnesses_nm_per_rad(self) -> FloatArray:
        """Stiffnesses at the current ageing state (rubber joints times ``c_r'``)."""
        return np.array(
            [s.stiffness_nm_per_rad * (self.rubber_stiffness_ratio if s.rubber else 1.0) for s in self.shafts]
        )

    def effective_dampings_nms_per_rad(self) -> FloatArray:
        """Dampings; aged rubber keeps its loss factor, so ``d`` scales with ``c`` too."""
        return np.array(
            [s.damping_nms_per_rad * (self.rubber_stiffness_ratio if s.rubber else 1.0) for s in self.shafts]
        )

    def with_wear(
        self, wheel_radius_ratio: float | None = None, rubber_stiffness_ratio: float | None = None
    ) -> DriveTrainParameters:
        """Copy at another wear (``r_w'``) and ageing (``c_r'``) state."""
        return replace(
            self,
            wheel_radius_ratio=self.wheel_radius_ratio if wheel_radius_ratio is None else float(wheel_radius_ratio),
            rubber_stiffness_ratio=self.rubber_stiffness_ratio
            if rubber_stiffness_ratio is None
            else float(rubber_stiffness_ratio),
        )


@dataclass(frozen=True)
class ModalAnalysis:
    """Undamped modes of the free drive-train (seed Sec. 3.1.1, Fig. 3.1, Tab. 3.1).

    Attributes
    ----------
    frequencies_hz
        Eigenfrequencies, ascending, shape (n,); the first is the 0 Hz rigid-body mode.
    mode_shapes
        Rotation angles ``phi_b*`` per inertia, shape (n, n), column ``i`` is mode
        ``i``, scaled to max |phi| = 1 with a positive motor entry (Fig. 3.1).
    energy_shares
        Potential-energy share of each stiffness in each mode, shape (m, n); column
        sums are 1 (0 for the rigid-body mode).
    shaft_names
        Names of the stiffnesses, in row order of ``energy_shares``.
    """

    frequencies_hz: FloatArray
    mode_shapes: FloatArray
    energy_shares: FloatArray
    shaft_names: tuple[str, ...]

    def most_stressed(self) -> list[str | None]:
        """Most torsionally stressed stiffness per mode (``None`` for 0 Hz), Tab. 3.1."""
        out: list[str | None] = [None]
        for i in range(1, self.frequencies_hz.size):
            out.append(self.shaft_names[int(np.argmax(self.energy_shares[:, i]))])
        return out


class DriveTrain:
    """Linear algebra of a :class:`DriveTrainParameters` tree.

    Notation (seed Eq. 2.3-2.7, 2.10): ``M = diag(J)``, ``G`` (n x m) with
    columns ``g_k = u_k e_a - e_b``, ``C = diag(c)``, ``D = diag(d)``.
    Equations of motion: ``M omega_dot = tau - G (C theta + D G^T omega)``,
    ``theta_dot = G^T omega``, with external node torques ``tau`` (``T_e`` at
    the motor, ``-z_{1,2}`` at the wheels, ``-f_{1,2}`` at the brakes).
    """

    def __init__(self, params: DriveTrainParameters) -> None:
        self.params = params
        n, m = params.n_inertias, len(params.shafts)
        self.n, self.m = n, m
        self.j_kgm2 = params.effective_inertias_kgm2()
        self.c = params.effective_stiffnesses_nm_per_rad()
        self.d = params.effective_dampings_nms_per_rad()
        g = np.zeros((n, m))
        for k, s in enumerate(params.shafts):
            g[s.a - 1, k] = s.ratio
            g[s.b - 1, k] = -1.0
        self.G = g

    @cached_property
    def stiffness_matrix(self) -> FloatArray:
        """``K = G C G^T`` (n x n), N*m/rad."""
        return np.asarray(self.G @ np.diag(self.c) @ self.G.T)

    @cached_property
    def damping_matrix(self) -> FloatArray:
        """``D_m = G D G^T`` (n x n), N*m*s/rad."""
        return np.asarray(self.G @ np.diag(self.d) @ self.G.T)

    @cached_property
    def rigid_mode(self) -> FloatArray:
        """Null vector of ``G^T`` (rigid-body motion), motor entry 1."""
        # propagate omega_b = u omega_a along the tree from the motor
        v = np.full(self.n, np.nan)
        v[self.params.motor - 1] = 1.0
        for _ in range(self.n):
            for s in self.params.shafts:
                a, b = s.a - 1, s.b - 1
                if np.isfinite(v[a]) and not np.isfinite(v[b]):
                    v[b] = s.ratio * v[a]
                elif np.isfinite(v[b]) and not np.isfinite(v[a]):
                    v[a] = v[b] / s.ratio
        return v

    def gear_ratio(self) -> float:
        """Motor speed over indirect-wheel speed in rigid motion (about 4 here)."""
        return float(1.0 / self.rigid_mode[self.params.indirect_wheel - 1])

    def modal_analysis(self) -> ModalAnalysis:
        """Undamped free modes from ``K v = omega^2 M v`` (scipy.linalg.eigh).

        Energy share of stiffness ``k`` in mode ``i``: ``c_k (g_k^T v_i)^2 /
        (v_i^T K v_i)`` (the potential-energy distribution the seed uses for
        Tab. 3.1).
        """
        lam, vec = scipy.linalg.eigh(self.stiffness_matrix, np.diag(self.j_kgm2))
        lam = np.clip(lam, 0.0, None)
        freqs = np.sqrt(lam) / (2.0 * np.pi)
        shapes = vec / np.max(np.abs(vec), axis=0)
        motor = self.params.motor - 1
        sign = np.where(shapes[motor] < 0, -1.0, 1.0)
        shapes = shapes * sign
        twist = self.G.T @ shapes  # (m, n)
        energy = self.c[:, None] * twist**2
        total = energy.sum(axis=0)
        shares = np.divide(energy, total, out=np.zeros_like(energy), where=total > 1e-12 * total.max())
        shares[:, 0] = 0.0
        return ModalAnalysis(freqs, shapes, shares, self.params.shaft_names)

    # --- state space -----------------------------------------------------------------
    def state_space(self, wheel_damping_nms_per_rad: Sequence[float] = (0.0, 0.0)) -> tuple[FloatArray, FloatArray]:
        """Linear model ``x_dot = A x + B tau`` in the internal state ``[omega, theta]``.

        Parameters
        ----------
        wheel_damping_nms_per_rad
            Wheel-rail damping ``d_ad`` (Eq. 3.2) at the direct and indirect wheel,
            added as ``-d_ad omega`` to the wheel equations (linearised contact with
            constant train speed, Eq. 3.1). Zero gives the free drive-train.

        Returns
        -------
        A : (n+m, n+m) array
        B : (n+m, n) array
            Input matrix for the node-torque vector ``tau`` (N*m, one per inertia).
        """
        n, m = self.n, self.m
        minv = np.diag(1.0 / self.j_kgm2)
        dm = self.damping_matrix.copy()
        dm[self.params.direct_wheel - 1, self.params.direct_wheel - 1] += wheel_damping_nms_per_rad[0]
        dm[self.params.indirect_wheel - 1, self.params.indirect_wheel - 1] += wheel_damping_nms_per_rad[1]
        a = np.zeros((n + m, n + m))
        a[:n, :n] = -minv @ dm
        a[:n, n:] = -minv @ self.G @ np.diag(self.c)
        a[n:, :n] = self.G.T
        b = np.zeros((n + m, n))
        b[:n, :] = minv
        return a, b

    def shaft_torque_matrix(self) -> FloatArray:
        """``T = S x`` for the total shaft torques (linear, no backlash), shape (m, n+m)."""
        return np.hstack([np.diag(self.d) @ self.G.T, np.diag(self.c)])

    def seed_state_space(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The seed's form of Eq. 2.10: state ``x_m = [omega, T]`` (speeds, shaft torques).

        Returns ``(A_m, b_i, B_z)``: ``b_i`` the motor-torque input column, ``B_z``
        the columns of the adhesion torques ``z1, z2`` (acting as ``-z`` on the
        wheels) followed by the brake torques.
        """
        a, b = self.state_space()
        n = self.n
        t = np.zeros_like(a)
        t[:n, :n] = np.eye(n)
        t[n:, :] = self.shaft_torque_matrix()
        t_inv = np.linalg.inv(t)
        am = t @ a @ t_inv
        bm = t @ b
        bi = bm[:, self.params.motor - 1]
        cols = [-bm[:, self.params.direct_wheel - 1], -bm[:, self.params.indirect_wheel - 1]]
        cols += [-bm[:, k - 1] for k in self.params.brakes]
        return am, bi, np.column_stack(cols)


def with_mechanical_absorber(
    params: DriveTrainParameters, inertia_ratio: float = 0.1, mode: int = 2
) -> DriveTrainParameters:
    """Add a tuned mechanical absorber at the indirect-driven wheel (seed Fig. 6.10).

    The absorber is an extra inertia ``J_a = inertia_ratio * J_wheel`` on a
    spring-damper to the indirect-driven wheel, tuned to the drive's free mode
    ``mode`` (2 = the wheelset-shaft mode of Sec. 3.1) by Den Hartog's rule for
    the modal mass ``m_w = v^T M v / v_w^2`` seen at the wheel:
    ``mu = J_a / m_w``, ``f_a = f_mode / (1 + mu)``,
    ``zeta_a = sqrt(3 mu / (8 (1 + mu)^3))``, ``c_a = J_a (2 pi f_a)^2``,
    ``d_a = 2 zeta_a J_a 2 pi f_a``.

    Parameters
    ----------
    params
        Drive-train without absorber.
    inertia_ratio
        ``J_a`` over the indirect wheel's inertia (the seed's absorber: >= 10 %).
    mode
        Vibration mode to tune to, counted without the 0 Hz rigid-body mode
        (2 = the seed's second vibration mode, 65.3 Hz on the branched drive).
    """
    if not (np.isfinite(inertia_ratio) and 0.01 <= inertia_ratio <= 1.0):
        raise ParameterError(f"inertia_ratio must be in [0.01, 1], got {inertia_ratio!r}")
    dt = DriveTrain(params)
    lam, vec = scipy.linalg.eigh(dt.stiffness_matrix, np.diag(dt.j_kgm2))
    if not 1 <= mode < params.n_inertias:
        raise ParameterError(f"mode must be in 1..{params.n_inertias - 1}, got {mode!r}")
    v = vec[:, mode]
    w = params.indirect_wheel - 1
    modal_mass = float(v @ (dt.j_kgm2 * v)) / float(v[w] ** 2)
    j_a = inertia_ratio * float(params.inertias_kgm2[w])
    mu = j_a / modal_mass
    omega_a = float(np.sqrt(lam[mode])) / (1.0 + mu)
    zeta = float(np.sqrt(3 * mu / (8 * (1 + mu) ** 3)))
    shaft = Shaft(
        params.indirect_wheel,
        params.n_inertias + 1,
        j_a * omega_a**2,
        2 * zeta * j_a * omega_a,
    )
    return replace(
        params,
        name=params.name + "+absorber",
        inertias_kgm2=(*params.inertias_kgm2, j_a),
        inertia_names=(*params.inertia_names, "mechanical absorber"),
        shafts=(*params.shafts, shaft),
    )
