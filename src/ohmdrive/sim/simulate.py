"""Fixed-step RK4 on the augmented state: plant, actuator and controller states together.

The controller is continuous-time: it is evaluated at every RK4 stage, so the adaptation
laws are integrated with the plant to fourth order. Runs are deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ohmdrive.control.base import Controller, FloatArray, tracked_gain
from ohmdrive.errors import ScenarioError
from ohmdrive.faults import Actuator, ActuatorFault
from ohmdrive.faults.base import SensorFaultKind
from ohmdrive.faults.effect import SIGNALS, actuator_affine, held_angle
from ohmdrive.reference import Reference, ReferenceSample
from ohmdrive.sensors import CHANNELS, Sensors, SensorSampler
from ohmdrive.sim import layout as L
from ohmdrive.sim.layout import TRACE_NAMES
from ohmdrive.sim.result import SimulationResult
from ohmdrive.vehicle.base import Measurement, VehicleModel
from ohmdrive.vehicle.speed import SpeedProfile

ProgressCallback = Callable[[int, int], None]
DIVERGENCE_BOUND = 50.0  # m of tracking error: the run has diverged (as the batch runner's)
MAX_TRACE_BYTES = 4 * 2**30  # the traces of one run must fit in 4 GiB
_NAN_REF = ReferenceSample(math.nan, math.nan, math.nan)


@dataclass(frozen=True)
class ClosedLoop:
    """A plant, its actuator, a controller and what the controller should track.

    ``reference`` is None for open-loop manoeuvres.

    Attributes
    ----------
    model : VehicleModel
        The plant.
    actuator : Actuator
        Steering actuator (fault and limits).
    controller : Controller
        The controller.
    reference : Reference or None
        What to track (None: open loop).
    speed : SpeedProfile
        Longitudinal speed schedule.
    start : {"rest", "on-reference"}
        Initial state.
    sensors : Sensors or None
        Measurement noise, bias and delay (None: ideal).
    sensor_faults : tuple of SensorFaultKind
        Sensor faults (``[[faults]]`` of the ``sensor-*`` kinds), applied to what the
        controller reads.
    monitor : callable or None
        Called once per step at the first stage as ``monitor(t, sensed, previous command,
        theta_hat, h_hat)`` (the adaptive estimates of the step's state, NaN for a
        controller without them); returns what the controller reads over the step
        (``[diagnosis] reconfigure``).
    """

    model: VehicleModel
    actuator: Actuator
    controller: Controller
    reference: Reference | None
    speed: SpeedProfile
    start: Literal["rest", "on-reference"] = "rest"
    sensors: Sensors | None = None
    sensor_faults: tuple[SensorFaultKind, ...] = ()
    monitor: Callable[[float, Measurement, float, float, float], Measurement] | None = None

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the augmented state: plant, then actuator, then controller."""
        return (*self.model.state_names, *self.actuator.state_names,
                *self.controller.state_names)

    def initial_state(self) -> FloatArray:
        """Augmented initial state at the reference's position at t = 0.

        ``start = "rest"``: zero lateral rate and yaw; ``"on-reference"``: also the
        reference's lateral rate.
        """
        plant = self.model.initial_state()
        if self.reference is not None:
            vx, ax = self.speed.at(0.0)
            m0 = self.model.measure(plant, vx, ax, 0.0)
            ref = self.reference.sample(0.0, m0)
            vel = ref.vel if self.start == "on-reference" else 0.0
            plant = self.model.state_on_reference(ref.pos, vel, vx)
        return np.concatenate([plant, np.zeros(len(self.actuator.state_names)),
                               self.controller.initial_state()])


@dataclass(frozen=True, slots=True)
class _Stage:
    dz: FloatArray
    v: float
    delta: float
    ref: ReferenceSample
    pos: float
    vel: float
    vx: float
    m: Measurement
    sensed: Measurement


