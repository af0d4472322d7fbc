"""Adaptive RBF fault-tolerant backstepping controller (eqs. 13-18, corrected).

Plant under fault (eq. 12): ``x2' = f1(x) + theta_f v + h_f`` with ``theta_f = g1 p`` and
``h_f = g1 d``. The RBF network approximates ``f1`` as ``w^T h(x)`` on the inputs
``[x2, r]`` (eq. 8-9). With ``e1 = x1 - x_d``, ``alpha = -k1 e1 + x_d'``, ``e2 = x2 - alpha``:

- control law, eq. (18) corrected with the ``-e1`` term (paper-notes section 3)::

      v = (-k2 e2 - e1 - w^T h(x) - h^ - k1 e1' + x_d'') / theta^

- adaptation, eqs. (15)-(17), with eq. (17)'s ``1/r2`` corrected to ``1/r3``::

      theta^' = Proj(e2 v / r1),   h^' = e2 / r2,   w^' = e2 h(x) / r3

- ``Proj`` keeps ``theta^`` in ``[theta_min, theta_max]`` with ``theta_min > 0``: without it
  ``theta^`` can cross zero and the loop diverges.

Then ``V' = -k1 e1^2 - k2 e2^2 + e2 eps`` with ``eps = f1 - w*^T h`` (``tests/test_lyapunov.py``):
the errors are uniformly ultimately bounded, not asymptotically zero.

**Saturation-aware adaptation** (not in the paper; ``antiwindup``). Under steering
saturation or rate limiting the laws above integrate an error the actuator cannot remove,
and the estimates wind up (paper-notes section 3). Two remedies, selectable:

- ``"sigma"``: sigma-modification (Ioannou), a leakage toward the initial estimates,
  ``theta^' = Proj(e2 v / r1) - sigma (theta^ - theta0) / r1`` (the leak acts on the
  unprojected state, outside the projection: it pulls toward ``theta0``, inside the
  bounds), ``h^' = (e2 - sigma h^) / r2``, ``w^' = (e2 h - sigma w^) / r3``: the estimates
  stay bounded whatever e2 does (``tests/test_ftc_details.py``). Holding a bias estimate
  ``h^`` then needs a standing ``e2 = sigma h^``.
- ``"auxiliary"``: an auxiliary system driven by the steering the actuator does not deliver.
  The controller runs a model of its own actuator (the known angle and rate limits and servo
  bandwidth, not the fault), ``dbar' = clip(bw (sat(v) - dbar), +-rate)``, and
  ``xi' = -k_xi xi + theta^ (dbar - v)``; the adaptation laws use ``e2 - xi`` in place of
  ``e2``, so the part of the error caused by saturation is not learned as a fault.
- ``"both"``: the two together. ``"none"``: the paper's laws.
"""

from __future__ import annotations

import functools
import math
import operator
import types
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ohmdrive.compiled import field_columns, field_values
from ohmdrive.control.base import (
    Controller,
    ControllerLaw,
    FloatArray,
    NominalDrift,
    check_preview_time,
    error_values,
    evaluate_law,
    require_reference,
    tracked_values,
)
from ohmdrive.errors import ScenarioError, require_positive
from ohmdrive.faults import SteeringLimits, actuator_rate, actuator_target
from ohmdrive.rbf import RBFNetwork, rbf_axis, rbf_grid_constants
from ohmdrive.reference import ReferenceSample
from ohmdrive.vehicle.base import M_R, Measurement


