"""Batched simulation: many scenarios integrated by one compiled kernel, metrics online.

:func:`simulate_batch` takes validated :class:`~ohmdrive.scenario.Scenario` objects, builds
each one's closed loop exactly as :func:`ohmdrive.sim.simulate` runs it
(:func:`~ohmdrive.scenario.build_closed_loop`), and packs what its components define: the
vehicle model's, controller's and reference's compiled leaves and parameters, the planned
path, the speed profile, the actuator limits and fault rows, the sensors' noise (drawn from
the scenario's seed, as ``simulate`` draws it), bias and delay, the sensor-fault rows and
the initial state. Scenarios with the same structure (the same leaves and state sizes,
:class:`~ohmdrive.sim.compose.Structure`) and grid share one kernel composed from those
leaves (:mod:`ohmdrive.sim.compose`), split over threads (the kernel releases the GIL).

Every plant, actuator, sensor set, fault kind, reference and speed profile runs, and every
controller with a compiled law: all but the MPC baselines, whose QP is solved by OSQP at
each sample (they stay single-run; :func:`check_batchable` says so). A ``[diagnosis]``
scenario carries the fault monitor's compiled leaves (:mod:`ohmdrive.diagnosis.leaves`,
the ones ``simulate``'s :class:`~ohmdrive.diagnosis.online.OnlineMonitor` runs) in its
kernel, reconfiguration included; its report is in the metrics.

No trace is kept unless asked for: the metrics of :func:`ohmdrive.metrics.compute_metrics`
are accumulated as the integration runs, with the failure checks of :class:`FailureBounds`.
"""

from __future__ import annotations

import fnmatch
import functools
import itertools
import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.compiled import compiled, field_values
from ohmdrive.diagnosis.leaves import (
    monitor_end,
    monitor_report,
    monitor_stage,
    no_monitor,
    no_monitor_end,
)
from ohmdrive.diagnosis.packing import initial_state, label_of, pack_monitor
from ohmdrive.diagnosis.run import plant_of, speed_range
from ohmdrive.errors import ScenarioError
from ohmdrive.faults.effect import INACTIVE_ACTUATOR_ROW, INACTIVE_SENSOR_ROW, N_SENSOR_COLUMNS
from ohmdrive.reference import PathReference
from ohmdrive.scenario import Scenario, build_closed_loop_with_state
from ohmdrive.sensors import (
    N_CHANNELS,
    Sensors,
    draw_noise,
    faulted_channels,
    noisy,
    sensor_bias,
    sensor_fault_rows,
    sensor_lag,
)
from ohmdrive.sim import compose as C
from ohmdrive.sim import layout as L
from ohmdrive.sim.result import SimulationResult
from ohmdrive.sim.simulate import (
    DIVERGENCE_BOUND,
    MAX_TRACE_BYTES,
    ClosedLoop,
    SensorRecord,
    assemble_result,
    check_grid,
)

if TYPE_CHECKING:
    import pandas as pd

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

BATCH_METRICS: tuple[str, ...] = L.OUT_NAMES[:L.O_FAIL_T]
"""Per-run metrics: those of :data:`ohmdrive.metrics.METRIC_NAMES`, the largest error after
the fault, then the final adaptive estimates ``theta_hat_end`` and ``h_hat_end`` (NaN for a
controller without them)."""

DIAGNOSIS_METRICS: tuple[str, ...] = L.DIAGNOSIS_NAMES
"""The fault monitor's metrics (``[diagnosis]``, NaN without it): ``detected_at`` [s],
``isolated`` (a code: :meth:`BatchResult.isolated` gives the labels), ``false_alarms`` and
``detection_delay`` [s], as ``metrics.json``'s ``diagnosis`` entry (NaN for None)."""