class _Dynamics:
    """The right-hand side of the augmented system, with the state layout resolved once."""

    def __init__(self, loop: ClosedLoop, steps: int, dt: float) -> None:
        self.loop = loop
        ideal = (loop.sensors is None or loop.sensors.ideal) and not loop.sensor_faults
        self.sampler = None if ideal else SensorSampler(loop.sensors, steps, dt,
                                                        loop.sensor_faults)
        self.held = math.nan  # the locked angle of an algebraic actuator (held_angle)
        self.n_plant = len(loop.model.state_names)
        self.n_act = len(loop.actuator.state_names)
        self.command = math.nan  # the last step's command, for the monitor
        self.read: Measurement | None = None  # what the monitor returned at this step
        names = loop.state_names  # the adaptive estimates the monitor reads (rbf-ftc)
        self.i_theta = names.index("theta_hat") if "theta_hat" in names else -1
        self.i_h = names.index("h_hat") if "h_hat" in names else -1

    def tracked_gain(self, stage: _Stage) -> float:
        """Nominal input gain of the controller's tracked output at ``stage``.

        ``g1`` on the paper model, ``g1 cos psi`` for the CG's ``Y`` on a model with a
        global pose, plus ``d cos psi g2`` for a preview point: what ``theta_f = g p`` and
        ``h_f = g d`` of eq. (12) multiply in the traces.
        """
        model = self.loop.model
        return tracked_gain(stage.m, model.nominal_drift, model.nominal_yaw_drift,
                            self.loop.controller.preview_time)

    def begin_step(self, k: int, t: float, z: FloatArray) -> None:
        """Let the sensors sample the true state at the start of step ``k``."""
        if self.sampler is not None:
            vx, ax, station = _speed_at(self.loop.speed, t)
            self.sampler.begin_step(k, self.loop.model.measure(z[: self.n_plant], vx, ax,
                                                               station))

    def __call__(self, t: float, z: FloatArray, first: bool = False) -> _Stage:
        """The stage at ``(t, z)``; ``first``: the step's first stage (the controller samples)."""
        loop = self.loop
        xp = z[: self.n_plant]
        xc = z[self.n_plant + self.n_act:]
        vx, ax, station = _speed_at(loop.speed, t)
        m = loop.model.measure(xp, vx, ax, station)
        ref = loop.reference.sample(t, m) if loop.reference is not None else None
        sensed = m if self.sampler is None else self.sampler.sense(m, t, first)
        if loop.monitor is not None and first:
            self.read = loop.monitor(
                t, sensed, self.command,
                float(z[self.i_theta]) if self.i_theta >= 0 else math.nan,
                float(z[self.i_h]) if self.i_h >= 0 else math.nan)
        read = sensed if self.read is None else self.read
        if first:
            loop.controller.sample(t, read, ref)
        v, dxc = loop.controller.evaluate(t, xc, read, ref)
        self.command = v if first else self.command
        target, hold = loop.actuator.command(t, v)
        parts = [dxc]
        if self.n_act:
            delta = float(z[self.n_plant])
            parts.insert(0, np.array([loop.actuator.derivative(target, hold, delta)]))
        else:
            delta, self.held = held_angle(target, hold, self.held, first)
        parts.insert(0, loop.model.derivatives(xp, delta, vx, station))
        return _Stage(np.concatenate(parts), v, delta, ref or _NAN_REF, m.pos, m.vel, vx, m,
                      sensed)


