"""Simulation results as named signals (after python-control's ``TimeResponseData``)."""

from __future__ import annotations

import io
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ohmdrive.faults import ActuatorFault, Fault
from ohmdrive.outputs import write_text_atomic

if TYPE_CHECKING:
    import pandas as pd

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SimulationResult(Mapping[str, FloatArray]):
    """Time histories of one closed-loop simulation, addressed by name.

    Signals (each an array over :attr:`t`):

    - ``t`` [s]; ``y_ref``, ``y_ref_dot``, ``y_ref_ddot``: reference and its derivatives
      (NaN for open-loop manoeuvres);
    - ``y`` [m], ``y_dot`` [m/s]: the tracked lateral position x1 and its rate x2
      (``paper``: the model's ``y``; ``bicycle``: the global ``Y``); ``error = y - y_ref``;
    - every plant state by its model name (``paper``: ``vy, psi, r``; ``bicycle``:
      ``X, Y, vy, psi, r``) and ``vx`` [m/s];
    - ``delta_cmd`` [rad]: the controller's command v; ``delta`` [rad]: the road-wheel angle
      applied (after fault and limits);
    - ``y_meas`` [m], ``psi_meas`` [rad], ``r_meas`` [rad/s]: the measured lateral position,
      yaw angle and yaw rate the controller saw (after sensor noise, bias and delay);
    - ``theta_hat``, ``h_hat``, ``w_norm``: the adaptive estimates (rbf-ftc only);
    - ``theta_f = g1 p`` and ``h_f = g1 d`` (eq. 12) and ``p``, ``d``: the true fault
      (the actuator faults composed, ``u = p v + d``); ``stuck`` (1 while the angle is
      locked) when a fault that locks it is injected; ``fault_<signal>`` (the error a
      sensor fault adds to what the controller sees) and ``valid_<signal>`` (0 during a
      dropout) for each signal with a sensor fault.

    Attributes
    ----------
    signals : dict of str to ndarray
        The signals above, in column order.
    model, controller : str
        Model and controller kinds.
    fault : ActuatorFault or None
        The fault that was injected, if any.
    states : ndarray, shape (len(t), n)
        Full augmented state (plant, actuator, controller) at every sample.
    state_names : tuple of str
        Names of the columns of :attr:`states`.
    diverged_at : float or None
        Time [s] the run diverged and stopped (later samples are NaN), or None.
    diagnostics : dict of str to float
        The controller's run counters (``Controller.diagnostics``; MPC: solves, infeasible QPs).
    faults : tuple of Fault
        Every injected fault that changes something (``[fault]`` and ``[[faults]]``).
    """

    signals: dict[str, FloatArray]
    model: str
    controller: str
    fault: ActuatorFault | None
    states: FloatArray = field(repr=False)
    state_names: tuple[str, ...]
    diverged_at: float | None = None
    diagnostics: dict[str, float] = field(default_factory=dict)
    faults: tuple[Fault, ...] = ()

    @property
    def fault_onset(self) -> float | None:
        """Earliest onset [s] of the injected faults (``fault`` and ``faults``), or None."""
        onsets = [f.t for f in self.faults] + ([self.fault.t] if self.fault else [])
        return min(onsets) if onsets else None

    @property
    def t(self) -> FloatArray:
        """Sample times [s]."""
        return self.signals["t"]

    def __getitem__(self, name: str) -> FloatArray:
        return self.signals[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.signals)

    def __len__(self) -> int:
        return len(self.signals)

    def state(self, name: str) -> FloatArray:
        """History of one augmented-state component by name.

        Parameters
        ----------
        name
            A name of :attr:`state_names`.
        """
        return self.states[:, self.state_names.index(name)]

    def to_dataframe(self) -> pd.DataFrame:
        """All signals as a pandas DataFrame, one column per signal."""
        import pandas as pd

        return pd.DataFrame(self.signals)

    def to_csv(self, path: str | Path) -> None:
        """Write the signals as CSV, atomically.

        Parameters
        ----------
        path
            Target file.
        """
        buf = io.StringIO()
        self.to_dataframe().to_csv(buf, index=False, float_format="%.9g")
        write_text_atomic(path, buf.getvalue())
