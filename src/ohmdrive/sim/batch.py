"""Batched simulation: many scenarios integrated by one compiled kernel, metrics online.

:func:`simulate_batch` takes validated :class:`~ohmdrive.scenario.Scenario` objects that may
differ in any numeric value (the faults, speed, gains, reference amplitude and
frequency, vehicle parameters, actuator limits, settle time, start mode) and integrates them
with the RK4 stage structure of :func:`ohmdrive.sim.simulate` (the controller evaluated at
every stage), from the same scalar leaf kernels (:mod:`ohmdrive.sim._batch_kernel`),
the fault kernels of :mod:`ohmdrive.faults.effect` included: every fault kind runs
(sensor faults on ideal sensors; noisy or delayed ``[sensors]`` are refused). Scenarios
are grouped by structure (plant model, controller kind, limits on/off, RBF grid size,
step count, dt); each group runs in one kernel, split over threads (the kernel releases the
GIL).

No trace is kept unless asked for: the metrics of :func:`ohmdrive.metrics.compute_metrics`
are accumulated as the integration runs, with the failure checks of :class:`FailureBounds`.
Supported: ``paper`` and ``bicycle`` plants, ``backstepping`` and ``rbf-ftc`` controllers,
the ``sine`` reference at constant speed. A ``lane-change`` or ``step-steer`` reference, or
a ``vx_profile``, is refused with a :class:`~ohmdrive.errors.ScenarioError`.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.control import BacksteppingGains, RBFFTCGains
from ohmdrive.errors import ScenarioError
from ohmdrive.faults import ActuatorFaultKind, SensorFaultKind
from ohmdrive.faults.effect import (
    INACTIVE_ACTUATOR_ROW,
    INACTIVE_SENSOR_ROW,
    N_ACTUATOR_COLUMNS,
    N_SENSOR_COLUMNS,
    pack,
)
from ohmdrive.reference import SineReference
from ohmdrive.scenario import Scenario
from ohmdrive.sim import _batch_kernel as K
from ohmdrive.sim.simulate import check_grid
from ohmdrive.vehicle import BicycleModel, PaperModel

if TYPE_CHECKING:
    import pandas as pd

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

BATCH_METRICS: tuple[str, ...] = K.OUT_NAMES[:-1]
"""Per-run metrics: those of :data:`ohmdrive.metrics.METRIC_NAMES`, then the final adaptive
estimates ``theta_hat_end`` and ``h_hat_end`` (NaN for backstepping)."""

FAILURE_BITS: tuple[tuple[int, str], ...] = (
    (K.FAIL_DIVERGED, "diverged"), (K.FAIL_LEFT_LANE, "left-lane"),
    (K.FAIL_ESTIMATES, "estimates"),
)


@dataclass(frozen=True)
class FailureBounds:
    """When a run counts as failed.

    Attributes
    ----------
    error_bound : float
        ``diverged``: the tracking error is not finite or exceeds this [m] at any sample
        (the run is stopped there and its metrics are NaN). Default 50 m.
    lane_bound : float
        ``left-lane``: ``|e| >`` this [m] at a sample after the settle time. Default 1 m.
    estimate_bound : float
        ``estimates``: ``|h^|`` or any ``|w^_j|`` exceeds this [m/s^2] (rbf-ftc only;
        ``theta^`` is kept in its bounds by projection). Default 1000 m/s^2, about ten
        times the largest estimate of the paper's fault scenario (83 m/s^2).
    """

    error_bound: float = 50.0
    lane_bound: float = 1.0
    estimate_bound: float = 1000.0

    def __post_init__(self) -> None:
        for key in ("error_bound", "lane_bound", "estimate_bound"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value) or value <= 0:
                raise ScenarioError(f"must be a finite number > 0, got {value!r}", key=key)

    def as_array(self) -> FloatArray:
        """The bounds vector of the kernel."""
        return np.array([self.error_bound, self.lane_bound, self.estimate_bound])


def failure_reason(bits: int) -> str:
    """The failure bits of a run as text: ``""``, ``"left-lane"``, ``"diverged+estimates"``.

    Parameters
    ----------
    bits
        Failure bits of a run (``status`` of :class:`BatchResult`).
    """
    return "+".join(name for bit, name in FAILURE_BITS if bits & bit)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Metrics, failures and the requested traces of a batch, in the input order.

    Attributes
    ----------
    metrics : dict of str to ndarray
        :data:`BATCH_METRICS`, one value per scenario; NaN where the metric does not apply
        (``rms_error_after_fault`` without a fault) or the run diverged.
    status : ndarray of int
        Failure bits (see :func:`failure_reason`).
    fail_time : ndarray
        Time of the first failure [s] (NaN if none).
    traces : dict of int to DataFrame
        Decimated traces of the requested scenarios (by input index): ``t``, ``y_ref``,
        ``y_ref_dot``, ``y_ref_ddot``, ``y``, ``y_dot``, ``delta_cmd``, ``delta``,
        ``error``, then the augmented state as ``state.<name>`` (the names of
        :attr:`ohmdrive.sim.ClosedLoop.state_names`). Rows after a divergence are NaN.
    """

    metrics: dict[str, FloatArray]
    status: IntArray
    fail_time: FloatArray
    traces: dict[int, pd.DataFrame] = field(default_factory=dict)

    @property
    def failed(self) -> NDArray[np.bool_]:
        """Whether each run failed."""
        out: NDArray[np.bool_] = self.status != 0
        return out

    def reasons(self) -> list[str]:
        """The failure reason of each run (``""`` if it did not fail)."""
        return [failure_reason(int(b)) for b in self.status]


