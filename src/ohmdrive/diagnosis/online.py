"""The monitor online, in the closed loop: one update per integration step, and the virtual
sensor of the reconfiguration (issue 13).

:class:`OnlineMonitor` is called by the simulation once per step, at the first RK4 stage,
after the sensors (:attr:`ohmdrive.sim.simulate.ClosedLoop.monitor`), with the measurement
the sensors gave and the steering command of the previous step. It builds the same blocks as
the offline :func:`~ohmdrive.diagnosis.monitor.make_blocks` as soon as their data has
arrived (block ``j`` at step ``j block + block - half - 1 + lag``), runs the same filter
steps and the streaming detectors on them, and returns what the controller reads:

- before a sensor fault is isolated, or with ``reconfigure`` off, the sensed measurement;
- with ``reconfigure`` on, as soon as the signature collected since the first alarm is a
  complete sensor signature (``sensor-*:S``: the stuck test of ``S``, or the two residual
  groups that read ``S`` and not the one that leaves it out), the sensed measurement with
  ``S`` replaced by the estimator's value (the virtual sensor), held until the next block.
  The choice is tentative while the isolation window is open (a later alarm can complete a
  different signature, e.g. the actuator's: then the controller goes back to the sensor)
  and final when it closes, with the offline monitor's label:

  - ``psi`` or ``r``: the a posteriori estimate of the filter that leaves ``S`` out
    (``no-psi`` estimates ``psi`` from ``y`` and ``r`` through ``Y' = vx psi + vy``;
    ``no-r`` estimates ``r`` from ``y`` and ``psi``);
  - ``y``: no filter without ``y`` estimates ``Y`` (it is unobservable from ``psi`` and
    ``r``), so ``Y`` is dead-reckoned, ``Y' = vx psi + vy`` with the ``no-y`` filter's
    estimates, from the ``all`` filter's ``Y`` at ``anchor_lookback`` before the first alarm
    (before the fault, for a fault detected within that time).

An actuator label changes nothing: the adaptive controller keeps compensating. The
monitor's own inputs are the raw sensed measurements, never the virtual ones, so its
residuals, alarms and report are those of the offline monitor on the trace's ``y_meas``,
``psi_meas``, ``r_meas`` and ``delta_cmd`` (``tests/diagnosis/test_online.py``).
"""

from __future__ import annotations

import math

import numpy as np

from ohmdrive.diagnosis.calibration import threshold
from ohmdrive.diagnosis.detection import CusumStream, GlrStream, stream
from ohmdrive.diagnosis.estimators import SIGNALS, FloatArray
from ohmdrive.diagnosis.isolation import GROUPS, ISOLATION_GROUPS, STUCK_PREFIX, classify
from ohmdrive.diagnosis.monitor import (
    DiagnosisConfig,
    DiagnosisReport,
    Plant,
    block_count,
    block_layout,
    conclude,
    make_filter,
    n_channels,
    nominal_step,
    raw_std,
    stuck_level,
    stuck_tested,
)
from ohmdrive.vehicle.base import Measurement

ANCHOR_LOOKBACK = 0.5  # s: the dead-reckoned virtual y starts this long before the alarm