def check_grid(duration: float, dt: float) -> int:
    """Number of steps; ``duration`` must be a positive multiple of ``dt > 0``.

    Parameters
    ----------
    duration
        Simulated time [s].
    dt
        Step [s].
    """
    if not math.isfinite(dt) or dt <= 0:
        raise ScenarioError(f"must be finite and > 0 s, got {dt!r}", key="simulation.dt")
    if not math.isfinite(duration) or duration <= 0:
        raise ScenarioError(f"must be finite and > 0 s, got {duration!r}",
                            key="simulation.duration")
    steps = round(duration / dt)
    if steps < 1 or abs(steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ScenarioError(f"{duration} s is not a whole number of steps of dt = {dt} s",
                            key="simulation.duration")
    return steps


def simulate(loop: ClosedLoop, duration: float, dt: float,
             progress: ProgressCallback | None = None) -> SimulationResult:
    """Integrate the closed loop from rest with fixed-step RK4.

    Parameters
    ----------
    loop
        The closed-loop system.
    duration
        Simulated time [s]; a whole multiple of ``dt``.
    dt
        Step [s].
    progress
        Called as ``progress(step, steps)`` every 1 % of the run.

    Returns
    -------
    SimulationResult
        Signals sampled at every step, ``t = 0, dt, ..., duration``. A run whose tracking
        error passes :data:`DIVERGENCE_BOUND` or whose state overflows stops there: the
        rest of its samples are NaN and ``diverged_at`` says when.

    Raises
    ------
    ScenarioError
        If the grid is invalid or the traces would not fit in :data:`MAX_TRACE_BYTES`.
    """
    steps = check_grid(duration, dt)
    z = loop.initial_state()
    need = (steps + 1) * (z.size + len(TRACE_NAMES)) * 8
    if need > MAX_TRACE_BYTES:
        raise ScenarioError(f"{steps:,} steps would need {need / 2**30:.0f} GiB of traces "
                            f"(limit {MAX_TRACE_BYTES / 2**30:.0f} GiB): shorten the run or "
                            "raise dt (a sweep keeps no traces)", key="simulation.duration")
    f = _Dynamics(loop, steps, dt)
    states = np.full((steps + 1, z.size), np.nan)
    rec = np.full((steps + 1, len(TRACE_NAMES)), np.nan)
    every = max(1, steps // 100)
    diverged_at: float | None = None
    for k in range(steps + 1):
        t = k * dt
        with np.errstate(all="ignore"):
            f.begin_step(k, t, z)
            s1 = f(t, z, first=True)
        states[k] = z
        _record(rec[k], t, s1, f.tracked_gain(s1))
        if _diverged(z, s1):
            diverged_at = t
            break
        if k == steps:
            break
        with np.errstate(all="ignore"):
            s2 = f(t + 0.5 * dt, z + (0.5 * dt) * s1.dz)
            s3 = f(t + 0.5 * dt, z + (0.5 * dt) * s2.dz)
            s4 = f(t + dt, z + dt * s3.dz)
            z = z + (dt / 6.0) * (s1.dz + 2.0 * s2.dz + 2.0 * s3.dz + s4.dz)
        if progress is not None and (k + 1) % every == 0:
            progress(k + 1, steps)
    sensor = None if f.sampler is None else SensorRecord(f.sampler.channels,
                                                         f.sampler.fault_error,
                                                         f.sampler.valid)
    return assemble_result(loop, dt, states, rec, diverged_at, sensor)


def _record(row: FloatArray, t: float, s: _Stage, gain: float) -> None:
    """One row of :data:`~ohmdrive.sim.layout.TRACE_NAMES` from a step's first stage."""
    row[L.T_T], row[L.T_REF], row[L.T_REF_DOT], row[L.T_REF_DDOT] = (t, s.ref.pos, s.ref.vel,
                                                                      s.ref.acc)
    row[L.T_POS], row[L.T_VEL], row[L.T_CMD], row[L.T_DELTA] = s.pos, s.vel, s.v, s.delta
    row[L.T_VX], row[L.T_GAIN] = s.vx, gain
    row[L.T_POS_MEAS], row[L.T_YAW_MEAS], row[L.T_R_MEAS] = (s.sensed.pos, s.sensed.yaw,
                                                             s.sensed.yaw_rate)


def _diverged(z: FloatArray, stage: _Stage) -> bool:
    """Non-finite state or command, or a tracking error past the divergence bound."""
    if not (np.all(np.isfinite(z)) and math.isfinite(stage.v)):
        return True
    return abs(stage.pos - stage.ref.pos) > DIVERGENCE_BOUND


def _speed_at(speed: SpeedProfile, t: float) -> tuple[float, float, float]:
    """``(vx, ax, station)`` of the speed profile at ``t``: a constant speed in closed
    form, else the profile's own ``at`` and ``distance``."""
    if speed.is_constant:
        vx0 = speed.speeds[0]
        return vx0, 0.0, vx0 * t
    (vx, ax), station = speed.at(t), speed.distance(t)
    return vx, ax, station


@dataclass(frozen=True)
class SensorRecord:
    """What the sensor faults did at every step (the trace's ``fault_<signal>`` and
    ``valid_<signal>``).

    Attributes
    ----------
    channels : tuple of int
        The channels (indices into :data:`ohmdrive.sensors.CHANNELS`) with a sensor fault.
    fault_error : ndarray, shape (steps + 1, 4)
        Faulted minus healthy reading of each channel at each step's first stage.
    valid : ndarray, shape (steps + 1, 4)
        1 where the reading was valid, 0 during a dropout.
    """

    channels: tuple[int, ...]
    fault_error: FloatArray
    valid: FloatArray


def assemble_result(loop: ClosedLoop, dt: float, states: FloatArray, rec: FloatArray,
                    diverged_at: float | None, sensor: SensorRecord | None
                    ) -> SimulationResult:
    """The :class:`SimulationResult` of a run from what a runner recorded at every step.

    Both runners end here: :func:`simulate`, and the batch runner with every step traced.

    Parameters
    ----------
    loop
        The closed loop that ran.
    dt
        Step [s].
    states
        Augmented state at every step (NaN after a divergence).
    rec
        The columns :data:`~ohmdrive.sim.layout.TRACE_NAMES` at every step.
    diverged_at
        When the run diverged and stopped, or None.
    sensor
        What the sensor faults did (None: ideal sensors and no sensor fault).
    """
    t = np.arange(states.shape[0], dtype=np.float64) * np.float64(dt)
    names = loop.state_names
    col = {name: rec[:, i] for i, name in enumerate(TRACE_NAMES)}
    sig: dict[str, FloatArray] = {"t": t, "y_ref": col["y_ref"], "y_ref_dot": col["y_ref_dot"],
                                  "y_ref_ddot": col["y_ref_ddot"], "y": col["y"],
                                  "y_dot": col["y_dot"], "error": col["y"] - col["y_ref"]}
    for name in loop.model.state_names:
        sig[name] = states[:, names.index(name)]
    sig["vx"] = col["vx"]
    sig["delta_cmd"] = col["delta_cmd"]
    sig["delta"] = col["delta"]
    # what the controller saw (sensor noise, bias, delay): the diagnosis works from these
    sig["y_meas"], sig["psi_meas"], sig["r_meas"] = col["y_meas"], col["psi_meas"], \
        col["r_meas"]
    ctrl = loop.controller.state_names
    if "theta_hat" in ctrl:
        sig["theta_hat"] = states[:, names.index("theta_hat")]
        sig["h_hat"] = states[:, names.index("h_hat")]
        w_cols = [names.index(n) for n in ctrl if n.startswith("w")]
        sig["w_norm"] = np.linalg.norm(states[:, w_cols], axis=1)
    rows = loop.actuator.rows
    pd_ = np.array([actuator_affine(float(tk), rows) for tk in t]).reshape(-1, 3)
    gain = col["tracked_gain"]
    sig["p"], sig["d"] = pd_[:, 0], pd_[:, 1]  # u = p v + d: the composed actuator faults
    sig["theta_f"], sig["h_f"] = gain * pd_[:, 0], gain * pd_[:, 1]  # eq. (12)
    if any(f.effect().hold for f in loop.actuator.faults):
        sig["stuck"] = pd_[:, 2]
    if sensor is not None:
        signal_of = {CHANNELS.index(ch): name for name, ch in SIGNALS.items()}
        for ch in sensor.channels:
            sig[f"fault_{signal_of[ch]}"] = sensor.fault_error[:, ch]
            sig[f"valid_{signal_of[ch]}"] = sensor.valid[:, ch]
    faults = tuple(f for f in (*loop.actuator.faults, *loop.sensor_faults) if not f.is_null)
    legacy = next((f for f in faults if isinstance(f, ActuatorFault)), None)
    return SimulationResult(signals=sig, model=loop.model.name, controller=loop.controller.kind,
                            fault=legacy, states=states, state_names=names,
                            diverged_at=diverged_at, diagnostics=loop.controller.diagnostics(),
                            faults=faults)
