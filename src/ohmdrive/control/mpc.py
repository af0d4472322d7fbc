"""Linear time-varying MPC of the lateral loop, solved with OSQP (kinds ``mpc`` and
``mpc-offset-free``).

Prediction model: the linear bicycle (eqs. 1-2, ``BicycleModel``) in path-error coordinates
``x = [e_y, vy, e_psi, r, delta_a]`` along the planned path (Rajamani, *Vehicle Dynamics and
Control*, 2nd ed., sec. 2.5), with the steering servo ``delta_a' = bw (v + d - delta_a)`` of
the actuator's specified bandwidth ``bw`` and command ``v``::

    e_y'   = vy + Vx e_psi               e_psi' = r - Vx kappa
    vy'    = a22 vy + a24 r + g1 delta_a  r'     = a42 vy + a44 r + g2 delta_a

``kappa`` is the path curvature at the predicted stations ``X + Vx_j j Ts`` and ``Vx_j`` the
speed predicted from the measured ``Vx`` and ``ax``: the model is linearised along the path
and time-varying over the horizon (the dynamics blocks change with ``Vx_j``, the affine
terms with ``kappa_j``). It is discretised exactly (zero-order hold, ``Ts`` = the MPC
sample time); the command is held between samples.

QP (sparse, OSQP): minimise ``sum_j |x_j - x_ss(kappa_j)|^2_Q + |v_j - v_ss(kappa_j)|^2_R``
with the terminal weight of the discrete LQR (DARE) at the last stage, ``x_ss, v_ss`` the
steady cornering state of the model, subject to the model, **hard** limits
``|v_j + d^| <= steer_max`` and ``|v_j - v_{j-1}| <= rate_max Ts`` (the actuator's, or the
vehicle's ``steer_max`` and ``steer_rate_max`` when the scenario turns limits off), and the
**soft** state constraint ``|e_y| <= max_lateral_error + s_j``, ``s_j >= 0`` with an exact
L1 penalty plus a quadratic one. Input constraints alone are always satisfiable (hold the
last command), so the QP is always feasible; a step whose slack is positive (the hard state
bound could not hold) is counted as ``mpc_slack_steps``. If OSQP still fails (iteration
limit, numerical trouble) the command falls back to the nearest feasible one to the last
plan, counted as ``mpc_fallbacks``. The matrices are built once; per step only ``q``,
``l``, ``u`` (and ``A``, ``P`` values when the speed changes) are updated, and the solver
is warm-started from the shifted last solution.

``mpc-offset-free`` (Pannocchia and Rawlings, AIChE J. 49(2) 2003; Maeder, Borrelli and
Morari, Automatica 45(10) 2009) adds a constant steering-bias state ``d`` (rad, at the servo
input, where ohmdrive's fault puts it) estimated by a steady-state Kalman filter on the
measured ``e_y, vy, e_psi, r``; the targets ``x_ss, v_ss`` and the angle bounds then include
``d^``, which removes the steady offset of a constant bias. Plain ``mpc`` takes the measured
states and predicts ``delta_a`` from its own commands.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp
from numpy.typing import NDArray

from ohmdrive.control.base import Controller, FloatArray, no_state
from ohmdrive.control.context import ControllerContext
from ohmdrive.errors import ScenarioError, require_positive
from ohmdrive.params import VehicleParams
from ohmdrive.reference import LateralPath, ReferenceSample
from ohmdrive.vehicle.base import Measurement, lateral_coefficients

IDEAL_BANDWIDTH = 1000.0  # 1/s: the servo the model assumes for an actuator without limits
SLACK_TOLERANCE = 1e-4  # m: a slack above this is a violated hard state bound
MIN_SPEED = 0.5  # m/s, the model's coefficients diverge as 1/Vx
N_STATE = 5  # e_y, vy, e_psi, r, delta_a


@dataclass(frozen=True)
class MPCGains:
    """MPC tuning (Bryson weights as for ``lqr``; times in s).

    Attributes
    ----------
    horizon : float
        Prediction horizon [s] (default 1.5 s).
    sample_time : float
        MPC sample time Ts [s]; the command is held between samples (default 0.02 s).
    max_lateral, max_vy, max_heading, max_yaw_rate, max_steer : float
        Acceptable excursions [m, m/s, rad, rad/s, rad] for Q = diag(1/x_max^2),
        R = 1/max_steer^2 (the ``lqr`` defaults).
    max_lateral_error : float
        Soft bound on the lateral error [m] (default 0.5 m).
    slack_weight : float
        L1 penalty on its violation [1/m], and as much on its square [1/m^2] (default 100).
    max_iter : int
        OSQP iteration limit per solve (default 10000: with 4000, 2 of the 301 solves of
        `tests/test_mpc.py`'s slack-binding lane change stopped unconverged and fell back).
    """

    horizon: float = 1.5
    sample_time: float = 0.02
    max_lateral: float = 0.1
    max_vy: float = 0.5
    max_heading: float = 0.05
    max_yaw_rate: float = 0.1
    max_steer: float = 0.05
    max_lateral_error: float = 0.5
    slack_weight: float = 100.0
    max_iter: int = 10000

    def __post_init__(self) -> None:
        require_positive(self, "horizon", "sample_time", "max_lateral", "max_vy",
                         "max_heading", "max_yaw_rate", "max_steer", "max_lateral_error",
                         "slack_weight", "max_iter")
        if self.horizon < self.sample_time:
            raise ScenarioError(f"must be at least the sample time {self.sample_time} s, "
                                f"got {self.horizon}", key="horizon")
        if self.steps > 500:
            raise ScenarioError(f"horizon / sample_time = {self.steps} steps: at most 500",
                                key="horizon")

    @property
    def steps(self) -> int:
        """Horizon length N in samples."""
        return max(1, round(self.horizon / self.sample_time))


@dataclass(frozen=True)
class OffsetFreeMPCGains(MPCGains):
    """MPC tuning plus the bias observer's noise model.

    Attributes
    ----------
    bias_noise : float
        Standard deviation of the bias random walk per sample [rad] (default 2e-3 rad).
    position_noise : float
        Standard deviation of the lateral-position measurement [m] (default 0.02 m); the
        other channels' are scaled from it by the Bryson excursions.
    """

    bias_noise: float = 2e-3
    position_noise: float = 0.02

    def __post_init__(self) -> None:
        super().__post_init__()
        require_positive(self, "bias_noise", "position_noise")


@dataclass(frozen=True)
class Discrete:
    """ZOH model at one speed: ``x+ = A x + B (v + d) + E kappa``, terminal weight ``P``.

    Attributes
    ----------
    a
        State matrix ``A`` of the zero-order-hold model.
    b
        Input matrix ``B``.
    e
        Curvature matrix ``E``.
    p
        Terminal weight ``P``.
    x_ss
        Steady state on a unit curvature.
    v_ss
        Steady steering command on a unit curvature [rad].
    """

    a: FloatArray
    b: FloatArray
    e: FloatArray
    p: FloatArray
    x_ss: FloatArray  # steady state per unit curvature
    v_ss: float  # steady command per unit curvature


def continuous_model(params: VehicleParams, vx: float, bandwidth: float
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A, B, E)`` of the path-error model (module docstring) at speed ``vx``.

    Parameters
    ----------
    params
        Vehicle parameters.
    vx
        Longitudinal speed [m/s].
    bandwidth
        Bandwidth of the first-order steering servo [rad/s].
    """
    c = lateral_coefficients(params, vx)
    a = np.array([
        [0.0, 1.0, vx, 0.0, 0.0],
        [0.0, c.a22, 0.0, c.a24, c.g1],  # eq. (1)
        [0.0, 0.0, 0.0, 1.0, 0.0],
        [0.0, c.a42, 0.0, c.a44, c.g2],  # eq. (2)
        [0.0, 0.0, 0.0, 0.0, -bandwidth],
    ])
    b = np.array([0.0, 0.0, 0.0, 0.0, bandwidth])
    e = np.array([0.0, 0.0, -vx, 0.0, 0.0])
    return a, b, e


def weights(g: MPCGains) -> tuple[FloatArray, float]:
    """Bryson ``Q`` (zero weight on the servo state) and ``R``.

    Parameters
    ----------
    g
        The MPC gains (acceptable excursions).
    """
    q = np.diag(np.array([g.max_lateral, g.max_vy, g.max_heading, g.max_yaw_rate]) ** -2.0)
    return scipy.linalg.block_diag(q, 0.0), g.max_steer**-2.0


@lru_cache(maxsize=256)
def discretize(params: VehicleParams, gains: MPCGains, vx: float, bandwidth: float) -> Discrete:
    """Exact ZOH discretisation over the sample time, DARE terminal weight, steady state."""
    a_c, b_c, e_c = continuous_model(params, vx, bandwidth)
    ts = gains.sample_time
    big = np.zeros((N_STATE + 2, N_STATE + 2))
    big[:N_STATE, :N_STATE], big[:N_STATE, N_STATE], big[:N_STATE, N_STATE + 1] = a_c, b_c, e_c
    phi = scipy.linalg.expm(big * ts)
    a, b, e = phi[:N_STATE, :N_STATE], phi[:N_STATE, N_STATE], phi[:N_STATE, N_STATE + 1]
    q, r = weights(gains)
    p = scipy.linalg.solve_discrete_are(a, b[:, None], q, np.array([[r]]))
    # steady cornering at unit curvature: x' = 0 with e_y = 0, unknowns [vy, e_psi, r, da, v]
    lhs = np.column_stack([a_c[:, 1:], b_c])
    sol = np.linalg.solve(lhs, -e_c)
    return Discrete(a, b, e, p, np.concatenate([[0.0], sol[:4]]), float(sol[4]))


def _blocks(rows: list[int], cols: list[int], r0: int, c0: int, shape: tuple[int, int]
            ) -> None:
    """Append the (row, col) pattern of a dense ``shape`` block at ``(r0, c0)``."""
    for i in range(shape[0]):
        for j in range(shape[1]):
            rows.append(r0 + i)
            cols.append(c0 + j)


class FixedPattern:
    """A sparse matrix whose pattern is fixed and whose values are given as a triplet list.

    ``values(v)`` returns the CSC data array for triplet values ``v``, the order OSQP's
    ``update(Ax=...)`` / ``update(Px=...)`` expects.

    Parameters
    ----------
    rows
        Row index of each triplet.
    cols
        Column index of each triplet.
    shape
        Shape of the matrix.
    upper
        Keep only the triplets on or above the diagonal (OSQP's upper-triangular ``P``).
    """

    def __init__(self, rows: list[int], cols: list[int], shape: tuple[int, int],
                 upper: bool = False) -> None:
        r, c = np.asarray(rows), np.asarray(cols)
        if upper:
            keep = r <= c
            r, c = r[keep], c[keep]
            self.keep: NDArray[np.bool_] | None = keep
        else:
            self.keep = None
        idx = sp.csc_matrix((np.arange(1, r.size + 1, dtype=np.float64), (r, c)), shape=shape)
        self.order = idx.data.astype(np.int64) - 1
        self.matrix = idx
        self.shape = shape

    def values(self, v: FloatArray) -> FloatArray:
        """CSC data for triplet values ``v``.

        Parameters
        ----------
        v
            Values of the triplets, in their order.
        """
        vals = v[self.keep] if self.keep is not None else v
        return np.ascontiguousarray(vals[self.order])

    def csc(self, v: FloatArray) -> sp.csc_matrix:
        """The matrix for triplet values ``v``.

        Parameters
        ----------
        v
            Values of the triplets, in their order.
        """
        m = self.matrix.copy()
        m.data = self.values(v)
        return m


@dataclass
class SolveStats:
    """Counters and per-solve wall times of one run.

    Attributes
    ----------
    solves
        Number of QP solves.
    slack_steps
        Steps whose QP needed the slack (a bound could not hold).
    fallbacks
        Steps at which OSQP failed and the previous plan was used.
    times
        Wall time of each solve [s].
    """

    solves: int = 0
    slack_steps: int = 0
    fallbacks: int = 0
    times: list[float] = field(default_factory=list)


class LateralMPC:
    """The QP of the module docstring for horizon ``N``; one OSQP workspace, updated.

    ``solve(x0, kappa, speeds, v_prev, d_hat)`` returns the planned commands.

    Parameters
    ----------
    params
        Vehicle parameters.
    gains
        The MPC gains (horizon, weights).
    steer_max
        Steering-angle limit [rad].
    rate_max
        Steering-rate limit [rad/s].
    bandwidth
        Bandwidth of the first-order steering servo in the prediction model [rad/s].
    """

    def __init__(self, params: VehicleParams, gains: MPCGains, steer_max: float,
                 rate_max: float, bandwidth: float) -> None:
        self.params, self.gains, self.bandwidth = params, gains, bandwidth
        self.steer_max, self.rate_step = steer_max, rate_max * gains.sample_time
        n, big_n = N_STATE, gains.steps
        self.n, self.big_n = n, big_n
        self.nx, self.nu, self.ns = n * (big_n + 1), big_n, big_n
        self.nz = self.nx + self.nu + self.ns
        self.stats = SolveStats()
        self._speeds: tuple[float, ...] | None = None
        self._last: FloatArray | None = None
        self._build()

    # --- indices ---------------------------------------------------------------------
    def _x(self, j: int) -> int:
        return self.n * j

    def _u(self, j: int) -> int:
        return self.nx + j

    def _s(self, j: int) -> int:  # slack of stage j = 1..N
        return self.nx + self.nu + j - 1

    def _build(self) -> None:
        n, big_n = self.n, self.big_n
        inf = np.inf
        # constraint rows: x0 (n), dynamics (n N), |v| (N), rate (N), soft +- (2N), s >= 0 (N)
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []

        def put(r: int, c: int, v: float) -> None:
            rows.append(r)
            cols.append(c)
            vals.append(v)

        for i in range(n):
            put(i, self._x(0) + i, 1.0)
        self.dyn_start = len(vals)
        for j in range(big_n):
            r0 = n + n * j
            _blocks(rows, cols, r0, self._x(j), (n, n))  # -A_j
            vals.extend([0.0] * (n * n))
            _blocks(rows, cols, r0, self._u(j), (n, 1))  # -B_j
            vals.extend([0.0] * n)
            for i in range(n):
                put(r0 + i, self._x(j + 1) + i, 1.0)
        self.dyn_stop = len(vals)
        r = n + n * big_n
        self.row_v = r
        for j in range(big_n):
            put(r + j, self._u(j), 1.0)
        r += big_n
        self.row_rate = r
        for j in range(big_n):
            put(r + j, self._u(j), 1.0)
            if j > 0:
                put(r + j, self._u(j - 1), -1.0)
        r += big_n
        self.row_soft = r
        for j in range(1, big_n + 1):
            put(r + 2 * (j - 1), self._x(j), 1.0)  # e_y + s >= -e_max
            put(r + 2 * (j - 1), self._s(j), 1.0)
            put(r + 2 * (j - 1) + 1, self._x(j), 1.0)  # e_y - s <= e_max
            put(r + 2 * (j - 1) + 1, self._s(j), -1.0)
        r += 2 * big_n
        for j in range(1, big_n + 1):
            put(r + j - 1, self._s(j), 1.0)
        r += big_n
        self.m = r
        self.a_pattern = FixedPattern(rows, cols, (self.m, self.nz))
        self.a_vals = np.array(vals)
        g = self.gains
        self.lower = np.zeros(self.m)
        self.upper = np.zeros(self.m)
        self.lower[self.row_soft:self.row_soft + 2 * big_n:2] = -g.max_lateral_error
        self.upper[self.row_soft:self.row_soft + 2 * big_n:2] = inf
        self.lower[self.row_soft + 1:self.row_soft + 2 * big_n:2] = -inf
        self.upper[self.row_soft + 1:self.row_soft + 2 * big_n:2] = g.max_lateral_error
        self.lower[self.row_soft + 2 * big_n:] = 0.0
        self.upper[self.row_soft + 2 * big_n:] = inf
        self.lower[self.row_rate + 1:self.row_rate + big_n] = -self.rate_step
        self.upper[self.row_rate + 1:self.row_rate + big_n] = self.rate_step
        # cost pattern: dense n x n blocks for x_1..x_N, diagonal for u and s
        prow: list[int] = []
        pcol: list[int] = []
        for j in range(1, big_n + 1):
            _blocks(prow, pcol, self._x(j), self._x(j), (n, n))
        for j in range(big_n):
            prow.append(self._u(j))
            pcol.append(self._u(j))
        for j in range(1, big_n + 1):
            prow.append(self._s(j))
            pcol.append(self._s(j))
        self.p_pattern = FixedPattern(prow, pcol, (self.nz, self.nz), upper=True)
        self.q = np.zeros(self.nz)
        self.q[self.nx + self.nu:] = g.slack_weight
        self.solver: osqp.OSQP | None = None

    def _models(self, speeds: tuple[float, ...]) -> list[Discrete]:
        return [discretize(self.params, self.gains, v, self.bandwidth) for v in speeds]

    def _set_speeds(self, speeds: tuple[float, ...]) -> None:
        """Stage models for ``speeds``; on a change, update the ``A`` and ``P`` values."""
        if speeds == self._speeds:
            return
        models = self._models(speeds)
        n = self.n
        block = n * n + n + n
        for j, mj in enumerate(models):
            s0 = self.dyn_start + j * block
            self.a_vals[s0:s0 + n * n] = -mj.a.ravel()
            self.a_vals[s0 + n * n:s0 + n * n + n] = -mj.b
        q, r = weights(self.gains)
        pv = np.concatenate([*(q.ravel() for _ in range(self.big_n - 1)),
                             models[-1].p.ravel(), np.full(self.big_n, r),
                             np.full(self.big_n, self.gains.slack_weight)])
        # per-stage affine terms and linear-cost rows, stacked for the vectorised update
        self.e_stack = np.array([mj.e for mj in models])
        self.b_stack = np.array([mj.b for mj in models])
        self.wx_stack = np.array([q @ mj.x_ss for mj in models])
        self.wx_stack[-1] = models[-1].p @ models[-1].x_ss
        self.v_ss = np.array([mj.v_ss for mj in models])
        self.r = r
        if self.solver is None:
            self.solver = osqp.OSQP()
            self.solver.setup(P=self.p_pattern.csc(pv), q=self.q,
                              A=self.a_pattern.csc(self.a_vals), l=self.lower, u=self.upper,
                              verbose=False, warm_starting=True, polishing=False,
                              eps_abs=1e-5, eps_rel=1e-5, max_iter=self.gains.max_iter,
                              check_termination=10)
        else:
            self.solver.update(Px=self.p_pattern.values(pv),
                               Ax=self.a_pattern.values(self.a_vals))
        self._speeds = speeds

    def solve(self, x0: FloatArray, kappa: FloatArray, speeds: tuple[float, ...],
              v_prev: float, d_hat: float = 0.0) -> FloatArray:
        """Planned commands ``v_0 .. v_{N-1}`` [rad] from the estimated state ``x0``.

        Parameters
        ----------
        x0
            ``[e_y, vy, e_psi, r, delta_a]`` now.
        kappa
            Path curvature at the N + 1 predicted stations [1/m].
        speeds
            Speed of each of the N stages (rounded; a change updates ``A`` and ``P``) [m/s].
        v_prev
            The command held until now [rad] (the rate bound of the first move).
        d_hat
            Estimated steering bias [rad] (0 for plain MPC).
        """
        n, big_n = self.n, self.big_n
        self._set_speeds(speeds)
        solver = self.solver
        if solver is None:  # _set_speeds always sets up the solver
            raise RuntimeError("OSQP workspace missing")
        lo, up, q = self.lower, self.upper, self.q
        lo[:n] = up[:n] = x0
        c = self.e_stack * kappa[:big_n, None] + self.b_stack * d_hat
        lo[n:n + n * big_n] = up[n:n + n * big_n] = c.ravel()
        lo[self.row_v:self.row_v + big_n] = -self.steer_max - d_hat
        up[self.row_v:self.row_v + big_n] = self.steer_max - d_hat
        q[self._x(1):self._x(big_n + 1)] = -(self.wx_stack * kappa[1:, None]).ravel()
        q[self.nx:self.nx + self.nu] = -self.r * (self.v_ss * kappa[:big_n] - d_hat)
        lo[self.row_rate] = v_prev - self.rate_step
        up[self.row_rate] = v_prev + self.rate_step
        solver.update(q=q, l=lo, u=up)
        if self._last is not None:
            solver.warm_start(x=self._shifted(self._last))
        start = time.perf_counter()
        res = solver.solve(raise_error=False)
        self.stats.times.append(time.perf_counter() - start)
        self.stats.solves += 1
        solved = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
        if not solved or res.x is None or not np.all(np.isfinite(res.x)):
            self.stats.fallbacks += 1
            return self._fallback(v_prev, d_hat)
        z = np.asarray(res.x)
        self._last = z
        if float(np.max(z[self.nx + self.nu:])) > SLACK_TOLERANCE:
            self.stats.slack_steps += 1
        u = z[self.nx:self.nx + self.nu].copy()
        # OSQP meets the bounds to eps_abs; the command itself must meet them exactly
        lo_v, up_v = -self.steer_max - d_hat, self.steer_max - d_hat
        u[0] = min(max(u[0], v_prev - self.rate_step, lo_v), v_prev + self.rate_step, up_v)
        return u

    def _shifted(self, z: FloatArray) -> FloatArray:
        n, nx, nu = self.n, self.nx, self.nu
        out = z.copy()
        out[:nx - n] = z[n:nx]
        out[nx:nx + nu - 1] = z[nx + 1:nx + nu]
        out[nx + nu:-1] = z[nx + nu + 1:]
        return out

    def _fallback(self, v_prev: float, d_hat: float) -> FloatArray:
        """Nearest feasible command to the last plan's next move (or hold ``v_prev``)."""
        want = v_prev
        if self._last is not None:
            want = float(self._last[self.nx + 1]) if self.nu > 1 else v_prev
        lo_v, up_v = -self.steer_max - d_hat, self.steer_max - d_hat
        lo = max(v_prev - self.rate_step, lo_v)
        up = min(v_prev + self.rate_step, up_v)
        if lo > up:  # the bias estimate moved the angle window past the rate window
            lo = up = lo_v if v_prev < lo_v else up_v
        self._last = None
        return np.full(self.nu, min(max(want, lo), up))


@dataclass(frozen=True)
class BiasObserver:
    """Steady-state Kalman filter on ``[x; d]`` with ``d+ = d`` and measured ``x[:4]``.

    Attributes
    ----------
    a
        State matrix of the augmented model ``[x; d]``.
    b
        Input matrix of the augmented model.
    e
        Curvature matrix of the augmented model.
    gain
        Steady-state Kalman gain.
    """

    a: FloatArray  # 6 x 6
    b: FloatArray  # 6
    e: FloatArray  # 6
    gain: FloatArray  # 6 x 4, filter (measurement-update) gain


@lru_cache(maxsize=256)
def bias_observer(params: VehicleParams, gains: OffsetFreeMPCGains, vx: float,
                  bandwidth: float) -> BiasObserver:
    """The observer of the augmented model at speed ``vx`` (DARE of the dual problem)."""
    dm = discretize(params, gains, vx, bandwidth)
    n = N_STATE
    a = np.zeros((n + 1, n + 1))
    a[:n, :n], a[:n, n], a[n, n] = dm.a, dm.b, 1.0
    b = np.concatenate([dm.b, [0.0]])
    e = np.concatenate([dm.e, [0.0]])
    c = np.zeros((4, n + 1))
    c[:, :4] = np.eye(4)
    scale = np.array([gains.max_lateral, gains.max_vy, gains.max_heading, gains.max_yaw_rate])
    meas = np.diag((gains.position_noise * scale / gains.max_lateral) ** 2)
    process = np.diag(np.concatenate([(1e-3 * scale) ** 2, [1e-8, gains.bias_noise**2]]))
    p = scipy.linalg.solve_discrete_are(a.T, c.T, process, meas)
    gain = p @ c.T @ np.linalg.inv(c @ p @ c.T + meas)
    return BiasObserver(a, b, e, gain)


class MPCController(Controller):
    """Sampled-data LTV MPC (module docstring); ``offset_free`` adds the bias observer.

    Parameters
    ----------
    gains
        The controller's gains (:class:`MPCGains`).
    params
        Vehicle parameters.
    path
        The planned path to track.
    steer_max
        Steering-angle limit [rad].
    rate_max
        Steering-rate limit [rad/s].
    bandwidth
        Bandwidth of the first-order steering servo in the prediction model [rad/s].
    """

    kind = "mpc"

    def __init__(self, gains: MPCGains, params: VehicleParams, path: LateralPath,
                 steer_max: float, rate_max: float, bandwidth: float) -> None:
        self.gains, self.params, self.path = gains, params, path
        self.qp = LateralMPC(params, gains, steer_max, rate_max, bandwidth)
        self.bandwidth = bandwidth
        self._reset()

    def _reset(self) -> None:
        self.qp.stats = SolveStats()
        self.qp._last = None
        self.command = 0.0
        self.next_sample = 0.0
        self.delta_a = 0.0
        self.estimate: FloatArray | None = None  # offset-free: predicted [x; d]

    @property
    def stats(self) -> SolveStats:
        """Solve counters and times of the current run."""
        return self.qp.stats

    def initial_state(self) -> FloatArray:
        """No continuous state; resets the held command and the counters of a new run."""
        self._reset()
        return super().initial_state()

    def _horizon(self, m: Measurement) -> tuple[FloatArray, tuple[float, ...], FloatArray]:
        """Measured error state, stage speeds and curvatures along the predicted path."""
        g = self.gains
        ts, big_n = g.sample_time, g.steps
        tj = np.arange(big_n + 1) * ts
        vx_j = np.maximum(m.vx + m.ax * tj, MIN_SPEED)
        stations = m.station + np.concatenate([[0.0], np.cumsum(vx_j[:-1] * ts)])
        _, slope, curv = self.path.evaluate(stations)
        kappa = np.asarray(curv) / (1.0 + np.asarray(slope) ** 2) ** 1.5
        y_p, slope0, _ = self.path.evaluate_at(m.station)
        measured = np.array([m.pos - y_p, m.vy, m.yaw - math.atan(slope0), m.yaw_rate])
        speeds = tuple(round(float(v), 1) for v in vx_j[:big_n])
        return measured, speeds, kappa

    def _estimate(self, measured: FloatArray, speed: float) -> tuple[FloatArray, float]:
        """``x0`` (measured states and the predicted servo angle) and no bias."""
        return np.concatenate([measured, [self.delta_a]]), 0.0

    def _advance(self, x0: FloatArray, v: float, kappa0: float, d_hat: float,
                 speed: float) -> None:
        """Propagate the internal model one sample with the command ``v``."""
        dm = discretize(self.params, self.gains, speed, self.bandwidth)
        self.delta_a = float(dm.a[4] @ x0 + dm.b[4] * (v + d_hat))

    def sample(self, t: float, m: Measurement, ref: ReferenceSample | None) -> None:
        """Solve the QP at the sample instants and hold the command in between.

        Parameters
        ----------
        t
            Time of the step [s].
        m
            Measurement at the start of the step.
        ref
            Reference sample (None for an open-loop manoeuvre).
        """
        if t < self.next_sample - 1e-9:
            return
        self.next_sample = t + self.gains.sample_time
        measured, speeds, kappa = self._horizon(m)
        x0, d_hat = self._estimate(measured, speeds[0])
        plan = self.qp.solve(x0, kappa, speeds, self.command, d_hat)
        self.command = float(plan[0])
        self._advance(x0, self.command, float(kappa[0]), d_hat, speeds[0])

    def evaluate(self, t: float, z: FloatArray, m: Measurement, ref: ReferenceSample | None
                 ) -> tuple[float, FloatArray]:
        """Steering command ``v`` [rad] and the time derivative of the controller state.

        Parameters
        ----------
        t
            Time [s].
        z
            Controller state.
        m
            Measurement of the vehicle.
        ref
            Reference sample (None for an open-loop manoeuvre).
        """
        return self.command, no_state()

    def diagnostics(self) -> dict[str, float]:
        """``mpc_solves``, ``mpc_slack_steps`` and ``mpc_fallbacks`` of the run."""
        s = self.qp.stats
        return {"mpc_solves": s.solves, "mpc_slack_steps": s.slack_steps,
                "mpc_fallbacks": s.fallbacks}


class OffsetFreeMPCController(MPCController):
    """MPC on the model with a steering-bias state estimated by a Kalman filter.

    Parameters
    ----------
    gains
        The controller's gains (:class:`OffsetFreeMPCGains`).
    params
        Vehicle parameters.
    path
        The planned path to track.
    steer_max
        Steering-angle limit [rad].
    rate_max
        Steering-rate limit [rad/s].
    bandwidth
        Bandwidth of the first-order steering servo in the prediction model [rad/s].
    """

    kind = "mpc-offset-free"
    gains: OffsetFreeMPCGains

    def _estimate(self, measured: FloatArray, speed: float) -> tuple[FloatArray, float]:
        obs = bias_observer(self.params, self.gains, speed, self.bandwidth)
        if self.estimate is None:
            self.estimate = np.concatenate([measured, [self.delta_a, 0.0]])
        est = self.estimate + obs.gain @ (measured - self.estimate[:4])
        self.estimate = est
        return est[:N_STATE], float(est[N_STATE])

    def _advance(self, x0: FloatArray, v: float, kappa0: float, d_hat: float,
                 speed: float) -> None:
        obs = bias_observer(self.params, self.gains, speed, self.bandwidth)
        est = np.concatenate([x0, [d_hat]])
        self.estimate = obs.a @ est + obs.b * v + obs.e * kappa0
        self.delta_a = float(self.estimate[4])


def _actuator(ctx: ControllerContext) -> tuple[float, float, float]:
    """Angle limit, rate limit and servo bandwidth the controller designs for."""
    lim = ctx.limits
    if lim is None:
        return ctx.params.steer_max, ctx.params.steer_rate_max, IDEAL_BANDWIDTH
    return lim.steer_max, lim.rate_max, lim.bandwidth


def build_mpc(ctx: ControllerContext) -> MPCController:
    """The ``mpc`` controller of a scenario.

    Parameters
    ----------
    ctx
        The scenario's controller context (vehicle, gains, path, limits).
    """
    return MPCController(ctx.gains, ctx.params, ctx.require_path("mpc"), *_actuator(ctx))


def build_offset_free_mpc(ctx: ControllerContext) -> OffsetFreeMPCController:
    """The ``mpc-offset-free`` controller of a scenario.

    Parameters
    ----------
    ctx
        The scenario's controller context (vehicle, gains, path, limits).
    """
    return OffsetFreeMPCController(ctx.gains, ctx.params, ctx.require_path("mpc-offset-free"),
                                   *_actuator(ctx))
