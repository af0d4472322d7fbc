"""The monitor online, in the closed loop: one update per integration step, and the virtual
sensor of the reconfiguration (issue 13).

:class:`OnlineMonitor` is called by the simulation once per step, at the first RK4 stage,
after the sensors (:attr:`ohmdrive.sim.simulate.ClosedLoop.monitor`), with the measurement
the sensors gave and the steering command of the previous step. Its per-step computation is
the compiled leaf :func:`~ohmdrive.diagnosis.leaves.monitor_step`, the one the batch kernel
composes: it builds the same blocks as the offline
:func:`~ohmdrive.diagnosis.monitor.make_blocks` as soon as their data has arrived (block
``j`` at step ``j block + block - half - 1 + lag``), runs the residual bank's filters (the
steady-state Kalman filters, or the extended ones with ``estimator = "ekf"``), the
streaming detectors and the adaptive law's residual on them, and returns what the
controller reads:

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

from ohmdrive.compiled import compiled
from ohmdrive.diagnosis.estimators import SIGNALS, SPEED_GRID, FloatArray
from ohmdrive.diagnosis.leaves import monitor_step, read_virtual
from ohmdrive.diagnosis.monitor import (
    DiagnosisConfig,
    DiagnosisReport,
    Plant,
    block_count,
    conclude,
    stuck_tested,
)
from ohmdrive.diagnosis.packing import (
    B_ADAPT,
    H_BLOCK,
    H_GMIN,
    H_NGRID,
    H_SBLK,
    LABELS,
    N_GROUPS,
    N_RESIDUALS,
    O_BITS,
    O_OFFSET,
    O_RES,
    O_STAT,
    O_TIME,
    S_DECIDED,
    S_LABEL,
    S_NOK,
    S_STEP,
    S_STOPPED,
    S_VIRTUAL,
    grid_index,
    initial_state,
    pack_monitor,
    residual_names,
)
from ohmdrive.vehicle.base import Measurement, measurement_array, measurement_of


class OnlineMonitor:
    """The fault monitor as a per-step callable for :class:`~ohmdrive.sim.simulate.ClosedLoop`.

    Parameters
    ----------
    plant
        The nominal models of the car.
    config
        Monitor options; ``config.reconfigure`` switches the virtual sensor on,
        ``config.estimator`` chooses the filters (``kf`` or ``ekf``, both compiled).
    speed_range
        Lowest and highest speed [m/s] of the run, for the grid of filter gains (None:
        grown as the speeds arrive).
    """

    def __init__(self, plant: Plant, config: DiagnosisConfig,
                 speed_range: tuple[float, float] | None = None) -> None:
        self.plant, self.config = plant, config
        self._range = speed_range
        self.p = pack_monitor(plant, config, speed_range or (10.0, 10.0))
        self.s = initial_state(self.p)
        self._step = compiled(monitor_step)
        self._read_virtual = compiled(read_virtual)
        tested = stuck_tested(plant, int(self.p[H_BLOCK]))
        self._res_names, self._alarm_names = residual_names(tested, plant.adaptive)
        self._stat_cols = [c for c, on in enumerate(tested) if on]
        self.times: list[float] = []  # per block
        self.residuals: dict[str, list[float]] = {name: [] for name in self._res_names}
        self.alarms: dict[str, list[bool]] = {name: [] for name in self._alarm_names}

    def _cover(self, vx: float) -> None:
        """Grow the packed grid of gains to the speed ``vx`` [m/s] if it is outside."""
        lo, n = int(self.p[H_GMIN]), int(self.p[H_NGRID])
        gi = grid_index(vx)
        if lo <= gi < lo + n:
            return
        grid = (min(lo, gi) * SPEED_GRID, max(lo + n - 1, gi) * SPEED_GRID)
        self.p = pack_monitor(self.plant, self.config, grid)

    def __call__(self, t: float, sensed: Measurement, command: float,
                 theta: float = math.nan, h: float = math.nan) -> Measurement:
        """One step: take the sensed measurement at time ``t`` [s], the previous step's
        steering command ``command`` [rad] (NaN at the first step) and the adaptive
        estimates of the step's state; return what the controller reads.

        Parameters
        ----------
        t
            Time [s].
        sensed
            The sensors' measurement.
        command
            The previous step's steering command [rad].
        theta, h
            The adaptive law's ``theta^`` and ``h^`` (rbf-ftc: needed when
            ``plant.adaptive``; NaN otherwise).
        """
        if self._range is None and int(self.s[S_STEP]) % int(self.p[H_BLOCK]) == 0 \
                and math.isfinite(sensed.vx):
            self._cover(sensed.vx)
        ms = measurement_array(sensed)
        if self._step(ms, float(command), float(theta), float(h), self.p, self.s):
            self._record()
        if int(self.s[S_VIRTUAL]) < 0:
            return sensed
        self._read_virtual(ms, self.p, self.s)
        return measurement_of(ms)

    def _record(self) -> None:
        """Append the block just processed: its time, residuals and configuration 0's
        alarm flags."""
        out = int(self.p[H_SBLK])
        self.times.append(float(self.s[out + O_TIME]))
        values = [*self.s[out + O_RES: out + O_RES + N_RESIDUALS].tolist(),
                  *(float(self.s[out + O_STAT + c]) for c in self._stat_cols)]
        if self.plant.adaptive:
            values.append(float(self.s[out + O_OFFSET]))
        for name, v in zip(self._res_names, values, strict=True):
            self.residuals[name].append(v)
        bits = int(self.s[out + O_BITS])
        flags = [bool(bits >> g & 1) for g in range(N_GROUPS)]
        flags += [bool(bits >> (N_GROUPS + c) & 1) for c in self._stat_cols]
        if self.plant.adaptive:
            flags.append(bool(bits >> B_ADAPT & 1))
        for name, flag in zip(self._alarm_names, flags, strict=True):
            self.alarms[name].append(flag)

    @property
    def label(self) -> str | None:
        """The online isolation, once the isolation window has closed (else None)."""
        return LABELS[int(self.s[S_LABEL])] if self.s[S_DECIDED] else None

    @property
    def virtual(self) -> str | None:
        """The signal the controller reads from the estimator (None: the sensors')."""
        v = int(self.s[S_VIRTUAL])
        return None if v < 0 else SIGNALS[v]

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
        n_ok = int(self.s[S_NOK]) if self.s[S_STOPPED] else int(self.s[S_STEP])
        return self._conclude(onset, block_count(n_ok, self.plant, self.config.sample_time))