def ftc_law(nu: float, e2: float, w_dot_h: float, h_hat: float, theta_raw: float,
            theta_min: float, theta_max: float, r1: float, r2: float, r3: float
            ) -> tuple[float, float, float, float]:
    """Control law and adaptation rates (scalar kernel, shared with the batch runner).

    Returns ``(v, theta^', h^', c)`` with ``w^' = c h(x)``.

    Parameters
    ----------
    nu
        Shared part of the law ``nu`` (eq. 18, corrected).
    e2
        Second backstepping error.
    w_dot_h
        RBF network output ``w^T h(x)``.
    h_hat
        Estimate of the bias term ``h^``.
    theta_raw
        Estimate ``theta^`` before projection.
    theta_min
        Lower bound of the projection of ``theta^``.
    theta_max
        Upper bound of the projection of ``theta^``.
    r1
        Lyapunov weight of the theta estimation error (eq. 13).
    r2
        Lyapunov weight of the h estimation error.
    r3
        Lyapunov weight of the w estimation error.
    """
    theta_hat = min(max(theta_raw, theta_min), theta_max)
    v = (nu - w_dot_h - h_hat) / theta_hat  # eq. (18), corrected
    d_theta = e2 * v / r1  # eq. (15)
    if (theta_hat <= theta_min and d_theta < 0.0) or (theta_hat >= theta_max and d_theta > 0.0):
        d_theta = 0.0  # projection onto [theta_min, theta_max]
    return v, d_theta, e2 / r2, e2 / r3  # eqs. (16) and (17), corrected: 1/r3


def printed_law(nu_printed: float, e2: float, w_dot_h: float, h_hat: float,
                theta_hat: float, r1: float, r2: float) -> tuple[float, float, float, float]:
    """Eqs. (15)-(18) exactly as printed: ``(v, theta^', h^', c)`` with ``w^' = c h(x)``.

    ``nu_printed = -k2 e2 - k1 e1' + x_d''`` (eq. 18 without the ``-e1`` term), ``theta^``
    unprojected and eq. (17) with ``1/r2``. ``controller.law = "printed"``: the paper's
    laws for reproduction; docs/paper-errata.md shows where they fail.

    Parameters
    ----------
    nu_printed
        ``-k2 e2 - k1 e1' + x_d''`` (eq. 18 as printed).
    e2
        Second backstepping error.
    w_dot_h
        RBF network output ``w^T h(x)``.
    h_hat
        Estimate of the bias term ``h^``.
    theta_hat
        Estimate ``theta^`` (unprojected).
    r1
        Lyapunov weight of the theta estimation error (eq. 13).
    r2
        Lyapunov weight of the h (and, as printed, w) estimation error.
    """
    v = (nu_printed - w_dot_h - h_hat) / theta_hat  # eq. (18) as printed
    return v, e2 * v / r1, e2 / r2, e2 / r2  # eqs. (15), (16) and (17) as printed


ANTIWINDUP = ("none", "sigma", "auxiliary", "both")
LAWS = ("corrected", "printed")


