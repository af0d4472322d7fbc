"""Sentences about a scenario, written from its values (for the reports' prose and titles).

Nothing here is a literal about a particular scenario: change the file and the words change.
"""

from __future__ import annotations

from ohmdrive.faults import ActuatorFault
from ohmdrive.reference import SineReference, StepSteer
from ohmdrive.scenario import Scenario


def fault_text(fault: ActuatorFault | None) -> str:
    """``"fault p = 0.7, d = 1 rad at t = 3 s"``, or ``"no fault"``.

    Parameters
    ----------
    fault
        The injected fault.

    Returns
    -------
    str
        The phrase.
    """
    if fault is None:
        return "no fault"
    return f"fault p = {fault.p:g}, d = {fault.d:g} rad at t = {fault.t:g} s"


def speed_text(s: Scenario) -> str:
    """``"Vx = 10 m/s"``, or the profile's range for a varying speed.

    Parameters
    ----------
    s
        The scenario.

    Returns
    -------
    str
        The phrase.
    """
    speeds = s.speed.speeds
    if len(set(speeds)) == 1:
        return f"Vx = {speeds[0]:g} m/s"
    return f"Vx from {min(speeds):g} to {max(speeds):g} m/s (profile)"


def reference_text(s: Scenario) -> str:
    """What the scenario tracks, in words.

    Parameters
    ----------
    s
        The scenario.

    Returns
    -------
    str
        The phrase.
    """
    ref = s.reference
    if isinstance(ref, SineReference):
        arg = "t" if ref.omega == 1.0 else f"{ref.omega:g} t"
        return f"the sine y_d = {ref.amplitude:g} sin({arg})"
    if isinstance(ref, StepSteer):
        return f"an open-loop step steer of {ref.steer:g} rad at t = {ref.t0:g} s"
    pb = s.planning
    if pb is None:
        return "a lane change on a CommonRoad road"
    n = len(pb.obstacles)
    return (f"a lane change planned ({pb.config.method}, {pb.config.smoothing} smoothing) on a "
            f"{pb.road.lanes}-lane, {pb.road.length:g} m road around {n} "
            f"obstacle{'s' if n != 1 else ''}")


def scenario_text(s: Scenario, with_controller: bool = True) -> str:
    """One sentence with the model, speed, reference, controller, fault, limits and grid.

    Parameters
    ----------
    s
        The scenario.
    with_controller
        Name the scenario's controller (else: "each controller").

    Returns
    -------
    str
        The sentence.
    """
    limits = ("no steering limits" if s.limits is None else
              f"steering limits {s.limits.steer_max:g} rad, {s.limits.rate_max:g} rad/s")
    return (f"{s.name}: {s.model} model, {speed_text(s)}, tracking {reference_text(s)} with "
            f"{s.controller if with_controller else 'each controller'}; "
            f"{fault_text(s.fault)}; {limits}; RK4 at dt = {s.dt:g} s for "
            f"{s.duration:g} s; metrics over t >= {s.settle_time:g} s"
            + (f" (rms_error_after_fault over t >= {s.fault.t:g} s)." if s.fault else "."))