@dataclass(frozen=True)
class _Packed:
    key: tuple[int, int, bool, int, bool, int, float]  # model, ctrl, limits, npts, sensing,
    # steps, dt
    row: FloatArray
    state_names: tuple[str, ...]
    faults: tuple[tuple[float, ...], ...]  # packed ActuatorEffect rows
    sensor_faults: tuple[tuple[float, ...], ...]  # packed SensorEffect rows


def _pack(s: Scenario) -> _Packed:
    """Kernel structure and parameter row of one scenario (refusing what it cannot run)."""
    where = s.source
    if s.model not in ("paper", "bicycle"):
        raise ScenarioError(f"the batch runner supports the paper and bicycle models, not "
                            f"{s.model!r}", key="vehicle.model", file=where)
    sensors = getattr(s, "sensors", None)
    if sensors is not None and not sensors.ideal:
        raise ScenarioError("the batch runner supports ideal sensors only", key="sensors",
                            file=where)
    if not isinstance(s.reference, SineReference):
        raise ScenarioError("the batch runner supports the sine reference only (use "
                            "`ohmdrive simulate` for lane changes and open-loop manoeuvres)",
                            key="reference.kind", file=where)
    if not s.speed.is_constant:
        raise ScenarioError("the batch runner supports a constant speed only",
                            key="vehicle.vx_profile", file=where)
    vx = s.speed.speeds[0]
    amp, om = s.reference.amplitude, s.reference.omega
    on_ref = s.start == "on-reference"
    if s.model == "bicycle" and on_ref and abs(amp * om) >= vx:
        raise ScenarioError(f"the initial lateral rate {amp * om:g} m/s is not reachable at "
                            f"vx = {vx:g} m/s (start = on-reference)",
                            key="reference.amplitude", file=where)
    v: dict[str, float] = {name: 0.0 for name in K.PARAM_NAMES}
    pr = s.params
    v.update(m=pr.m, iz=pr.iz, cf=pr.cf, cr=pr.cr, lf=pr.lf, lr=pr.lr, vx=vx, amplitude=amp,
             omega=om, settle_time=s.settle_time, on_reference=float(on_ref))
    faults = tuple(f for f in s.all_faults if isinstance(f, ActuatorFaultKind))
    sensing = tuple(f for f in s.all_faults if isinstance(f, SensorFaultKind))
    onsets = [f.t for f in (*faults, *sensing) if not f.is_null]
    v.update(fault_t=min(onsets) if onsets else 0.0, has_fault=float(bool(onsets)))
    if s.limits is not None:
        v.update(steer_max=s.limits.steer_max, rate_max=s.limits.rate_max,
                 bandwidth=s.limits.bandwidth)
    g = s.gains
    npts = 1
    plant = PaperModel if s.model == "paper" else BicycleModel
    names = [*plant.state_names, *(("delta",) if s.limits is not None else ())]
    for key, plain in (("preview_time", 0.0), ("nominal_model", False), ("antiwindup", "none"),
                       ("law", "corrected")):
        if getattr(g, key, plain) != plain:
            raise ScenarioError(f"the batch runner supports only {key} = {plain!r}",
                                key=f"controller.{key}", file=where)
    if isinstance(g, RBFFTCGains):
        ctrl = K.CTRL_RBF_FTC
        npts = g.rbf_points
        v.update(k1=g.k1, k2=g.k2, r1=g.r1, r2=g.r2, r3=g.r3, theta0_ratio=g.theta0_ratio,
                 theta_min_ratio=g.theta_min_ratio, theta_max_ratio=g.theta_max_ratio,
                 rbf_lower=g.rbf_lower, rbf_upper=g.rbf_upper, rbf_width=g.rbf_width)
        names += ["theta_hat", "h_hat", *(f"w{j}" for j in range(npts * npts))]
    elif isinstance(g, BacksteppingGains):
        ctrl = K.CTRL_BACKSTEPPING
        v.update(k1=g.k1, k2=g.k2)
    else:
        raise ScenarioError(f"the batch runner does not support controller {s.controller!r}",
                            key="controller.kind", file=where)
    model = K.MODEL_PAPER if s.model == "paper" else K.MODEL_BICYCLE
    steps = check_grid(s.duration, s.dt)
    row = np.array([v[name] for name in K.PARAM_NAMES])
    structure = (model, ctrl, s.limits is not None, npts, bool(sensing), steps, s.dt)
    return _Packed(structure, row, tuple(names),
                   tuple(f.effect().row() for f in faults),
                   tuple(f.effect().row() for f in sensing))


