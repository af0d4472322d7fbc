"""The fault monitor: residual bank, sequential tests and isolation over a simulation result.

It runs offline over what a real monitor would have had online: the controller's steering
command ``delta_cmd`` and the measured ``y_meas``, ``psi_meas``, ``r_meas`` of the trace,
with the vehicle, actuator and sensor models of the scenario (never the true lateral state
or the true fault). The longitudinal speed ``vx`` is taken as known, as the controllers take
it (there is no speed sensor model). Steps:

1. The nominal actuator (saturation, rate limit, lag of :mod:`ohmdrive.faults`, fault-free)
   turns the command into the nominal road-wheel angle.
2. The measurements are realigned by the known sensor delay and averaged over blocks of
   ``sample_time``; the input is averaged over the same blocks.
3. The residual bank (:data:`~ohmdrive.diagnosis.isolation.GROUPS`) filters them; each
   normalised innovation channel gets a CUSUM or GLR detector whose threshold is set from
   the target mean time between false alarms (:mod:`~ohmdrive.diagnosis.calibration`).
4. With the adaptive controller (rbf-ftc, ``Plant.adaptive``) one more residual: the
   steering offset ``h^ / theta^`` its adaptive law compensates (eqs. 16 and 18), sampled at
   each block's availability, tested for a change over ``adaptive_window``
   (:func:`adaptive_alarms`); an actuator-fault residual (:mod:`~ohmdrive.diagnosis.isolation`).
5. The first alarm is the detection; the isolation residuals that fire within
   ``isolation_window`` after it give the signature, hence the label.

Alarm times are when the data that raised them was available: block end plus sensor delay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.stats

from ohmdrive.diagnosis.calibration import ADAPTIVE, adaptive_threshold, threshold
from ohmdrive.diagnosis.detection import Detection, Method, detect
from ohmdrive.diagnosis.estimators import (
    SIGNALS,
    ExtendedKalman,
    FilterOutput,
    FloatArray,
    LateralFilter,
    LinearKalman,
    NoiseModel,
    block_std,
)
from ohmdrive.diagnosis.isolation import (
    ADAPTIVE_GROUP,
    GROUPS,
    ISOLATION_GROUPS,
    STUCK_PREFIX,
    classify,
)
from ohmdrive.errors import ScenarioError
from ohmdrive.faults import SteeringLimits, actuator_rate, actuator_target
from ohmdrive.params import VehicleParams
from ohmdrive.sensors import Sensors
from ohmdrive.sim.result import SimulationResult
from ohmdrive.vehicle.tyres import TyreParams

MEASURED = ("y_meas", "psi_meas", "r_meas")  # trace columns, in SIGNALS order
SENSOR_CHANNEL = {"y": "pos", "psi": "yaw", "r": "yaw_rate"}
STD_FLOOR = (1e-3, 1e-4, 1e-4)  # m, rad, rad/s: the noise floor of ideal sensors
SUPPORTED_MODELS = ("bicycle", "nonlinear")
ESTIMATORS = ("kf", "ekf")  # the residual bank's filters: steady-state KF, extended KF


def check_supported(model: str) -> None:
    """Refuse a plant model the estimators do not support (key ``vehicle.model``).

    Parameters
    ----------
    model
        Vehicle model kind of the scenario; anything but ``"bicycle"`` or ``"nonlinear"``
        raises :class:`~ohmdrive.errors.ScenarioError`.
    """
    if model not in SUPPORTED_MODELS:
        raise ScenarioError(f"diagnosis needs a plant with a global pose "
                            f"({' or '.join(SUPPORTED_MODELS)}); the estimators do not support "
                            f"{model!r}", key="vehicle.model")


@dataclass(frozen=True)
class DiagnosisConfig:
    """Options of the monitor (the ``[diagnosis]`` table and the design constants).

    Attributes
    ----------
    method : {"cusum", "glr"}
        Sequential test.
    false_alarm_interval : float
        Target mean time between false alarms [s] of the whole monitor, > 0.
    estimator : {"kf", "ekf"}
        Steady-state KF on the linear bicycle (the default), or the extended KF on the
        plant's own tyre model.
    sample_time : float
        Residual sample time [s] (measurement averaging block).
    nu : float
        CUSUM design change [residual standard deviations].
    window : int
        GLR window [samples].
    isolation_window : float
        Time [s] after the first alarm over which the signature is collected.
    warmup : float
        Residuals before this time [s] are not tested: the start-up transient (on the
        realistic setup the first 0.4 s held the only large fault-free residuals, during
        the first rate-limited steering of the manoeuvre; their cause is not pinned down).
    q_vy, q_r : float
        Process-noise densities of the estimators (:class:`NoiseModel`).
    reconfigure : bool
        Run the monitor online in the closed loop and, once a sensor fault is isolated,
        feed the controller the estimator's value of that signal
        (:class:`~ohmdrive.diagnosis.online.OnlineMonitor`).
    adaptive_window : float
        Window [s] of the adaptive law's residual test (:func:`adaptive_alarms`; its
        normalisation and tail, :data:`~ohmdrive.diagnosis.calibration.ADAPTIVE`, are
        fitted for this value).
    """

    method: Method = "cusum"
    false_alarm_interval: float = 3600.0
    estimator: str = "kf"
    sample_time: float = 0.01
    nu: float = 1.0
    window: int = 50
    isolation_window: float = 1.5
    warmup: float = 0.5
    q_vy: float = 0.01
    q_r: float = 5e-5
    reconfigure: bool = False
    adaptive_window: float = 0.5

    def __post_init__(self) -> None:
        if self.method not in ("cusum", "glr"):
            raise ScenarioError(f"must be 'cusum' or 'glr', got {self.method!r}", key="method")
        if not math.isfinite(self.false_alarm_interval) or self.false_alarm_interval <= 0:
            raise ScenarioError(f"must be finite and > 0 s, got {self.false_alarm_interval!r}",
                                key="false_alarm_interval")
        if self.estimator not in ESTIMATORS:
            raise ScenarioError(f"must be one of {', '.join(map(repr, ESTIMATORS))}, got "
                                f"{self.estimator!r}", key="estimator")


@dataclass(frozen=True)
class Plant:
    """What the monitor knows of the car: the nominal models of the scenario.

    Attributes
    ----------
    model : {"bicycle", "nonlinear"}
        Vehicle model kind.
    params : VehicleParams
        Vehicle parameters.
    tyres : TyreParams or None
        Magic-formula tyres (``nonlinear``).
    limits : SteeringLimits or None
        Steering actuator limits and servo bandwidth.
    sensors : Sensors or None
        Sensor noise and delay.
    dt : float
        Simulation step [s] of the traces.
    adaptive : bool
        Whether the controller has the adaptive estimates ``theta^``, ``h^`` (rbf-ftc; the
        trace columns ``theta_hat``, ``h_hat``): the monitor then has the adaptive law's
        residual.
    """

    model: str
    params: VehicleParams
    tyres: TyreParams | None
    limits: SteeringLimits | None
    sensors: Sensors | None
    dt: float
    adaptive: bool = False

    def __post_init__(self) -> None:
        check_supported(self.model)


@dataclass(frozen=True)
class DiagnosisReport:
    """What the monitor found in one run.

    Attributes
    ----------
    times : ndarray
        Availability time [s] of each residual sample.
    residuals : dict of str to ndarray
        Normalised residuals ``res_GROUP_SIGNAL``.
    alarms : dict of str to ndarray of bool
        Alarm flags per residual group ``alarm_GROUP``.
    alarm_times : ndarray
        Times [s] of all alarms (any channel), sorted, without repeats.
    detected_at, detection_delay : float or None
        First alarm at or after the onset (the first alarm if ``onset`` is None) and its
        delay after the onset [s].
    isolated : str or None
        Label of the isolated fault, None if not detected or not isolated.
    false_alarms : int
        Alarms before the onset (every alarm if ``onset`` is None).
    fired : tuple of int
        The isolation signature collected after the detection.
    """

    times: FloatArray
    residuals: dict[str, FloatArray]
    alarms: dict[str, np.ndarray]
    alarm_times: FloatArray
    detected_at: float | None
    detection_delay: float | None
    isolated: str | None
    false_alarms: int
    fired: tuple[int, int, int] = field(default=(0, 0, 0))

    def metrics(self) -> dict[str, float | int | str | None]:
        """The ``diagnosis`` entry of ``metrics.json``."""
        return {"detected_at": self.detected_at, "isolated": self.isolated,
                "false_alarms": self.false_alarms, "detection_delay": self.detection_delay}

    def trace_columns(self, t: FloatArray) -> dict[str, FloatArray]:
        """Residuals and alarm flags on the trace's grid ``t`` (latest available value).

        Parameters
        ----------
        t
            Time grid [s] of the trace, increasing. An alarm flag is 1 at the first grid
            point at or after the alarm's availability time.
        """
        idx = np.searchsorted(self.times, t + 1e-12, side="right") - 1
        ok = idx >= 0
        out: dict[str, FloatArray] = {}
        for name, values in self.residuals.items():
            col = np.full(len(t), np.nan)
            col[ok] = values[idx[ok]]
            out[name] = col
        for name, flags in self.alarms.items():
            hit = np.zeros(len(t))
            at = np.searchsorted(t, self.times[flags] - 1e-12)
            hit[at[at < len(t)]] = 1.0
            out[name] = hit
        return out


def nominal_angle_step(state: float, cmd: float, steer_max: float, bandwidth: float,
                       rate_max: float, dt: float) -> float:
    """The fault-free actuator's angle [rad] one step of ``dt`` [s] after ``state`` under
    the command ``cmd`` [rad]: saturation, servo and rate limit of :mod:`ohmdrive.faults`.

    Parameters
    ----------
    state
        Road-wheel angle [rad] at the start of the step.
    cmd
        Steering command [rad], held over the step.
    steer_max, bandwidth, rate_max
        Limits [rad], servo bandwidth [rad/s], rate limit [rad/s].
    dt
        Step [s].
    """
    target = actuator_target(cmd, 1.0, 0.0, steer_max)
    return state + dt * actuator_rate(target, state, bandwidth, rate_max)


def nominal_step(state: float, cmd: float, limits: SteeringLimits | None, dt: float
                 ) -> float:
    """The fault-free actuator's angle [rad] one step of ``dt`` [s] after ``state`` under the
    command ``cmd`` [rad] (the command itself without ``limits``).

    Parameters
    ----------
    state
        Road-wheel angle [rad] at the start of the step.
    cmd
        Steering command [rad], held over the step.
    limits
        Steering actuator limits (saturation, rate limit, servo bandwidth); None: an ideal
        actuator, whose angle is the command.
    dt
        Step [s].
    """
    if limits is None:
        return cmd
    return nominal_angle_step(state, cmd, limits.steer_max, limits.bandwidth,
                              limits.rate_max, dt)


def nominal_angle(cmd: FloatArray, limits: SteeringLimits | None, dt: float) -> FloatArray:
    """Road-wheel angle of the fault-free actuator for the command history ``cmd``: the
    angle at step ``k`` is the one reached under ``cmd[:k]`` (``cmd`` itself without
    ``limits``).

    Parameters
    ----------
    cmd
        Steering command [rad] at each simulation step, shape (n,); the actuator starts at
        0 rad.
    limits
        Steering actuator limits (saturation, rate limit, servo bandwidth); None: an ideal
        actuator.
    dt
        Simulation step [s].
    """
    if limits is None:
        return cmd.copy()
    out = np.empty(len(cmd))
    state = 0.0
    for k, v in enumerate(cmd.tolist()):
        out[k] = state
        state = nominal_step(state, v, limits, dt)
    return out


@dataclass(frozen=True)
class Blocks:
    """The monitor's input: block-averaged and delay-aligned samples.

    Attributes
    ----------
    u : ndarray, shape (n_blocks,)
        Nominal road-wheel angle [rad] averaged over each block.
    z : ndarray, shape (n_blocks, 3)
        Measured ``y`` [m], ``psi`` [rad], ``r`` [rad/s] (:data:`SIGNALS` order), realigned
        by the sensor delay and averaged over each block.
    vx : ndarray, shape (n_blocks,)
        Longitudinal speed [m/s] of the trace at step ``j block`` of block ``j``.
    times : ndarray, shape (n_blocks,)
        Availability time [s] of each block: its last sample's time plus the sensor delay.
    raw_var : ndarray, shape (n_blocks, 3)
        Sample variance (``ddof=1``) of the raw measured samples of each block, per signal
        [m^2, rad^2, rad^2/s^2].
    block : int
        Simulation steps per block.
    offset : ndarray, shape (n_blocks,), or None
        The adaptive law's compensated steering offset ``h^ / theta^`` [rad] at each
        block's availability step (:func:`compensated_offset`; None without the estimates).
    """

    u: FloatArray
    z: FloatArray
    vx: FloatArray
    times: FloatArray
    raw_var: FloatArray  # per block and signal, sample variance of the raw samples
    block: int
    offset: FloatArray | None = None


def block_layout(plant: Plant, sample_time: float) -> tuple[int, int, int]:
    """``(block, half, lag)``: steps per block, the block's shift back (half a block) and
    the sensor delay [steps]. Block ``j >= 1`` averages the measurements of the states at
    steps ``j block - half ... j block - half + block - 1`` (read ``lag`` steps later) and
    the nominal angles at steps ``j block ... j block + block - 1``.

    Parameters
    ----------
    plant
        The nominal models (simulation step ``dt`` and sensor delay).
    sample_time
        Block length [s], rounded to a whole number of simulation steps (at least one).
    """
    lag = 0 if plant.sensors is None else round(plant.sensors.delay / plant.dt)
    block = max(1, round(sample_time / plant.dt))
    return block, block // 2, lag


def block_count(n_ok: int, plant: Plant, sample_time: float) -> int:
    """Number of whole blocks in a run whose first ``n_ok`` steps are finite (raises if
    fewer than 2).

    Parameters
    ----------
    n_ok
        Number of leading simulation steps whose measurements and command are finite.
    plant
        The nominal models (simulation step ``dt`` and sensor delay).
    sample_time
        Block length [s].
    """
    block, _, lag = block_layout(plant, sample_time)
    n_blocks = (n_ok - lag - block) // block
    if n_blocks < 2:
        raise ScenarioError(f"the run is too short for diagnosis blocks of {sample_time} s",
                            key="diagnosis")
    return n_blocks


def make_blocks(result: SimulationResult, plant: Plant, sample_time: float,
                measured: FloatArray | None = None) -> Blocks:
    """Average the trace into blocks of ``sample_time``; ``measured`` replaces the
    measured signals (n, 3) of the trace, for tests of the detector alone.

    Parameters
    ----------
    result
        A simulation with ``delta_cmd``, ``vx`` and the measured ``y_meas``, ``psi_meas``,
        ``r_meas`` in its trace; only its steps before the first non-finite measurement
        or command are used.
    plant
        The nominal models (actuator limits, sensor delay, simulation step).
    sample_time
        Block length [s].
    measured
        Replacement measured signals (n, 3), ``y`` [m], ``psi`` [rad], ``r`` [rad/s], on
        the trace's grid; None: the trace's own.
    """
    n_all = len(result.t)
    z_raw = measured if measured is not None else np.column_stack(
        [result[c] for c in MEASURED])
    finite = np.isfinite(z_raw).all(axis=1) & np.isfinite(result["delta_cmd"])
    n_ok = int(np.argmin(finite)) if not finite.all() else n_all
    block, half, lag = block_layout(plant, sample_time)
    delta = nominal_angle(result["delta_cmd"][:n_ok], plant.limits, plant.dt)
    z_al = z_raw[lag:n_ok]  # z_al[k]: the state at sample k
    n_blocks = block_count(n_ok, plant, sample_time)
    j = np.arange(1, n_blocks + 1)
    starts = j * block - half
    idx = starts[:, None] + np.arange(block)[None, :]
    z = z_al[idx].mean(axis=1)
    var = z_al[idx].var(axis=1, ddof=1)
    u = delta[(j * block)[:, None] + np.arange(block)[None, :]].mean(axis=1)
    due = starts + block - 1 + lag  # the step each block is available at
    times = np.asarray(due * plant.dt, dtype=np.float64)
    offset = None
    if plant.adaptive:
        offset = compensated_offset(result["theta_hat"][due], result["h_hat"][due])
    return Blocks(u=u, z=z, vx=result["vx"][j * block], times=times, raw_var=var,
                  block=block, offset=offset)


def compensated_offset(theta: FloatArray, h: FloatArray) -> FloatArray:
    """The steering offset [rad] the adaptive law compensates, ``h^ / theta^``: eq. (18)
    steers ``v = (... - h^) / theta^``, so ``-h^ / theta^`` is the angle it adds for the
    lumped fault term ``h_f = g1 d`` of eq. (12) (``theta^``: the unprojected state,
    which the projection keeps in its bounds).

    Parameters
    ----------
    theta, h
        The estimates ``theta^`` [m/(s^2 rad)] and ``h^`` [m/s^2] (eqs. 15, 16).
    """
    return np.asarray(h / theta, dtype=np.float64)


def make_filter(plant: Plant, config: DiagnosisConfig, signals: tuple[str, ...], block: int
                ) -> LateralFilter:
    """The estimator of the residual group measuring ``signals``.

    Parameters
    ----------
    plant
        The nominal models (vehicle parameters, tyres, sensor noise, simulation step).
    config
        Monitor options (``estimator``, ``q_vy``, ``q_r``).
    signals
        The measured signals of the group, a subset of :data:`SIGNALS` in that order.
    block
        Simulation steps per block: the filter's sample time is ``block dt`` [s] and its
        measurement noise that of the mean of ``block`` samples.
    """
    std = [0.0, 0.0, 0.0]
    if plant.sensors is not None:
        std = [getattr(plant.sensors, SENSOR_CHANNEL[s]).std for s in SIGNALS]
    noise = NoiseModel(meas_std=tuple(block_std(s, block, f)  # type: ignore[arg-type]
                                      for s, f in zip(std, STD_FLOOR, strict=True)),
                       q_vy=config.q_vy, q_r=config.q_r)
    td = block * plant.dt
    if config.estimator == "kf":
        return LinearKalman(plant.params, signals, noise, td)
    return ExtendedKalman(plant.params, signals, noise, td, plant.tyres)


def residual_bank(blocks: Blocks, plant: Plant, config: DiagnosisConfig
                  ) -> dict[str, FilterOutput]:
    """Every residual group's filter output.

    Parameters
    ----------
    blocks
        The block-averaged input and measurements.
    plant
        The nominal models.
    config
        Monitor options.
    """
    return {g: make_filter(plant, config, sig, blocks.block).run(blocks.u, blocks.z, blocks.vx)
            for g, sig in GROUPS.items()}


def monitored(x: FloatArray, times: FloatArray, config: DiagnosisConfig) -> FloatArray:
    """The residual the detectors test: zero during the warm-up.

    Parameters
    ----------
    x
        Normalised residual, one value per block.
    times
        Availability time [s] of each block.
    config
        Monitor options (``warmup`` [s]).
    """
    return np.where(times < config.warmup, 0.0, x)


def n_residual_channels() -> int:
    """Number of scalar residuals of the bank (the channels of the tail fits)."""
    return sum(len(s) for s in GROUPS.values())


def n_channels(adaptive: bool = False) -> int:
    """Number of tests sharing the false-alarm budget: the scalar residuals, one stuck
    test per measured signal and, with ``adaptive``, the adaptive law's residual.

    Parameters
    ----------
    adaptive
        Whether the adaptive law's residual is tested (``Plant.adaptive``).
    """
    return n_residual_channels() + len(SIGNALS) + int(adaptive)


def adaptive_window_blocks(config: DiagnosisConfig) -> int:
    """The window of the adaptive law's residual test in blocks (at least 1).

    Parameters
    ----------
    config
        Monitor options (``adaptive_window``, ``sample_time`` [s]).
    """
    return max(1, round(config.adaptive_window / config.sample_time))


def adaptive_alarms(offset: FloatArray, times: FloatArray, level: float, window: int,
                    warmup: float, scale: float = ADAPTIVE.scale) -> np.ndarray:
    """The adaptive law's residual test: at block ``j`` after the warm-up, alarm when
    ``|offset[j] - offset[j - n]| / scale > level``, ``n = min(window, blocks since the
    test's restart)``; restarted at the first tested block (the end of the warm-up) and at
    every alarm (the next block is compared with the alarm's).

    A windowed test for a change of the compensated offset (the adaptive estimates move
    when the plant's input gain or offset changes: an actuator fault; also, through the
    closed loop, when a biased sensor makes the controller steer).

    Parameters
    ----------
    offset
        The compensated steering offset per block [rad] (:func:`compensated_offset`).
    times
        Availability time [s] of each block.
    level
        Threshold on the normalised change.
    window
        Window [blocks] (:func:`adaptive_window_blocks`).
    warmup
        Blocks before this time [s] are not tested.
    scale
        Normalisation [rad] (the fault-free RMS of the change over ``window``).
    """
    flags = np.zeros(len(offset), dtype=bool)
    n = 0
    for j in range(len(offset)):
        if times[j] < warmup:
            continue
        x = (offset[j] - offset[j - n]) / scale if n > 0 else 0.0
        if abs(x) > level:
            flags[j] = True
            n = 0  # restart: the next block is compared with this one
        n = min(n + 1, window)
    return flags


def raw_std(plant: Plant) -> tuple[float, ...]:
    """Noise standard deviation of each raw measured signal (0: ideal, no stuck test).

    Parameters
    ----------
    plant
        The nominal models; its sensors give ``y`` [m], ``psi`` [rad], ``r`` [rad/s] (all
        0 without sensors).
    """
    if plant.sensors is None:
        return (0.0,) * len(SIGNALS)
    return tuple(getattr(plant.sensors, SENSOR_CHANNEL[s]).std for s in SIGNALS)


def stuck_level(config: DiagnosisConfig, plant: Plant, block: int) -> float:
    """Alarm level ``q`` of the stuck test: the ``alpha`` quantile of chi-square with
    ``block - 1`` degrees of freedom, ``alpha = Td / (n T)`` per block of ``Td`` [s] (the
    test's share ``1 / (n T)`` of the false-alarm rate, as the residual channels get).

    Parameters
    ----------
    config
        Monitor options (``false_alarm_interval`` ``T`` [s]).
    plant
        The nominal models (simulation step ``dt`` [s]; ``Td = block dt``).
    block
        Raw samples per block, at least 2.
    """
    alpha = block * plant.dt / (n_channels(plant.adaptive) * config.false_alarm_interval)
    return float(scipy.stats.chi2.ppf(alpha, block - 1))


def stuck_statistic(var: FloatArray, std: float, block: int) -> FloatArray:
    """``(n - 1) s^2 / sigma^2`` of the blocks' raw sample variances ``var``: chi-square with
    ``n - 1 = block - 1`` degrees of freedom for white noise of ``std`` on a constant signal,
    larger when the signal moves within the block; 0 for a sensor that stopped varying.

    Parameters
    ----------
    var
        Sample variance (``ddof=1``) of the raw samples of each block, in the signal's
        unit squared.
    std
        Noise standard deviation of the raw signal, in its unit (m, rad or rad/s), > 0.
    block
        Raw samples per block.
    """
    return (block - 1) * var / (std * std)


def stuck_tested(plant: Plant, block: int) -> tuple[bool, ...]:
    """Which signals get a stuck test: a noisy sensor and at least two samples per block.

    Parameters
    ----------
    plant
        The nominal models (sensor noise).
    block
        Raw samples per block.
    """
    return tuple(std > 0.0 and block >= 2 for std in raw_std(plant))


def bank_residuals(blocks: Blocks, plant: Plant, config: DiagnosisConfig
                   ) -> dict[str, FloatArray]:
    """The tested signals over ``blocks``: each group's normalised residuals
    ``res_GROUP_SIGNAL`` (zero in the warm-up), each stuck test's statistic
    ``res_stuck_SIGNAL`` (:func:`stuck_statistic`) and, with the adaptive estimates, the
    compensated offset ``res_adaptive`` [rad] (:func:`compensated_offset`).

    Parameters
    ----------
    blocks
        The block-averaged input and measurements.
    plant
        The nominal models.
    config
        Monitor options.
    """
    residuals: dict[str, FloatArray] = {}
    for group, out in residual_bank(blocks, plant, config).items():
        for i, sig in enumerate(GROUPS[group]):
            residuals[f"res_{group}_{sig}"] = monitored(out.normalised[:, i], blocks.times,
                                                        config)
    tested = stuck_tested(plant, blocks.block)
    for col, (sig, std) in enumerate(zip(SIGNALS, raw_std(plant), strict=True)):
        if tested[col]:
            residuals[f"res_stuck_{sig}"] = stuck_statistic(blocks.raw_var[:, col], std,
                                                            blocks.block)
    if blocks.offset is not None:
        residuals[f"res_{ADAPTIVE_GROUP}"] = blocks.offset
    return residuals


def bank_detect(residuals: dict[str, FloatArray], times: FloatArray, plant: Plant,
                config: DiagnosisConfig, block: int) -> dict[str, np.ndarray]:
    """Alarm flags ``alarm_GROUP`` (any of the group's channels), ``alarm_stuck-SIGNAL``
    and ``alarm_adaptive`` (:func:`adaptive_alarms`) of :func:`bank_residuals` at the
    thresholds of ``config``.

    Parameters
    ----------
    residuals
        The tested signals of :func:`bank_residuals`.
    times
        Availability time [s] of each sample.
    plant
        The nominal models (for the stuck test's level).
    config
        Monitor options (``method``, ``false_alarm_interval``, ``nu``, ``window``,
        ``warmup``).
    block
        Raw samples per block.
    """
    h = threshold(config.method, config.false_alarm_interval, n_channels(plant.adaptive))
    alarms: dict[str, np.ndarray] = {}
    for group, signals in GROUPS.items():
        flags = np.zeros(len(times), dtype=bool)
        for sig in signals:
            found: Detection = detect(residuals[f"res_{group}_{sig}"], config.method, h,
                                      config.nu, config.window)
            flags[found.alarms] = True
        alarms[f"alarm_{group}"] = flags
    q = stuck_level(config, plant, block)
    for sig in SIGNALS:
        if f"res_stuck_{sig}" in residuals:
            alarms[f"alarm_{STUCK_PREFIX}{sig}"] = ((residuals[f"res_stuck_{sig}"] < q)
                                                   & (times >= config.warmup))
    if plant.adaptive:
        level = adaptive_threshold(config.false_alarm_interval, n_channels(True))
        alarms[f"alarm_{ADAPTIVE_GROUP}"] = adaptive_alarms(
            residuals[f"res_{ADAPTIVE_GROUP}"], times, level, adaptive_window_blocks(config),
            config.warmup)
    return alarms


def bank_alarms(blocks: Blocks, plant: Plant, config: DiagnosisConfig
                ) -> tuple[dict[str, FloatArray], dict[str, np.ndarray]]:
    """Offline residuals and alarm flags of every group and stuck test over ``blocks``.

    Parameters
    ----------
    blocks
        The block-averaged input and measurements.
    plant
        The nominal models.
    config
        Monitor options.
    """
    residuals = bank_residuals(blocks, plant, config)
    return residuals, bank_detect(residuals, blocks.times, plant, config, blocks.block)


def conclude(times: FloatArray, residuals: dict[str, FloatArray],
             alarms: dict[str, np.ndarray], config: DiagnosisConfig,
             onset: float | None = None) -> DiagnosisReport:
    """Detection, false alarms and isolation from the alarm flags (offline and online).

    Parameters
    ----------
    times
        Availability time [s] of each sample.
    residuals
        The tested signals, stored in the report.
    alarms
        Alarm flags of every group and stuck test, on ``times``.
    config
        Monitor options (``isolation_window`` [s]).
    onset
        Onset [s] of the first fault, if known; None: every alarm is false.
    """
    any_alarm = np.logical_or.reduce(list(alarms.values()))
    alarm_times = times[any_alarm]
    if onset is None:  # fault-free: every alarm is false; the first is still reported
        false_alarms, after = int(alarm_times.size), alarm_times
    else:
        false_alarms = int(np.count_nonzero(alarm_times < onset - 1e-12))
        after = alarm_times[alarm_times >= onset - 1e-12]
    if after.size == 0:
        return DiagnosisReport(times, residuals, alarms, alarm_times, None, None, None,
                               false_alarms)
    t_det = float(after[0])
    window = (times >= t_det - 1e-12) & (times <= t_det + config.isolation_window + 1e-12)
    fired = tuple(int(alarms[f"alarm_{g}"][window].any()) for g in ISOLATION_GROUPS)
    stuck = tuple(s for s in SIGNALS if f"alarm_{STUCK_PREFIX}{s}" in alarms
                  and alarms[f"alarm_{STUCK_PREFIX}{s}"][window].any())  # tested signals
    adaptive = f"alarm_{ADAPTIVE_GROUP}" in alarms and bool(
        alarms[f"alarm_{ADAPTIVE_GROUP}"][window].any())
    return DiagnosisReport(times, residuals, alarms, alarm_times, t_det,
                           None if onset is None else t_det - onset,
                           classify(fired, stuck, adaptive),  # type: ignore[arg-type]
                           false_alarms, fired)  # type: ignore[arg-type]


def diagnose(result: SimulationResult, plant: Plant, config: DiagnosisConfig,
             onset: float | None = None, measured: FloatArray | None = None
             ) -> DiagnosisReport:
    """Detect and isolate a fault in ``result``.

    Parameters
    ----------
    result
        A simulation with ``delta_cmd``, ``vx`` and the measured signals in its trace.
    plant
        The nominal models.
    config
        Monitor options.
    onset
        Onset [s] of the first fault, if known (for the false-alarm and delay counts).
    measured
        Replacement measured signals (n, 3), ``y, psi, r``: a fault added downstream of the
        sensors, to test the monitor alone.
    """
    blocks = make_blocks(result, plant, config.sample_time, measured)
    residuals, alarms = bank_alarms(blocks, plant, config)
    return conclude(blocks.times, residuals, alarms, config, onset)