FAILURE_BITS: tuple[tuple[int, str], ...] = (
    (L.FAIL_DIVERGED, "diverged"), (L.FAIL_LEFT_LANE, "left-lane"),
    (L.FAIL_ESTIMATES, "estimates"),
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
    r"""Metrics, failures and the requested traces of a batch, in the input order.

    Attributes
    ----------
    metrics : dict of str to ndarray
        :data:`BATCH_METRICS`, one value per scenario; NaN where the metric does not apply
        (``rms_error_after_fault`` without a fault) or the run diverged; then
        :data:`DIAGNOSIS_METRICS` (NaN without ``[diagnosis]``; a diverged run's report
        covers its steps up to the divergence).
    status : ndarray of int
        Failure bits (see :func:`failure_reason`).
    fail_time : ndarray
        Time of the first failure [s] (NaN if none).
    traces : dict of int to DataFrame
        Decimated traces of the requested scenarios (by input index): the columns of
        :data:`~ohmdrive.sim.layout.TRACE_NAMES` (``t``, ``y_ref``, ``y_ref_dot``,
        ``y_ref_ddot``, ``y``, ``y_dot``, ``delta_cmd``, ``delta``, ``vx``,
        ``tracked_gain``, ``y_meas``, ``psi_meas``, ``r_meas``), ``error``, then the
        augmented state as ``state.<name>`` (the names of
        :attr:`ohmdrive.sim.ClosedLoop.state_names`). Rows after a divergence are NaN.
        :func:`simulate_results` gives whole :class:`~ohmdrive.sim.SimulationResult`\ s.
    outcomes : ndarray or None
        With ``detectors``: the report of each extra detector configuration, shape
        (n, len(detectors), 4), columns as :data:`DIAGNOSIS_METRICS`.
    """

    metrics: dict[str, FloatArray]
    status: IntArray
    fail_time: FloatArray
    traces: dict[int, pd.DataFrame] = field(default_factory=dict)
    outcomes: FloatArray | None = None

    def isolated(self) -> list[str | None]:
        """The isolation label of each run (None: none, or no ``[diagnosis]``)."""
        return [label_of(float(c)) for c in self.metrics["isolated"]]

    @property
    def failed(self) -> NDArray[np.bool_]:
        """Whether each run failed."""
        out: NDArray[np.bool_] = self.status != 0
        return out

    def reasons(self) -> list[str]:
        """The failure reason of each run (``""`` if it did not fail)."""
        return [failure_reason(int(b)) for b in self.status]


@dataclass(frozen=True, eq=False)
class _Packed:
    structure: C.Structure
    steps: int
    dt: float
    state_names: tuple[str, ...]
    arrays: dict[str, FloatArray]  # the per-scenario rows, by kernel argument but "noise"
    loop: ClosedLoop
    channels: tuple[int, ...] | None  # the sensor-faulted channels (None: ideal sensors)
    noise: Sensors | None  # whose noise to draw when stacked (None: no noise)


_ARGUMENTS = ("run", "pm", "pc", "pr", "path", "speed", "act", "srows", "bias", "noise", "z0",
              "pmon", "smon")
_PADS: dict[str, tuple[float, ...] | float] = {"act": INACTIVE_ACTUATOR_ROW,
                                               "srows": INACTIVE_SENSOR_ROW}


def _refuse(s: Scenario, key: str, why: str) -> ScenarioError:
    return ScenarioError(f"the batch runner cannot run this scenario: {why}", key=key,
                         file=s.source)


def _path(s: Scenario, loop: ClosedLoop) -> FloatArray:
    """The packed path of the loop's reference (or the controller's)."""
    ref = loop.reference
    if isinstance(ref, PathReference):
        packed = getattr(ref.path, "packed", None)
        if packed is None:
            raise _refuse(s, "road.commonroad", "its path is not a planned ohmdrive Path "
                          "(CommonRoad routes run single with `ohmdrive simulate`)")
        return np.asarray(packed, dtype=np.float64)
    return loop.controller.packed_path()


def _monitor(s: Scenario, onset: float | None, detectors: Sequence[tuple[str, float]]
             ) -> tuple[FloatArray, FloatArray]:
    """The fault monitor's packed parameters and initial state (empty without it)."""
    if s.diagnosis is None:
        return np.zeros(0), np.zeros(0)
    try:
        p = pack_monitor(plant_of(s), s.diagnosis, speed_range(s), onset, detectors)
    except ScenarioError as err:
        raise _refuse(s, err.key or "diagnosis", err.message) from None
    return p, initial_state(p)


def _pack(s: Scenario, after_fault: float | None = None,
          detectors: Sequence[tuple[str, float]] = ()) -> _Packed:
    """Kernel structure and per-scenario arrays of one scenario (refusing what it cannot
    run); ``after_fault``: start of the after-fault metrics (default: the first fault's
    onset); ``detectors``: the monitor's extra configurations."""
    loop, z0 = build_closed_loop_with_state(s)
    ctrl = loop.controller
    law = ctrl.leaf
    if law is None:
        raise _refuse(s, "controller.kind", f"{s.controller!r} solves a QP (OSQP) at each "
                      "sample and has no compiled law: run it with `ohmdrive simulate`")
    names = loop.state_names
    n_plant, n_act = len(loop.model.state_names), len(loop.actuator.state_names)
    sensors = loop.sensors
    sensing = not ((sensors is None or sensors.ideal) and not loop.sensor_faults)
    steps = check_grid(s.duration, s.dt)
    ic = n_plant + n_act
    estimates = _matching(tuple(names), ic, tuple(ctrl.estimate_states))
    structure = C.Structure(
        model=loop.model.leaves, law=law,
        reference=C.no_reference if loop.reference is None else _reference_leaf(s, loop),
        n_plant=n_plant, n_actuator=n_act, n_controller=len(ctrl.state_names),
        sensing=sensing, estimates=estimates,
        theta=names.index("theta_hat") if "theta_hat" in names else -1,
        h=names.index("h_hat") if "h_hat" in names else -1, work=ctrl.work_size,
        monitor=monitor_stage if s.diagnosis else no_monitor,
        monitor_end=monitor_end if s.diagnosis else no_monitor_end)
    faults = [f for f in (*loop.actuator.faults, *loop.sensor_faults) if not f.is_null]
    pmon, smon = _monitor(s, min(f.t for f in faults) if faults else None, detectors)
    lim = loop.actuator.limits
    onset = after_fault if after_fault is not None else (min(f.t for f in faults) if faults
                                                         else None)
    run = L.RunParams(settle_time=s.settle_time, fault_t=0.0 if onset is None else onset,
                      has_fault=float(onset is not None),
                      steer_max=lim.steer_max if lim else math.inf,
                      rate_max=lim.rate_max if lim else math.inf,
                      bandwidth=lim.bandwidth if lim else 0.0,
                      lag=float(sensor_lag(sensors, s.dt) if sensing else 0),
                      preview_time=ctrl.preview_time)
    arrays = {
        "run": np.array(field_values(run)), "pm": loop.model.packed(), "pc": ctrl.packed(),
        "pr": np.zeros(0) if loop.reference is None else loop.reference.packed(),
        "path": _path(s, loop), "speed": loop.speed.packed,
        "act": loop.actuator.rows,
        "srows": (sensor_fault_rows(loop.sensor_faults) if sensing
                  else np.zeros((0, N_SENSOR_COLUMNS))),
        "bias": sensor_bias(sensors) if sensing else np.zeros(N_CHANNELS),
        "z0": z0, "pmon": pmon, "smon": smon}
    return _Packed(structure, steps, s.dt, names, arrays, loop,
                   faulted_channels(loop.sensor_faults) if sensing else None,
                   sensors if sensing and noisy(sensors) else None)


@functools.lru_cache(maxsize=64)
def _matching(names: tuple[str, ...], start: int, patterns: tuple[str, ...]
              ) -> tuple[int, ...]:
    """Indices from ``start`` on of the ``names`` that match one of the glob ``patterns``."""
    return tuple(i for i, nm in enumerate(names[start:], start)
                 if any(fnmatch.fnmatchcase(nm, pat) for pat in patterns))


def _reference_leaf(s: Scenario, loop: ClosedLoop) -> Any:
    leaf = getattr(loop.reference, "leaf", None)
    if leaf is None:
        raise _refuse(s, "reference.kind", f"the reference {type(loop.reference).__name__} "
                      "has no compiled leaf")
    return leaf


def check_batchable(scenario: Scenario) -> None:
    """Raise the :class:`ScenarioError` :func:`simulate_batch` would raise for ``scenario``.

    Parameters
    ----------
    scenario
        The scenario.
    """
    _pack(scenario)


def _stack(rows: list[FloatArray], pad: tuple[float, ...] | float = 0.0) -> FloatArray:
    """Per-scenario arrays stacked along a new first axis, padded to the longest."""
    first = rows[0].shape
    if all(r.shape == first for r in rows) and (len(first) == 1 or first[0] > 0):
        return np.stack(rows, dtype=np.float64)  # nothing to pad: one copy
    shape = tuple(max(r.shape[d] for r in rows) for d in range(rows[0].ndim))
    if rows[0].ndim == 2:
        shape = (max(shape[0], 1), shape[1])
    out = np.empty((len(rows), *shape))
    out[...] = np.asarray(pad, dtype=np.float64) if rows[0].ndim == 2 else pad
    for i, r in enumerate(rows):
        index: tuple[int | slice, ...] = (i, *(slice(0, n) for n in r.shape))
        out[index] = r
    return np.ascontiguousarray(out)


def _noise(sensors: list[Sensors | None], steps: int) -> FloatArray:
    """The stacked noise rows of a group, drawn in place (:func:`ohmdrive.sensors.draw_noise`,
    as ``simulate``'s :class:`~ohmdrive.sensors.SensorSampler` draws them); zero for a run
    without noise, and one row of zeros if no run has any."""
    rows = steps + 1 if any(sens is not None for sens in sensors) else 1
    out = np.zeros((len(sensors), rows, N_CHANNELS))
    for i, sens in enumerate(sensors):
        if sens is not None:
            draw_noise(sens, out[i])
    return out


def _stack_group(packed: list[_Packed], idx: list[int], steps: int) -> dict[str, FloatArray]:
    """The kernel arguments of the scenarios ``idx`` (of one structure and grid), stacked;
    their per-scenario arrays are released."""
    args = {name: (_noise([packed[i].noise for i in idx], steps) if name == "noise" else
                   _stack([packed[i].arrays[name] for i in idx], _PADS.get(name, 0.0)))
            for name in _ARGUMENTS}
    for i in idx:  # stacked: the per-scenario copies are no longer needed
        packed[i].arrays.clear()
    return args


def default_threads() -> int:
    """Threads to use: the CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def simulate_batch(scenarios: Sequence[Scenario], *, bounds: FailureBounds | None = None,
                   traces: Sequence[int] = (), trace_every: int = 1,
                   threads: int | None = None, after_fault: float | None = None,
                   detectors: Sequence[tuple[str, float]] = ()) -> BatchResult:
    """Integrate many scenarios together; metrics online, traces only on request.

    Parameters
    ----------
    scenarios
        Validated scenarios.
    bounds
        Failure criteria (default :class:`FailureBounds`).
    traces
        Indices into ``scenarios`` whose traces to keep.
    trace_every
        Keep every ``trace_every``-th sample of those traces (``t = 0`` always kept).
    threads
        Worker threads (default: the CPUs available).
    after_fault
        Start of the window of ``rms_error_after_fault`` and ``max_error_after_fault`` [s]
        for every scenario (default: each scenario's first fault onset; none without a
        fault).
    detectors
        Extra ``(method, false_alarm_interval)`` configurations of the fault monitor, run
        on the same residuals as the scenario's own (``[diagnosis]`` scenarios only); their
        reports are :attr:`BatchResult.outcomes`.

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
    packed = [_pack(s, after_fault, detectors) for s in scenarios]
    run = _run(packed, bounds, traces, trace_every, threads, detectors)
    frames: dict[int, pd.DataFrame] = {}
    for i, tr in run.traces.items():
        names = [*L.TRACE_NAMES, *(f"state.{nm}" for nm in packed[i].state_names)]
        cols = [*range(len(L.TRACE_NAMES)), *range(L.N_TRACE_FIXED, tr.shape[1])]
        df = pd.DataFrame(tr[:, cols], columns=names)
        df.insert(len(L.TRACE_NAMES), "error", df["y"] - df["y_ref"])
        frames[i] = df
    metrics = {name: run.out[:, L.METRIC_COLUMNS[name]]
               for name in (*BATCH_METRICS, *DIAGNOSIS_METRICS)}
    return BatchResult(metrics=metrics, status=run.status, fail_time=run.out[:, L.O_FAIL_T],
                       traces=frames, outcomes=run.outcomes if detectors else None)


def simulate_results(scenarios: Sequence[Scenario], *, threads: int | None = None,
                     progress: Callable[[int], None] | None = None
                     ) -> list[SimulationResult]:
    """Each scenario's :class:`~ohmdrive.sim.SimulationResult`, as
    :func:`~ohmdrive.sim.simulate` of its closed loop gives it (equal to 1e-9), from one
    batch with every step traced.

    Parameters
    ----------
    scenarios
        Validated scenarios the batch runner can run (:func:`check_batchable`).
    threads
        Worker threads (default: the CPUs available).
    progress
        Called with the number of runs each finished group of the batch holds.

    Returns
    -------
    list of SimulationResult
        In the order of ``scenarios``.

    Raises
    ------
    ScenarioError
        For a scenario the batch runner does not support, or traces that would not fit in
        :data:`~ohmdrive.sim.simulate.MAX_TRACE_BYTES`.
    """
    packed = [_pack(s) for s in scenarios]
    need = sum((pk.steps + 1) * (L.N_TRACE_FIXED + len(pk.state_names)) * 8 for pk in packed)
    if need > MAX_TRACE_BYTES:
        raise ScenarioError(f"tracing every step of these {len(packed)} runs would need "
                            f"{need / 2**30:.1f} GiB (limit {MAX_TRACE_BYTES / 2**30:.0f} "
                            "GiB): run fewer at once, or shorten them", key="traces",
                            file=scenarios[0].source if scenarios else None)
    run = _run(packed, FailureBounds(error_bound=DIVERGENCE_BOUND), range(len(packed)), 1,
               threads, (), progress)
    return [_result(pk, run.traces[i], run.status[i]) for i, pk in enumerate(packed)]


def _result(pk: _Packed, tr: FloatArray, status: int) -> SimulationResult:
    """The :class:`SimulationResult` of one run traced at every step."""
    states = tr[:, L.N_TRACE_FIXED:]
    rec = tr[:, :len(L.TRACE_NAMES)]
    diverged_at = None
    if status & L.FAIL_DIVERGED:  # the last row written is the divergence's step
        diverged_at = float(rec[np.flatnonzero(np.isfinite(rec[:, L.T_T]))[-1], L.T_T])
    sensor = None
    if pk.channels is not None:
        sensor = SensorRecord(pk.channels, tr[:, L.T_FAULT:L.T_VALID],
                              tr[:, L.T_VALID:L.N_TRACE_FIXED])
    return assemble_result(pk.loop, pk.dt, states, rec, diverged_at, sensor)


@dataclass(frozen=True, eq=False)
class _Run:
    out: FloatArray  # RunMetrics, one row per scenario
    status: IntArray
    outcomes: FloatArray
    traces: dict[int, FloatArray]  # the kernel's trace rows (one array per run), by scenario


@dataclass(eq=False)
class _Group:
    """One kernel's share of a batch: its scenarios, arrays, outputs and running jobs."""

    structure: C.Structure
    idx: list[int]
    args: dict[str, FloatArray]
    out: FloatArray
    status: IntArray
    traced: list[int]  # the scenarios (indices into the batch) it traces, by slot
    traces: FloatArray
    jobs: list[Future[None]] = field(default_factory=list)


def _run(packed: list[_Packed], bounds: FailureBounds | None, traces: Sequence[int],
         trace_every: int, threads: int | None, detectors: Sequence[tuple[str, float]],
         progress: Callable[[int], None] | None = None) -> _Run:
    """Run the packed scenarios, one kernel per structure and grid, over threads (every
    group's blocks queued at once; each scenario's packed arrays released once stacked)."""
    n = len(packed)
    bvec = (bounds or FailureBounds()).as_array()
    outcomes = np.full((n, len(detectors), len(DIAGNOSIS_METRICS)), np.nan)
    out = np.full((n, len(L.OUT_NAMES)), np.nan)
    status = np.zeros(n, np.int64)
    wanted = sorted(set(int(i) for i in traces))
    for i in wanted:
        if not 0 <= i < n:
            raise ScenarioError(f"scenario {i} does not exist (0..{n - 1})", key="traces")
    keyed: dict[tuple[C.Structure, int, float], list[int]] = {}
    for i, pk in enumerate(packed):
        keyed.setdefault((pk.structure, pk.steps, pk.dt), []).append(i)
    n_threads = threads or default_threads()
    with ThreadPoolExecutor(max_workers=n_threads) as pool:
        groups = [_submit(pool, key, idx, packed, wanted, trace_every, bvec, n_threads)
                  for key, idx in keyed.items()]
        raw: dict[int, FloatArray] = {}
        for g in groups:
            for job in g.jobs:
                job.result()
            out[np.array(g.idx)] = g.out
            status[np.array(g.idx)] = g.status
            if g.structure.monitor is monitor_stage and detectors:
                _outcomes(g.args["pmon"], g.args["smon"], outcomes, g.idx)
            raw.update({i: g.traces[s_] for s_, i in enumerate(g.traced)})
            if progress is not None:
                progress(len(g.idx))
    return _Run(out, status, outcomes, raw)


def _submit(pool: ThreadPoolExecutor, key: tuple[C.Structure, int, float], idx: list[int],
            packed: list[_Packed], wanted: list[int], trace_every: int, bvec: FloatArray,
            n_threads: int) -> _Group:
    """Stack one group's arrays and queue its blocks on the pool."""
    structure, steps, dt = key
    args = _stack_group(packed, idx, steps)
    members = set(idx)
    traced = [i for i in wanted if i in members]
    slots = np.full(len(idx), -1, np.int64)
    for s_, i in enumerate(traced):
        slots[idx.index(i)] = s_
    n_state = len(packed[idx[0]].state_names)
    # the group's traced runs share one array (a kept result's arrays are views of it)
    tr = (np.full((len(traced), steps // trace_every + 1, L.N_TRACE_FIXED + n_state), np.nan)
          if traced else np.full((1, 1, 1), np.nan))
    g = _Group(structure, idx, args, np.full((len(idx), len(L.OUT_NAMES)), np.nan),
               np.zeros(len(idx), np.int64), traced, tr)
    kernel = C.kernel(structure)
    # Interleaved blocks balance the load (diverged runs stop early).
    edges = np.linspace(0, len(idx), min(len(idx), 4 * n_threads) + 1).astype(int)
    g.jobs = [pool.submit(kernel, steps, dt, *(args[name][a:b] for name in _ARGUMENTS), bvec,
                          slots[a:b], trace_every, tr, g.out[a:b], g.status[a:b])
              for a, b in itertools.pairwise(edges) if b > a]
    return g


def _outcomes(pmon: FloatArray, smon: FloatArray, outcomes: FloatArray, idx: list[int]
              ) -> None:
    """The reports of the extra detector configurations (1, 2, ...) from the monitors'
    final states (the kernel has counted their last blocks)."""
    report = compiled(monitor_report)
    for row, i in enumerate(idx):
        for c in range(outcomes.shape[1]):
            report(pmon[row], smon[row], c + 1, outcomes[i, c])