def check_batchable(scenario: Scenario) -> None:
    """Raise the :class:`ScenarioError` :func:`simulate_batch` would raise for ``scenario``.

    Parameters
    ----------
    scenario
        The scenario.
    """
    _pack(scenario)


def default_threads() -> int:
    """Threads to use: the CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def warm_up(model: str = "paper", controller: str = "rbf-ftc", limits: bool = False,
            rbf_points: int = 7) -> None:
    """Compile (or load from Numba's cache) the kernel of one structure, running 1 step.

    Parameters
    ----------
    model
        ``"paper"`` or a model with a global pose (the bicycle kernel).
    controller
        ``"rbf-ftc"`` or ``"backstepping"``.
    limits
        Whether the actuator has limits.
    rbf_points
        RBF centres per input of rbf-ftc.
    """
    kernel = K.batch_kernel(K.MODEL_PAPER if model == "paper" else K.MODEL_BICYCLE,
                            K.CTRL_RBF_FTC if controller == "rbf-ftc" else K.CTRL_BACKSTEPPING,
                            limits, rbf_points)
    params = np.zeros((1, len(K.PARAM_NAMES)))
    for name, value in (("m", 1.0), ("iz", 1.0), ("cf", 1.0), ("cr", 1.0), ("lf", 1.0),
                        ("lr", 1.0), ("vx", 10.0), ("omega", 1.0), ("k1", 1.0), ("k2", 1.0),
                        ("r1", 1.0), ("r2", 1.0), ("r3", 1.0), ("theta0_ratio", 1.0),
                        ("theta_min_ratio", 0.5), ("theta_max_ratio", 2.0),
                        ("rbf_lower", -1.0), ("rbf_upper", 1.0), ("rbf_width", 1.0),
                        ("steer_max", 1.0), ("rate_max", 1.0), ("bandwidth", 1.0)):
        params[0, K.PARAM_NAMES.index(name)] = value
    faults = np.array([[INACTIVE_ACTUATOR_ROW]])
    sensing = np.array([[INACTIVE_SENSOR_ROW]])
    kernel(1, 1e-3, params, faults, sensing, FailureBounds().as_array(),
           np.full(1, -1, np.int64), 1,
           np.zeros((1, 1, 1)), np.zeros((1, len(K.OUT_NAMES))), np.zeros(1, np.int64))


def simulate_batch(scenarios: Sequence[Scenario], *, bounds: FailureBounds | None = None,
                   traces: Sequence[int] = (), trace_every: int = 1,
                   threads: int | None = None) -> BatchResult:
    """Integrate many scenarios together; metrics online, traces only on request.

    Parameters
    ----------
    scenarios
        Validated scenarios (sine reference, constant speed).
    bounds
        Failure criteria (default :class:`FailureBounds`).
    traces
        Indices into ``scenarios`` whose traces to keep.
    trace_every
        Keep every ``trace_every``-th sample of those traces (``t = 0`` always kept).
    threads
        Worker threads (default: the CPUs available).

    Returns
    -------
    BatchResult
        In the order of ``scenarios``.

    Raises
    ------
    ScenarioError
        For a scenario the batch runner does not support.
    """
    import pandas as pd

    if trace_every < 1:
        raise ScenarioError(f"must be >= 1, got {trace_every}", key="trace_every")
    n = len(scenarios)
    bvec = (bounds or FailureBounds()).as_array()
    packed = [_pack(s) for s in scenarios]
    out = np.full((n, len(K.OUT_NAMES)), np.nan)
    status = np.zeros(n, np.int64)
    wanted = sorted(set(int(i) for i in traces))
    for i in wanted:
        if not 0 <= i < n:
            raise ScenarioError(f"scenario {i} does not exist (0..{n - 1})", key="traces")
    groups: dict[tuple[int, int, bool, int, bool, int, float], list[int]] = {}
    for i, pk in enumerate(packed):
        groups.setdefault(pk.key, []).append(i)
    n_threads = threads or default_threads()
    result_traces: dict[int, pd.DataFrame] = {}
    with ThreadPoolExecutor(max_workers=n_threads) as pool:
        for key, idx in groups.items():
            model, ctrl, limits, npts, sensing_on, steps, dt = key
            kernel = K.batch_kernel(model, ctrl, limits, npts, sensing_on)
            sel = np.array(idx)
            params = np.ascontiguousarray(np.stack([packed[i].row for i in idx]))
            n_rows = max(1, max(len(packed[i].faults) for i in idx))
            faults = np.stack([pack(packed[i].faults, N_ACTUATOR_COLUMNS, n_rows,
                                    INACTIVE_ACTUATOR_ROW) for i in idx])
            n_rows = max(1, max(len(packed[i].sensor_faults) for i in idx))
            sensing = np.stack([pack(packed[i].sensor_faults, N_SENSOR_COLUMNS, n_rows,
                                     INACTIVE_SENSOR_ROW) for i in idx])
            gout = np.full((len(idx), len(K.OUT_NAMES)), np.nan)
            gstat = np.zeros(len(idx), np.int64)
            slots = np.full(len(idx), -1, np.int64)
            mine = [i for i in wanted if i in set(idx)]
            for s_, i in enumerate(mine):
                slots[idx.index(i)] = s_
            n_state = len(packed[idx[0]].state_names)
            n_samples = steps // trace_every + 1
            tr = np.full((max(len(mine), 1), n_samples if mine else 1,
                          K.N_TRACE_FIXED + n_state if mine else 1), np.nan)
            # Interleaved blocks balance the load (diverged runs stop early).
            n_blocks = min(len(idx), 4 * n_threads)
            edges = np.linspace(0, len(idx), n_blocks + 1).astype(int)
            jobs = [pool.submit(kernel, steps, dt, params[a:b], faults[a:b], sensing[a:b], bvec,
                                slots[a:b], trace_every, tr, gout[a:b], gstat[a:b])
                    for a, b in itertools.pairwise(edges) if b > a]
            for job in jobs:
                job.result()
            out[sel] = gout
            status[sel] = gstat
            for s_, i in enumerate(mine):
                names = [*K.TRACE_NAMES, *(f"state.{nm}" for nm in packed[i].state_names)]
                df = pd.DataFrame(tr[s_], columns=names)
                df.insert(K.N_TRACE_FIXED, "error", df["y"] - df["y_ref"])
                result_traces[i] = df
    metrics = {name: out[:, j] for j, name in enumerate(BATCH_METRICS)}
    return BatchResult(metrics=metrics, status=status, fail_time=out[:, K.O_FAIL_T],
                       traces=result_traces)


def closed_loop_state_names(scenario: Scenario) -> tuple[str, ...]:
    """Names of the augmented state of ``scenario`` in the batch runner's traces.

    Parameters
    ----------
    scenario
        The scenario.
    """
    return _pack(scenario).state_names


def describe_structure(scenario: Scenario) -> dict[str, Any]:
    """The structure key of a scenario (what must match to share a kernel call).

    Parameters
    ----------
    scenario
        The scenario.
    """
    _model, _ctrl, limits, npts, sensing, steps, dt = _pack(scenario).key
    return {"model": scenario.model, "controller": scenario.controller, "limits": limits,
            "rbf_points": npts, "sensor_faults": sensing, "steps": steps, "dt": dt}