class OnlineMonitor:
    """The fault monitor as a per-step callable for :class:`~ohmdrive.sim.simulate.ClosedLoop`.

    Parameters
    ----------
    plant
        The nominal models of the car.
    config
        Monitor options; ``config.reconfigure`` switches the virtual sensor on.
    """

    def __init__(self, plant: Plant, config: DiagnosisConfig) -> None:
        self.plant, self.config = plant, config
        self.block, self.half, self.lag = block_layout(plant, config.sample_time)
        self._due = self.block - self.half - 1 + self.lag  # block j is due at j block + _due
        self.filters = {g: make_filter(plant, config, sig, self.block)
                        for g, sig in GROUPS.items()}
        h = threshold(config.method, config.false_alarm_interval, n_channels())
        self.detectors: dict[str, CusumStream | GlrStream] = {
            f"{g}_{s}": stream(config.method, h, config.nu, config.window)
            for g, sig in GROUPS.items() for s in sig}
        self.stuck_q = stuck_level(config, plant, self.block)
        self.std = raw_std(plant)
        self.tested = stuck_tested(plant, self.block)
        self.z: list[tuple[float, float, float]] = []  # raw measurements, per step
        self.vx: list[float] = []
        self.delta: list[float] = []  # nominal road-wheel angle, per step, as far as known
        self.n_ok: int | None = None  # first step with non-finite data
        self.times: list[float] = []  # per block
        self.residuals: dict[str, list[float]] = {f"res_{k}": [] for k in self.detectors}
        self.alarms: dict[str, list[bool]] = {f"alarm_{g}": [] for g in GROUPS}
        for s, on in zip(SIGNALS, self.tested, strict=True):
            if on:
                self.residuals[f"res_stuck_{s}"] = []
                self.alarms[f"alarm_{STUCK_PREFIX}{s}"] = []
        self.t_det: float | None = None
        self.decided = False
        self.label: str | None = None  # the online isolation (at the window's close)
        self.virtual: str | None = None  # the signal the controller reads from the estimator
        self.switched_at: float | None = None  # when it started to [s]
        self.value = math.nan  # the virtual sensor's value
        self.y_dr: list[float] = []  # dead-reckoned Y per block (no-y filter) [m]
        self.y_all: list[float] = []  # the all filter's Y per block [m]
        self._prev_no_y = (0.0, 0.0)  # the no-y filter's (vy, psi) at the previous block
        self._anchor = 0  # the block the dead-reckoned y starts from
        self._fired = [0, 0, 0]  # the isolation signature since the detection
        self._stuck: set[str] = set()  # the signals whose stuck test fired since then

    def __call__(self, t: float, sensed: Measurement, command: float) -> Measurement:
        """One step: take the sensed measurement at time ``t`` [s] and the previous step's
        steering command ``command`` [rad] (NaN at the first step); return what the
        controller reads."""
        k = len(self.z)
        z = (sensed.pos, sensed.yaw, sensed.yaw_rate)
        if self.n_ok is None:
            if k > 0 and not math.isfinite(command):
                self.n_ok = k - 1
            elif not all(math.isfinite(v) for v in z):
                self.n_ok = k
        self.z.append(z)
        self.vx.append(sensed.vx)
        if self.n_ok is None:
            self._actuator(k, command)
            j, rest = divmod(k - self._due, self.block)
            if rest == 0 and j >= 1:
                self._block(j, k * self.plant.dt)
        return self._read(sensed)

    def _actuator(self, k: int, command: float) -> None:
        """Extend the nominal angles with the command of step ``k - 1``."""
        limits = self.plant.limits
        if limits is None:  # the angle of a step is its own command
            if k > 0:
                self.delta.append(command)
            return
        self.delta.append(0.0 if k == 0 else nominal_step(self.delta[-1], command, limits,
                                                          self.plant.dt))

    def _block(self, j: int, t: float) -> None:
        """Filter, test and decide on block ``j``, available at ``t`` [s]."""
        b = self.block
        lo = self.lag + j * b - self.half
        zb = np.array(self.z[lo: lo + b])
        z = zb.mean(axis=0)
        vx = self.vx[j * b]
        u_prev = float(np.mean(np.array(self.delta[(j - 1) * b: j * b])))
        vx_prev = self.vx[(j - 1) * b]
        warm = t < self.config.warmup
        hit = False
        for g, f in self.filters.items():
            if j == 1:
                f.start(z)
            else:
                f.predict(u_prev, vx_prev)
            e, std, _ = f.correct(z, vx)
            fired = False
            for i, s in enumerate(GROUPS[g]):
                x = 0.0 if warm else float(e[i] / std[i])
                self.residuals[f"res_{g}_{s}"].append(x)
                fired |= self.detectors[f"{g}_{s}"].update(x)[1]
            self.alarms[f"alarm_{g}"].append(fired)
            hit |= fired
        var = zb.var(axis=0, ddof=1) if b >= 2 else np.zeros(len(SIGNALS))
        for c, s in enumerate(SIGNALS):
            if self.tested[c]:
                stat = (b - 1) * float(var[c]) / (self.std[c] * self.std[c])
                self.residuals[f"res_stuck_{s}"].append(stat)
                stuck = stat < self.stuck_q and not warm
                self.alarms[f"alarm_{STUCK_PREFIX}{s}"].append(stuck)
                hit |= stuck
        self.times.append(t)
        self._dead_reckon(j, vx_prev)
        if hit and self.t_det is None:
            self.t_det = t
        if not self.decided and self.t_det is not None:
            if t > self.t_det + self.config.isolation_window + 1e-12:
                self._decide(self._conclude(None).isolated, final=True)
            else:
                self._collect()
                self._decide(classify(tuple(self._fired), tuple(  # type: ignore[arg-type]
                    s for s in SIGNALS if s in self._stuck)), final=False)
        if self.virtual is not None:
            self.value = self._virtual_value()

    def _dead_reckon(self, j: int, vx_prev: float) -> None:
        """Advance the dead-reckoned ``Y`` over the last block (``Y' = vx psi + vy``)."""
        no_y, full = self.filters["no-y"], self.filters["all"]
        if j == 1:
            self.y_dr.append(0.0)
        else:
            vy, psi = self._prev_no_y
            self.y_dr.append(self.y_dr[-1] + no_y.td * (vx_prev * psi + vy))
        self._prev_no_y = (float(no_y.x[no_y.states.index("vy")]),
                           float(no_y.x[no_y.states.index("psi")]))
        self.y_all.append(float(full.x[full.states.index("Y")]))

    def _collect(self) -> None:
        """Add the latest block's alarms to the signature collected since the detection."""
        for n, g in enumerate(ISOLATION_GROUPS):
            self._fired[n] |= int(self.alarms[f"alarm_{g}"][-1])
        for s in SIGNALS:
            flags = self.alarms.get(f"alarm_{STUCK_PREFIX}{s}")
            if flags and flags[-1]:
                self._stuck.add(s)

    def _decide(self, label: str | None, final: bool) -> None:
        """Switch to (or back from) the virtual sensor on ``label``: tentatively while the
        isolation window is open (a complete sensor signature so far), for good once it
        has closed (``final``: the offline monitor's label)."""
        if final:
            self.decided, self.label = True, label
        if not self.config.reconfigure:
            return
        signal = label.split(":")[1] if label and label.startswith("sensor-") else None
        if signal is None and not final:
            return  # an incomplete or actuator signature so far: keep the current choice
        if signal != self.virtual:
            self.virtual = signal
            self.switched_at = self.times[-1] if signal is not None else None
            det = self.times.index(self.t_det)  # type: ignore[arg-type]
            self._anchor = max(0, det - round(ANCHOR_LOOKBACK / self.filters["all"].td))

    def _virtual_value(self) -> float:
        """The estimator's value of the isolated signal at the latest block."""
        if self.virtual == "y":
            a = self._anchor
            return self.y_all[a] + self.y_dr[-1] - self.y_dr[a]
        f = self.filters[f"no-{self.virtual}"]
        return float(f.x[f.states.index(self.virtual)])

    def _read(self, sensed: Measurement) -> Measurement:
        if self.virtual is None:
            return sensed
        pos, yaw, rate = sensed.pos, sensed.yaw, sensed.yaw_rate
        if self.virtual == "y":
            pos = self.value
        elif self.virtual == "psi":
            yaw = self.value
        else:
            rate = self.value
        return sensed.with_lateral(pos, sensed.vel, yaw, rate)

    def _conclude(self, onset: float | None, n: int | None = None) -> DiagnosisReport:
        arrays: dict[str, FloatArray] = {k: np.array(v[:n], dtype=np.float64)
                                         for k, v in self.residuals.items()}
        flags = {k: np.array(v[:n], dtype=bool) for k, v in self.alarms.items()}
        return conclude(np.array(self.times[:n], dtype=np.float64), arrays, flags,
                        self.config, onset)

    def report(self, onset: float | None = None) -> DiagnosisReport:
        """The report over the run so far (the offline monitor's on the same data).

        Parameters
        ----------
        onset
            Onset [s] of the first fault, if known.
        """
        n_ok = self.n_ok if self.n_ok is not None else len(self.z)
        return self._conclude(onset, block_count(n_ok, self.plant, self.config.sample_time))