@dataclass(frozen=True)
class RBFFTCGains:
    """Gains of the adaptive RBF fault-tolerant controller.

    Attributes
    ----------
    k1, k2 : float
        Backstepping gains [1/s], > 0.
    r1, r2, r3 : float
        Lyapunov weights of the theta, h and w estimation errors (eq. 13); the adaptation
        rates are their inverses. > 0.
    theta0_ratio : float
        Initial ``theta^`` as a fraction of the nominal ``g1 = Cf/m``.
    theta_min_ratio, theta_max_ratio : float
        Projection bounds of ``theta^`` as fractions of the nominal ``g1``;
        ``0 < theta_min_ratio <= theta0_ratio <= theta_max_ratio``.
    rbf_lower, rbf_upper : float
        Range of the centre grid on each RBF input (``[x2, r]``).
    rbf_points : int
        Centres per input (``rbf_points^2`` neurons).
    rbf_width : float
        Width ``b`` of every neuron.
    antiwindup : {"none", "sigma", "auxiliary", "both"}
        Saturation-aware adaptation (module docstring); ``"none"`` is the paper's.
    sigma : float
        Leakage of the sigma-modification [-], >= 0.
    aux_gain : float
        Decay rate ``k_xi`` of the auxiliary system [1/s], > 0.
    nominal_model : bool
        If true, the law subtracts the nominal model's drift ``f1_nom`` and the RBF learns
        only the model error ``f1 - f1_nom`` (not in the paper, which assumes ``f1`` unknown).
    preview_time : float
        Track a point ``preview_time * Vx`` ahead of the CG [s], >= 0 (0: the CG, as the
        paper); ``g1_nominal`` should then be the preview point's input gain.
    law : {"corrected", "printed"}
        ``"corrected"``: the laws above (module docstring). ``"printed"``: eqs. (15)-(18)
        exactly as printed (:func:`printed_law`: no ``-e1`` term, ``1/r2`` in eq. 17, no
        projection of ``theta^``); needs ``antiwindup = "none"``.
    """

    k1: float = 5.0
    k2: float = 10.0
    r1: float = 1e-2
    r2: float = 2e-3
    r3: float = 2e-3
    theta0_ratio: float = 1.0
    theta_min_ratio: float = 0.1
    theta_max_ratio: float = 2.0
    rbf_lower: float = -6.0
    rbf_upper: float = 6.0
    rbf_points: int = 7
    rbf_width: float = 2.0
    antiwindup: str = "none"
    sigma: float = 0.05
    aux_gain: float = 10.0
    nominal_model: bool = False
    preview_time: float = 0.0
    law: str = "corrected"

    def __post_init__(self) -> None:
        require_positive(self, "k1", "k2", "r1", "r2", "r3", "theta0_ratio", "theta_min_ratio",
                         "theta_max_ratio", "rbf_width")
        if not self.theta_min_ratio <= self.theta0_ratio <= self.theta_max_ratio:
            raise ScenarioError(
                "need theta_min_ratio <= theta0_ratio <= theta_max_ratio, got "
                f"{self.theta_min_ratio} <= {self.theta0_ratio} <= {self.theta_max_ratio}",
                key="theta0_ratio",
            )
        if isinstance(self.rbf_points, bool) or not isinstance(self.rbf_points, int):
            raise ScenarioError(f"must be an integer, got {self.rbf_points!r}",
                                key="rbf_points")
        if self.rbf_points < 1:
            raise ScenarioError(f"must be >= 1, got {self.rbf_points}", key="rbf_points")
        check_preview_time(self.preview_time)
        if self.antiwindup not in ANTIWINDUP:
            raise ScenarioError(f"must be one of {', '.join(map(repr, ANTIWINDUP))}, got "
                                f"{self.antiwindup!r}", key="antiwindup")
        if self.law not in LAWS:
            raise ScenarioError(f"must be one of {', '.join(map(repr, LAWS))}, got "
                                f"{self.law!r}", key="law")
        if self.law == "printed" and self.antiwindup != "none":
            raise ScenarioError("the printed laws (law = 'printed') have no saturation-aware "
                                f"adaptation: needs antiwindup = 'none', got {self.antiwindup!r}",
                                key="antiwindup")
        if not math.isfinite(self.sigma) or self.sigma < 0:
            raise ScenarioError(f"must be finite and >= 0, got {self.sigma!r}", key="sigma")
        if not math.isfinite(self.aux_gain) or self.aux_gain <= 0:
            raise ScenarioError(f"must be finite and > 0, got {self.aux_gain!r}",
                                key="aux_gain")

    @property
    def uses_sigma(self) -> bool:
        """Whether sigma-modification is on."""
        return self.antiwindup in ("sigma", "both")

    @property
    def uses_auxiliary(self) -> bool:
        """Whether the auxiliary anti-windup system is on."""
        return self.antiwindup in ("auxiliary", "both")

    def network(self) -> RBFNetwork:
        """The RBF layer these gains describe."""
        return RBFNetwork.grid(self.rbf_lower, self.rbf_upper, self.rbf_points, self.rbf_width)


