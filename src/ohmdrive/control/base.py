"""The controller interface and the backstepping error coordinates both designs share."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ohmdrive.compiled import compiled
from ohmdrive.errors import ScenarioError
from ohmdrive.planning.path import NO_PATH
from ohmdrive.reference import N_REFERENCE, R_ACC, R_JERK, R_POS, R_VEL, ReferenceSample
from ohmdrive.vehicle.base import (
    M_AX,
    M_POS,
    M_R,
    M_VEL,
    M_VX,
    M_YAW,
    N_NOMINAL,
    NOM_F1,
    NOM_F2,
    NOM_G1,
    NOM_G2,
    Measurement,
    measurement_array,
)

FloatArray = NDArray[np.float64]


ControllerLaw = Callable[..., float]
"""A controller's compiled leaf: ``law(t, z, ic, m, ref, nom, p, path, dz, work) -> v``.

``z`` is the augmented state with the controller's states from ``z[ic]`` (in
:attr:`Controller.state_names` order), ``m`` the measurement array the controller reads
(:data:`~ohmdrive.vehicle.base.MEASUREMENT_LAYOUT`), ``ref`` the reference array
(:data:`~ohmdrive.reference.REFERENCE_LAYOUT`), ``nom`` the plant model's nominal
``(f1, g1, f2, g2)`` at ``m``, ``p`` the controller's :meth:`Controller.packed` parameters,
``path`` the scenario's packed path (:attr:`ohmdrive.planning.Path.packed`). It writes the
derivatives of its states into ``dz[ic:]`` and returns the steering command [rad];
``work`` is scratch space of :attr:`Controller.work_size` floats (a law allocates nothing).
"""


class Controller(ABC):
    """A lateral controller: a command from measurements and a reference, and its own states.

    A controller never sees the plant's internals or the true fault. ``preview_time`` [s]
    says which output it tracks (:func:`preview`; 0: the CG).

    A controller with a compiled definition names it in :attr:`law` and packs its
    parameters in :meth:`packed`; :meth:`evaluate` then runs that leaf
    (:func:`evaluate_law`), and the batch runner composes the same leaf.
    """

    kind: str
    state_names: tuple[str, ...] = ()
    preview_time: float = 0.0
    law: ClassVar[ControllerLaw | None] = None
    #: Names of the states the batch runner's ``estimates`` failure check bounds.
    estimate_states: ClassVar[tuple[str, ...]] = ()

    @property
    def leaf(self) -> ControllerLaw | None:
        """The leaf both runners compile: :attr:`law`, or a copy of it specialised for this
        instance (a structural size as a compile-time constant)."""
        return type(self).law

    def packed(self) -> FloatArray:
        """The parameters of :attr:`law` (empty by default)."""
        return np.zeros(0)

    @property
    def work_size(self) -> int:
        """Floats of scratch space :attr:`law` needs (0 by default)."""
        return 0

    def packed_path(self) -> FloatArray:
        """The packed path :attr:`law` reads (flat at 0 by default)."""
        return np.array(NO_PATH)

    @property
    def _packed_params(self) -> FloatArray:
        return self._memo("_packed_params_memo", self.packed)

    @property
    def _packed_path(self) -> FloatArray:
        return self._memo("_packed_path_memo", self.packed_path)

    def repack(self) -> None:
        """Forget the packed parameters (a controller whose :meth:`packed` changed)."""
        self.__dict__.pop("_packed_params_memo", None)

    def _memo(self, key: str, make: Callable[[], FloatArray]) -> FloatArray:
        value: FloatArray | None = self.__dict__.get(key)
        if value is None:
            value = np.ascontiguousarray(make(), dtype=np.float64)
            self.__dict__[key] = value
        return value

    def initial_state(self) -> FloatArray:
        """Initial controller state (adaptive estimates)."""
        return np.zeros(len(self.state_names))

    def sample(self, t: float, m: Measurement, ref: ReferenceSample | None) -> None:
        """Called once at the start of every integration step with its measurement.

        A sampled-data controller (MPC) computes and holds its command here; continuous
        controllers ignore it.

        Parameters
        ----------
        t
            Time of the step [s].
        m
            Measurement at the start of the step.
        ref
            Reference sample (None for an open-loop manoeuvre).
        """
        return None

    def diagnostics(self) -> dict[str, float]:
        """Counters of the run so far (MPC: solves, infeasible QPs), added to the metrics."""
        return {}

    @abstractmethod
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


_NO_STATE: FloatArray = np.zeros(0)


def no_state() -> FloatArray:
    """The (empty) state derivative of a controller without states."""
    return _NO_STATE


@dataclass(frozen=True, slots=True)
class TrackingErrors:
    """Backstepping error coordinates.

    ``e1 = x1 - x_d``, ``alpha = -k1 e1 + x_d'``, ``e2 = x2 - alpha`` and the part of the
    control law both designs share, ``nu = -k2 e2 - e1 - k1 e1' + x_d''``
    (eq. 18 with the corrected ``-e1`` term: paper-notes section 3).
    """

    e1: float
    e2: float
    nu: float


def error_values(pos: float, vel: float, ref_pos: float, ref_vel: float, ref_acc: float,
                 k1: float, k2: float) -> tuple[float, float, float]:
    """``(e1, e2, nu)`` (scalar kernel, shared with the batch runner).

    Parameters
    ----------
    pos
        Tracked lateral position [m].
    vel
        Its rate [m/s].
    ref_pos
        Reference position [m].
    ref_vel
        Reference velocity [m/s].
    ref_acc
        Reference acceleration [m/s^2].
    k1
        Backstepping gain of ``e1`` [1/s].
    k2
        Backstepping gain of ``e2`` [1/s].
    """
    e1 = pos - ref_pos
    e1_dot = vel - ref_vel
    alpha = -k1 * e1 + ref_vel
    e2 = vel - alpha
    nu = -k2 * e2 - e1 - k1 * e1_dot + ref_acc  # eq. (18), corrected: -e1 term added
    return e1, e2, nu


def require_reference(ref: ReferenceSample | None, kind: str) -> ReferenceSample:
    """The reference sample a tracking controller needs (a real error, not an assert).

    Parameters
    ----------
    ref
        The reference sample, or None.
    kind
        The controller kind, named in the error.
    """
    if ref is None:
        raise ScenarioError(f"{kind!r} tracks a trajectory: it needs a reference (an "
                            "open-loop manoeuvre has none)", key="reference")
    return ref


def check_preview_time(value: float) -> None:
    """A preview time must be finite and >= 0 s.

    Parameters
    ----------
    value
        The preview time [s].
    """
    if not math.isfinite(value) or value < 0:
        raise ScenarioError(f"must be finite and >= 0 s, got {value!r}", key="preview_time")


def preview(m: Measurement, ref: ReferenceSample, preview_time: float
            ) -> tuple[Measurement, ReferenceSample]:
    """Move the tracked output to a point ``d = preview_time * Vx`` ahead of the CG.

    The controller then tracks ``p = Y + d sin psi`` (rate ``Y' + d r cos psi + t_p ax sin
    psi``) to ``p_d = y_d + t_p y_d'`` (exact for a reference driven at body speed Vx with
    no sideslip, since then ``Vx sin psi_d = y_d'``). A point ahead damps the yaw mode
    that output-Y backstepping leaves lightly damped at speed (zeros of Y/delta at
    -3.4 +- 10.1j at 25 m/s; docs/control.md).

    Parameters
    ----------
    m
        Measurement of the vehicle.
    ref
        Reference sample at the CG.
    preview_time
        Preview time ``t_p`` [s] (0: the CG itself).
    """
    m_p, ref_p, _f, _g = _tracked(m, ref, np.zeros(N_NOMINAL), preview_time)
    return m_p, ref_p


NominalDrift = Callable[[Measurement], tuple[float, float]]
"""A nominal model ``m -> (f, g)`` of a second-order channel ``x'' = f + g delta``."""


def tracked_gain(m: Measurement, nominal: NominalDrift, yaw_nominal: NominalDrift,
                 preview_time: float) -> float:
    """Nominal input gain ``g`` of the tracked output (``x'' = f + g delta``).

    ``g1 cos psi`` of the CG's ``Y`` on a model with a global pose (``g1`` on the paper
    model), plus ``d cos psi g2`` for a preview point ``d = preview_time * Vx`` ahead.

    Parameters
    ----------
    m
        Measurement of the vehicle.
    nominal
        Nominal model of the lateral channel, ``m -> (f1, g1)``.
    yaw_nominal
        Nominal model of the yaw channel, ``m -> (f2, g2)``.
    preview_time
        Preview time [s] (0: the CG).
    """
    nom = np.zeros(N_NOMINAL)
    nom[NOM_G1] = nominal(m)[1]
    if preview_time > 0:
        nom[NOM_G2] = yaw_nominal(m)[1]
    return _tracked(m, ReferenceSample(0.0, 0.0, 0.0), nom, preview_time)[3]


def tracked_output(m: Measurement, ref: ReferenceSample, nominal: NominalDrift,
                   yaw_nominal: NominalDrift, preview_time: float
                   ) -> tuple[Measurement, ReferenceSample, float, float]:
    """Measurement, reference and nominal ``(f, g)`` of the tracked output.

    The CG's lateral position (``preview_time = 0``), or the preview point's.

    Parameters
    ----------
    m
        Measurement of the vehicle.
    ref
        Reference sample at the CG.
    nominal
        Nominal model of the lateral channel, ``m -> (f1, g1)``.
    yaw_nominal
        Nominal model of the yaw channel, ``m -> (f2, g2)``.
    preview_time
        Preview time [s] (0: the CG).
    """
    nom = np.zeros(N_NOMINAL)
    nom[NOM_F1], nom[NOM_G1] = nominal(m)
    if preview_time > 0:
        nom[NOM_F2], nom[NOM_G2] = yaw_nominal(m)
    return _tracked(m, ref, nom, preview_time)


def _tracked(m: Measurement, ref: ReferenceSample, nom: FloatArray, preview_time: float
             ) -> tuple[Measurement, ReferenceSample, float, float]:
    """:func:`tracked_values` on objects: the tracked output's measurement and reference
    (the jerk kept) and its nominal ``(f, g)``."""
    pos, vel, rp, rv, ra, f, g = tracked_values(measurement_array(m), reference_array(ref),
                                                nom, preview_time)
    return (m.with_lateral(float(pos), float(vel), m.yaw, m.yaw_rate),
            ReferenceSample(float(rp), float(rv), float(ra), ref.jerk), float(f), float(g))


def tracking_errors(m: Measurement, ref: ReferenceSample, k1: float, k2: float
                    ) -> TrackingErrors:
    """Error coordinates and the shared part of the control law.

    Parameters
    ----------
    m
        Measurement of the (tracked) output.
    ref
        Reference sample.
    k1
        Backstepping gain of ``e1`` [1/s].
    k2
        Backstepping gain of ``e2`` [1/s].
    """
    return TrackingErrors(*error_values(m.pos, m.vel, ref.pos, ref.vel, ref.acc, k1, k2))


def tracked_values(m: Any, ref: Any, nom: Any, preview_time: float
                   ) -> tuple[float, float, float, float, float, float, float]:
    """``(pos, vel, ref_pos, ref_vel, ref_acc, f, g)`` of the tracked output (scalar kernel
    of :func:`tracked_output`: the CG, or the preview point ``d = preview_time * Vx`` ahead,
    with ``p'' = f + g delta``).

    Parameters
    ----------
    m
        Measurement array.
    ref
        Reference array (at the CG).
    nom
        Nominal ``(f1, g1, f2, g2)`` at ``m``.
    preview_time
        Preview time [s] (0: the CG).
    """
    f, g = nom[NOM_F1], nom[NOM_G1]
    pos, vel = m[M_POS], m[M_VEL]
    rp, rv, ra = ref[R_POS], ref[R_VEL], ref[R_ACC]
    if preview_time > 0.0:
        d = preview_time * m[M_VX]
        sin_psi, cos_psi = math.sin(m[M_YAW]), math.cos(m[M_YAW])
        r = m[M_R]
        f = f + d * (cos_psi * nom[NOM_F2] - r * r * sin_psi)
        g = g + d * cos_psi * nom[NOM_G2]
        pos = pos + d * sin_psi
        vel = vel + d * r * cos_psi + preview_time * m[M_AX] * sin_psi
        rp, rv, ra = rp + preview_time * rv, rv + preview_time * ra, \
            ra + preview_time * ref[R_JERK]
    return pos, vel, rp, rv, ra, f, g


def reference_array(ref: ReferenceSample | None) -> FloatArray:
    """``ref`` as a reference array (NaN for an open-loop manoeuvre).

    Parameters
    ----------
    ref
        The reference sample, or None.
    """
    if ref is None:
        return np.full(N_REFERENCE, math.nan)
    return np.array([ref.pos, ref.vel, ref.acc, ref.jerk])


@cache
def _compiled_law(law: ControllerLaw) -> Any:
    return compiled(law)


def evaluate_law(controller: Controller, t: float, z: FloatArray, m: Measurement,
                 ref: ReferenceSample | None, nominal: NominalDrift | None = None,
                 yaw_nominal: NominalDrift | None = None) -> tuple[float, FloatArray]:
    """Run ``controller``'s compiled :attr:`~Controller.law` on its own state ``z``.

    Parameters
    ----------
    controller
        A controller with a compiled law.
    t
        Time [s].
    z
        The controller's state.
    m
        Measurement of the vehicle.
    ref
        Reference sample (None for an open-loop manoeuvre).
    nominal
        Nominal model of the lateral channel (None: zeros).
    yaw_nominal
        Nominal model of the yaw channel (None: zeros).
    """
    law = controller.leaf
    if law is None:
        raise TypeError(f"{controller.kind!r} has no compiled law")
    nom = np.zeros(N_NOMINAL)
    if nominal is not None:
        nom[NOM_F1], nom[NOM_G1] = nominal(m)
    if yaw_nominal is not None:
        nom[NOM_F2], nom[NOM_G2] = yaw_nominal(m)
    dz = np.empty(len(z))
    v = _compiled_law(law)(t, np.ascontiguousarray(z, dtype=np.float64), 0,
                           measurement_array(m), reference_array(ref), nom,
                           controller._packed_params, controller._packed_path, dz,
                           np.empty(max(controller.work_size, 1)))
    return float(v), dz