@dataclass(frozen=True)
class RBFFTCParams:
    """The packed parameters of :func:`rbf_ftc_law` (one column per field, in order).

    Attributes
    ----------
    k1, k2, r1, r2, r3 : float
        As :class:`RBFFTCGains`.
    theta_min, theta_max, theta0 : float
        Projection bounds and initial value of ``theta^`` [m/(s^2 rad)].
    rbf_lower, rbf_upper, rbf_points, rbf_width : float
        The RBF grid (``rbf_points`` centres per input).
    rbf_step, rbf_inv_two_b2, rbf_ratio : float
        Its constants (:func:`~ohmdrive.rbf.rbf_grid_constants`).
    sigma : float
        Leakage of the sigma-modification (0: off).
    aux : float
        1 with the auxiliary anti-windup system, else 0.
    aux_gain : float
        Its decay rate [1/s].
    steer_max, rate_max, bandwidth : float
        The actuator model of the auxiliary system (NaN without it).
    nominal_model : float
        1 if the law subtracts the nominal drift, else 0.
    preview_time : float
        Preview time of the tracked point [s].
    printed : float
        1 for the laws as printed (:func:`printed_law`), else 0.
    """

    k1: float
    k2: float
    r1: float
    r2: float
    r3: float
    theta_min: float
    theta_max: float
    theta0: float
    rbf_lower: float
    rbf_upper: float
    rbf_points: float
    rbf_width: float
    rbf_step: float
    rbf_inv_two_b2: float
    rbf_ratio: float
    sigma: float
    aux: float
    aux_gain: float
    steer_max: float
    rate_max: float
    bandwidth: float
    nominal_model: float
    preview_time: float
    printed: float


_C = field_columns(RBFFTCParams)
(C_K1, C_K2, C_R1, C_R2, C_R3, C_THMIN, C_THMAX, C_TH0, C_LO, C_HI, C_PTS, C_WIDTH, C_STEP,
 C_INV, C_RATIO, C_SIGMA, C_AUX, C_AUXGAIN, C_SMAX, C_RMAX, C_BW, C_NOMINAL, C_PREVIEW,
 C_PRINTED) = (_C[f.name] for f in fields(RBFFTCParams))

#: The grid size of the compiled law: 0 reads it from the packed parameters (the law as
#: written, compiled directly). The leaf both runners run
#: (:attr:`RBFFaultTolerantController.leaf`) is a copy with it set (:func:`grid_law`), so
#: that Numba unrolls the ``n x n`` loops: the same operations in the same order, the same
#: numbers, and with the grid constants packed about 30 % less time per call
#: (``benchmarks/bench_leaves.py``; docs/sweep.md).
RBF_POINTS = 0


def rbf_ftc_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any, path: Any,
                dz: Any, work: Any) -> float:
    """The adaptive RBF fault-tolerant law with its adaptation (module docstring; a
    :data:`~ohmdrive.control.base.ControllerLaw`).

    States from ``z[ic]``: ``theta^``, ``h^``, the ``n^2`` weights ``w_{i n + k}`` (``i``
    on the ``x2`` axis, ``k`` on the ``r`` axis of the grid), then the auxiliary system's
    ``delta_model`` and ``xi`` if it is on.

    Parameters
    ----------
    t
        Time [s].
    z
        Augmented state.
    ic
        Index of ``theta^`` in ``z``.
    m
        Measurement array.
    ref
        Reference array.
    nom
        Nominal ``(f1, g1, f2, g2)``.
    p
        :class:`RBFFTCParams` columns.
    path
        Packed path (unused).
    dz
        Derivative of the augmented state.
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    pos, vel, rp, rv, ra, f1, _g = tracked_values(m, ref, nom, p[C_PREVIEW])
    e1, e2, nu = error_values(pos, vel, rp, rv, ra, p[C_K1], p[C_K2])
    if p[C_NOMINAL] != 0.0:
        nu = nu - f1
    n = RBF_POINTS if RBF_POINTS > 0 else int(p[C_PTS])
    iw = ic + 2
    nw = n * n
    gx = work[:n]
    gy = work[n:2 * n]
    lo, hi, step, inv, ratio = p[C_LO], p[C_HI], p[C_STEP], p[C_INV], p[C_RATIO]
    rbf_axis(vel, lo, hi, step, n, inv, ratio, gx)  # eq. (8) on the inputs [x2, r]
    rbf_axis(m[M_R], lo, hi, step, n, inv, ratio, gy)
    w_dot_h = 0.0
    for i in range(n):
        row = 0.0
        for k in range(n):
            row += z[iw + i * n + k] * gy[k]
        w_dot_h += gx[i] * row
    theta_raw, h_hat = z[ic], z[ic + 1]
    r1, r2, r3 = p[C_R1], p[C_R2], p[C_R3]
    tmin, tmax = p[C_THMIN], p[C_THMAX]
    aux = p[C_AUX] != 0.0
    if p[C_PRINTED] != 0.0:
        v, d_theta, d_h, c_w = printed_law(nu + e1, e2, w_dot_h, h_hat, theta_raw, r1, r2)
    else:
        v, d_theta, d_h, c_w = ftc_law(nu, e2, w_dot_h, h_hat, theta_raw, tmin, tmax, r1, r2,
                                       r3)
        if aux:  # adapt on e2 - xi: the error the actuator could have removed
            _v, d_theta, d_h, c_w = ftc_law(nu, e2 - z[iw + nw + 1], w_dot_h, h_hat,
                                            theta_raw, tmin, tmax, r1, r2, r3)
    sigma = p[C_SIGMA]
    leak = sigma / r3
    for i in range(n):
        for k in range(n):
            j = iw + i * n + k
            dz[j] = c_w * (gx[i] * gy[k])
            if sigma != 0.0:
                dz[j] -= leak * z[j]
    dz[ic], dz[ic + 1] = d_theta, d_h
    if sigma != 0.0:
        dz[ic] -= sigma * (theta_raw - p[C_TH0]) / r1
        dz[ic + 1] -= sigma * h_hat / r2
    if aux:  # the auxiliary system
        d_model, xi = z[iw + nw], z[iw + nw + 1]
        target = actuator_target(v, 1.0, 0.0, p[C_SMAX])
        dz[iw + nw] = actuator_rate(target, d_model, p[C_BW], p[C_RMAX])
        theta_hat = min(max(theta_raw, tmin), tmax)
        dz[iw + nw + 1] = -p[C_AUXGAIN] * xi + theta_hat * (d_model - v)
    return v


@functools.cache
def grid_law(law: ControllerLaw, points: int) -> ControllerLaw:
    """A copy of the compiled law ``law`` (:func:`rbf_ftc_law`, or a variant of it) with
    :data:`RBF_POINTS` bound to ``points``.

    The copy's globals are a snapshot of ``law``'s module at the first call for these
    arguments (as :func:`~ohmdrive.compiled.compiled` freezes callees): patch the law
    itself, not its module, to run a variant. The cache is unbounded on purpose: kernels
    and compiled leaves are keyed on the function object, so a dropped copy would be
    compiled again and split groups of equal scenarios.

    Parameters
    ----------
    law
        The law (a plain function reading the global ``RBF_POINTS``).
    points
        Centres per input of the RBF grid.
    """
    if not isinstance(law, types.FunctionType):
        raise TypeError(f"not a plain function: {law!r}")
    points = operator.index(points)  # 7.0 or True would hash as 7 or 1 and be baked in
    copy = types.FunctionType(law.__code__, {**law.__globals__, "RBF_POINTS": points},
                              law.__name__, law.__defaults__, law.__closure__)
    copy.__module__, copy.__qualname__ = law.__module__, law.__qualname__
    return copy


@functools.lru_cache(maxsize=16)
def _network(lower: float, upper: float, points: int, width: float) -> RBFNetwork:
    """The RBF layer of :meth:`RBFFTCGains.network`, built once per grid (a network is
    immutable: frozen, its arrays read-only), so every controller of those gains shares it."""
    return RBFNetwork.grid(lower, upper, points, width)


@functools.lru_cache(maxsize=16)
def _state_names(n_w: int, aux: bool) -> tuple[str, ...]:
    """The controller's state names: ``theta_hat``, ``h_hat``, the weights ``w0 ..``, then
    the auxiliary system's ``delta_model`` and ``xi`` if it is on."""
    return ("theta_hat", "h_hat", *(f"w{j}" for j in range(n_w)),
            *(("delta_model", "xi") if aux else ()))


class RBFFaultTolerantController(Controller):
    """Adaptive RBF backstepping that estimates ``theta_f``, ``h_f`` and the RBF weights.

    Parameters
    ----------
    gains
        Controller gains.
    g1_nominal
        Nominal input gain ``Cf/m`` [m/(s^2 rad)], used only to scale ``theta^``'s initial
        value and bounds.
    actuator
        The limits of the steering actuator as specified by its maker (not the fault): the
        auxiliary anti-windup system's model. ``None``: an unlimited actuator.
    nominal, yaw_nominal
        The plant model's nominal drifts ``m -> (f1, g1)`` of ``x2'`` and ``(f2, g2)`` of
        ``r'``: needed with ``nominal_model`` (the yaw drift only with a preview point, whose
        drift :func:`~ohmdrive.control.base.tracked_output` combines from both).
    """

    kind = "rbf-ftc"
    law = staticmethod(rbf_ftc_law)
    estimate_states = ("h_hat", "w*")

    def __init__(self, gains: RBFFTCGains, g1_nominal: float,
                 actuator: SteeringLimits | None = None,
                 nominal: NominalDrift | None = None,
                 yaw_nominal: NominalDrift | None = None) -> None:
        if gains.nominal_model and (nominal is None or (gains.preview_time > 0
                                                        and yaw_nominal is None)):
            raise ScenarioError("nominal_model needs the nominal drifts of the plant model",
                                key="controller.nominal_model")
        self.nominal = nominal if gains.nominal_model else None
        self.yaw_nominal = yaw_nominal
        self.gains = gains
        self.preview_time = gains.preview_time
        self.net = _network(gains.rbf_lower, gains.rbf_upper, gains.rbf_points,
                            gains.rbf_width)
        self.theta_min = gains.theta_min_ratio * g1_nominal
        self.theta_max = gains.theta_max_ratio * g1_nominal
        self.theta0 = gains.theta0_ratio * g1_nominal
        self.actuator = actuator if gains.uses_auxiliary else None
        self.aux = self.actuator is not None
        self.n_w = self.net.size
        self.state_names = _state_names(self.n_w, self.aux)

    def initial_state(self) -> FloatArray:
        z = np.zeros(len(self.state_names))
        z[0] = self.theta0
        return z

    def features(self, m: Measurement) -> FloatArray:
        """RBF inputs ``[x2, r]`` and hidden-layer outputs ``h(x)`` (eq. 8).

        Parameters
        ----------
        m
            Measurement of the (tracked) output.
        """
        return self.net.activations(np.array([m.vel, m.yaw_rate]))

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
        return evaluate_law(self, t, z, m, require_reference(ref, self.kind), self.nominal,
                            self.yaw_nominal)

    @property
    def leaf(self) -> ControllerLaw | None:
        """:attr:`law` with this grid size as a compile-time constant (:data:`RBF_POINTS`)."""
        law = type(self).law
        return None if law is None else grid_law(law, self.gains.rbf_points)

    @property
    def work_size(self) -> int:
        """The two axes of RBF factors (:func:`~ohmdrive.rbf.rbf_axis`)."""
        return 2 * self.gains.rbf_points

    def packed(self) -> FloatArray:
        """The :class:`RBFFTCParams` of these gains, bounds and actuator model."""
        return np.array(_packed_row(self.gains, self.theta_min, self.theta_max, self.theta0,
                                    self.actuator, self.nominal is not None), dtype=np.float64)


@functools.lru_cache(maxsize=64)
def _packed_row(g: RBFFTCGains, theta_min: float, theta_max: float, theta0: float,
                lim: SteeringLimits | None, nominal: bool) -> tuple[float, ...]:
    """The :class:`RBFFTCParams` columns of :meth:`RBFFaultTolerantController.packed` (built
    once per distinct controller: a batch's thousands of runs share a few)."""
    nan = math.nan
    return field_values(RBFFTCParams(
        g.k1, g.k2, g.r1, g.r2, g.r3, theta_min, theta_max, theta0,
        g.rbf_lower, g.rbf_upper, float(g.rbf_points), g.rbf_width,
        *rbf_grid_constants(g.rbf_lower, g.rbf_upper, g.rbf_points, g.rbf_width),
        g.sigma if g.uses_sigma else 0.0, float(lim is not None), g.aux_gain,
        lim.steer_max if lim else nan, lim.rate_max if lim else nan,
        lim.bandwidth if lim else nan, float(nominal), g.preview_time,
        float(g.law == "printed")))
