"""Scenario files (TOML): parse and validate once into a frozen :class:`Scenario`.

This module is where input errors are raised: every problem becomes a
:class:`~ohmdrive.errors.ScenarioError` naming the file and the dotted key. The schema is a
public contract (``docs/scenarios.md``); extend it, don't rename it.
"""

from __future__ import annotations

import copy
import functools
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ohmdrive.control import Controller, OpenLoopController
from ohmdrive.control.context import ControllerContext
from ohmdrive.control.registry import CONTROLLERS, gain_keys
from ohmdrive.diagnosis.monitor import DiagnosisConfig
from ohmdrive.diagnosis.run import with_monitor
from ohmdrive.diagnosis.table import parse_diagnosis
from ohmdrive.errors import OhmdriveError, ScenarioError
from ohmdrive.faults import Actuator, ActuatorFault, ActuatorFaultKind, SteeringLimits
from ohmdrive.faults.base import Fault, SensorFaultKind
from ohmdrive.faults.parse import check_faults, parse_faults, set_indexed
from ohmdrive.interop.commonroad.source import CommonRoadSource, commonroad_source, is_commonroad
from ohmdrive.params import VehicleParams, preset
from ohmdrive.planning import (
    Ego,
    Obstacle,
    Plan,
    PlannerConfig,
    Road,
    validate_layout,
)
from ohmdrive.planning import Path as PlannedPath
from ohmdrive.planning.drivable import DrivablePlan, plan_path
from ohmdrive.planning.network import drive_bounds
from ohmdrive.reference import PathReference, Reference, SineReference, StepSteer
from ohmdrive.schema import Table, build, read_fields
from ohmdrive.sensors import CHANNELS, Channel, Sensors
from ohmdrive.sim.simulate import ClosedLoop, check_grid
from ohmdrive.vehicle import (
    SpeedProfile,
    TyreParams,
    VehicleModel,
)
from ohmdrive.vehicle.registry import MODELS, build_model

ModelKind = Literal["paper", "bicycle", "nonlinear"]
ControllerKind = str  # a key of ohmdrive.control.registry.CONTROLLERS
MODEL_KINDS: tuple[str, ...] = tuple(MODELS)  # the vehicle-model registry's names
DEFAULT_TIME_CONSTANT = 0.05  # s, steering servo lag of the nonlinear plant (docs/model.md)
DEFAULT_SERVO_BANDWIDTH = 100.0  # 1/s, near-ideal rate-limited servo of the bicycle mode
_TYRE_KEYS = {"mu": "mu", "tyre_shape": "shape", "tyre_curvature": "curvature"}
CONTROLLER_KINDS: tuple[str, ...] = tuple(CONTROLLERS)  # derived from the registry
REFERENCE_KINDS: tuple[str, ...] = ("sine", "step-steer", "lane-change")
DEFAULT_MARGIN = 0.3  # m, safety margin around obstacles (planner.margin)
DEFAULT_LATERAL_ACCEL = 2.0  # m/s^2, comfortable lane change (planner.max_lateral_accel)
DEFAULT_MODEL = "bicycle"  # physical by default; the paper-* scenarios name model = "paper"
DEFAULT_SETTLE_TIME = 2.0  # s, the longest default metrics window start (simulation.settle_time)
SETTLE_FRACTION = 0.2  # the default settle time is at most this fraction of the run
Gains = Any  # the gains dataclass of the kind (ohmdrive.control.registry)
_PARAM_FIELDS = tuple(f.name for f in fields(VehicleParams) if f.name != "source")


@dataclass(frozen=True)
class LaneChange:
    """The ``lane-change`` reference: plan on the road, smooth, track the path."""


@dataclass(frozen=True)
class PlanningProblem:
    """Road, obstacles, planner options and ego footprint of a scenario (issue: planner).

    Attributes
    ----------
    road : Road
        The road.
    obstacles : tuple of Obstacle
        The obstacles.
    config : PlannerConfig
        Planner options.
    ego : Ego
        Ego footprint, speed and margin.
    max_curvature : float
        Largest curvature of the smoothed path [1/m].
    """

    road: Road
    obstacles: tuple[Obstacle, ...]
    config: PlannerConfig
    ego: Ego
    max_curvature: float


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name : str
        Scenario name.
    source : str
        File it was read from (``"<inline>"`` for a mapping).
    params : VehicleParams
        Vehicle parameters (preset plus overrides).
    model : {"paper", "bicycle"}
        Plant model.
    speed : SpeedProfile
        Longitudinal speed schedule.
    reference : SineReference or StepSteer or LaneChange
        What to track (or the open-loop manoeuvre).
    planning : PlanningProblem or None
        The ``[road]``, ``[[obstacles]]`` and ``[planner]`` tables, when present.
    controller : str
        Controller kind, a key of :data:`ohmdrive.control.registry.CONTROLLERS`.
    gains : object or None
        The kind's gains dataclass from the registry (None for open loop).
    fault : ActuatorFault or None
        Injected actuator fault.
    tyres : TyreParams or None
        Magic-formula tyres (``nonlinear`` model only).
    sensors : Sensors or None
        Measurement noise, bias and delay (None: ideal sensors).
    limits : SteeringLimits or None
        Steering limits (None: unlimited, the paper's assumption).
    duration, dt : float
        Simulated time and RK4 step [s].
    settle_time : float
        Start of the metrics window [s]: the initial transient before it is excluded.
    start : {"rest", "on-reference"}
        Initial state.
    commonroad : CommonRoadSource or None
        ``[road] commonroad = "PATH.xml"``: road, traffic and task from a CommonRoad file
        (``ohmdrive.interop.commonroad``; docs/commonroad.md).
    faults : tuple of Fault
        The ``[[faults]]`` array (:mod:`ohmdrive.faults.registry`); ``fault`` (the old
        ``[fault]`` table, an ``actuator`` fault) is applied before them.
    diagnosis : DiagnosisConfig or None
        The ``[diagnosis]`` table (:mod:`ohmdrive.diagnosis`; None: no fault monitor).
    """

    name: str
    source: str
    params: VehicleParams
    model: ModelKind
    speed: SpeedProfile
    reference: SineReference | StepSteer | LaneChange
    planning: PlanningProblem | None
    controller: ControllerKind
    gains: Gains | None
    fault: ActuatorFault | None
    tyres: TyreParams | None
    sensors: Sensors | None
    limits: SteeringLimits | None
    duration: float
    dt: float
    settle_time: float
    start: Literal["rest", "on-reference"]
    commonroad: CommonRoadSource | None = None
    faults: tuple[Fault, ...] = ()

    @property
    def all_faults(self) -> tuple[Fault, ...]:
        """``[fault]`` (if any) then ``[[faults]]``, in the order they are applied."""
        return ((self.fault,) if self.fault is not None else ()) + self.faults
    diagnosis: DiagnosisConfig | None = None  # the [diagnosis] table (None: no monitor)


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a missing or malformed file is a :class:`ScenarioError`.

    Parameters
    ----------
    path
        The TOML file.
    """
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ScenarioError("no such file", file=str(p)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read file: {exc}", file=str(p)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"malformed TOML: {exc}", file=str(p)) from None


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Return a deep copy of ``data`` with dotted keys (``"fault.p"``) set to new values.

    Parameters
    ----------
    data
        The parsed file.
    overrides
        Dotted keys and their values.
    """
    out = copy.deepcopy(dict(data))
    for dotted, value in overrides.items():
        node = out
        *path, last = dotted.split(".")
        for part in path:
            if part.endswith("]"):  # "faults[0]": an element of an array of tables
                node = set_indexed(node, part)
                continue
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError("is not a table", key=part)
            node = child
        node[last] = copy.deepcopy(value)  # a later "faults[0].t" must not edit the caller's
    return out


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path
        TOML scenario file.
    overrides
        Dotted keys to set before validation, e.g. ``{"controller.kind": "backstepping"}``.

    Raises
    ------
    ScenarioError
        With the file and key of the first problem found.
    """
    data = read_toml(path)
    try:
        return parse_scenario(apply_overrides(data, overrides or {}), source=str(path))
    except OhmdriveError as exc:
        raise exc.in_file(str(path)) from None


def parse_scenario(data: Mapping[str, Any], source: str = "<inline>") -> Scenario:
    """Validate a scenario given as a mapping (the parsed TOML).

    Parameters
    ----------
    data
        The parsed TOML.
    source
        Where it came from (for messages).
    """
    root = Table(data, "")
    name = root.string("name")
    model, params, tyres, speed = _vehicle(root.table("vehicle"))
    reference = _reference(root.table("reference"))
    cr = commonroad_source(root, source) if is_commonroad(root) else None
    planning = _planning(root, params, speed) if root.has("road") and cr is None else None
    if isinstance(reference, LaneChange) and planning is None and cr is None:
        raise ScenarioError("a lane-change reference needs a [road] table", key="road")
    # [controller] may be left out of an open-loop manoeuvre: open-loop is the only kind it takes
    ctrl_table = root.table("controller", {}) if isinstance(reference, StepSteer) \
        else root.table("controller")
    controller, gains = _controller(ctrl_table, reference)
    fault = _fault(root.table("fault", None)) if root.has("fault") else None
    faults = parse_faults(root.raw("faults", []))
    limits = _limits(root.table("actuator", None), params, model)
    sensors = _sensors(root.table("sensors", None))
    diagnosis = (parse_diagnosis(root.table("diagnosis"), model) if root.has("diagnosis")
                 else None)
    sim = root.table("simulation")
    duration = sim.number("duration")
    dt = sim.number("dt")
    try:
        check_grid(duration, dt)
    except ScenarioError as exc:
        exc.key = (exc.key or "").replace("simulation.", "")
        raise exc.under("simulation") from None
    settle = sim.number("settle_time", default_settle_time(reference, duration),
                        nonnegative=True)
    if settle >= duration:
        raise ScenarioError(f"must be shorter than the duration {duration} s, got {settle}",
                            key="simulation.settle_time")
    start = sim.choice("start", ("rest", "on-reference"),
                       default_start(model, reference, speed))
    sim.done()
    root.done()
    if model == "paper" and getattr(gains, "preview_time", 0.0) > 0:
        raise ScenarioError("a preview point needs a model with a global pose (bicycle or "
                            "nonlinear): the paper model's y is not a position",
                            key="controller.preview_time")
    _check_resolution(reference, sensors, planning, speed, duration, dt)
    if fault is not None and fault.t >= duration:
        raise ScenarioError(f"fault at {fault.t} s is after the end of the run ({duration} s)",
                            key="fault.t")
    check_faults(faults, duration, open_loop=isinstance(reference, StepSteer))
    return Scenario(name=name, source=source, params=params, model=model,  # type: ignore[arg-type]
                    speed=speed, reference=reference, planning=planning, controller=controller,
                    gains=gains, fault=fault, tyres=tyres, sensors=sensors, limits=limits,
                    duration=duration, dt=dt,
                    settle_time=settle, start=start,  # type: ignore[arg-type]
                    commonroad=cr, faults=faults, diagnosis=diagnosis)


def default_settle_time(reference: SineReference | StepSteer | LaneChange,
                        duration: float) -> float:
    """``simulation.settle_time`` when the file does not set it (docs/scenarios.md).

    No window for an open-loop manoeuvre (it has no tracking error to settle); otherwise
    the smaller of :data:`DEFAULT_SETTLE_TIME` and :data:`SETTLE_FRACTION` of the run, so
    the default never reaches the end of a short run.

    Parameters
    ----------
    reference
        The scenario's reference (or open-loop manoeuvre).
    duration
        Simulated time [s].
    """
    if isinstance(reference, StepSteer):
        return 0.0
    return min(DEFAULT_SETTLE_TIME, SETTLE_FRACTION * duration)


def default_start(model: str, reference: SineReference | StepSteer | LaneChange,
                  speed: SpeedProfile) -> str:
    """``simulation.start`` when the file does not set it (docs/scenarios.md).

    ``rest`` for the paper model (the paper's runs) and ``on-reference`` otherwise, unless
    the reference starts faster sideways than the car can drive (a sine with
    ``amplitude * omega >= vx`` on a model with a global pose): then ``rest``.

    Parameters
    ----------
    model
        The plant model kind.
    reference
        The scenario's reference (or open-loop manoeuvre).
    speed
        The longitudinal speed schedule.
    """
    if model == "paper":
        return "rest"
    if isinstance(reference, SineReference) and \
            abs(reference.amplitude * reference.omega) >= speed.speeds[0]:
        return "rest"
    return "on-reference"


MAX_PHASE_PER_STEP = 0.05  # rad: a sine needs >= 126 steps per period to be resolved


def _check_resolution(reference: SineReference | StepSteer | LaneChange,
                      sensors: Sensors | None, planning: PlanningProblem | None,
                      speed: SpeedProfile, duration: float, dt: float) -> None:
    """Refuse runs the grid cannot represent: too fast a sine, a delay longer than the
    run, a lane change driven off the end of its road."""
    if isinstance(reference, SineReference) and reference.omega * dt > MAX_PHASE_PER_STEP:
        raise ScenarioError(f"omega dt = {reference.omega * dt:.3g} rad per step: the step "
                            f"cannot resolve the sine (at most {MAX_PHASE_PER_STEP} rad per "
                            "step; lower omega or dt)", key="reference.omega")
    if sensors is not None and sensors.delay >= duration:
        raise ScenarioError(f"a {sensors.delay:g} s delay is not shorter than the run "
                            f"({duration:g} s)", key="sensors.delay")
    if planning is not None and isinstance(reference, LaneChange):
        travelled = speed.distance(duration)
        if travelled > planning.road.length + 1e-9:
            raise ScenarioError(f"the car drives {travelled:g} m in {duration:g} s, off the "
                                f"end of the {planning.road.length:g} m road",
                                key="simulation.duration")


def _vehicle(vehicle: Table) -> tuple[str, VehicleParams, TyreParams | None, SpeedProfile]:
    """The ``[vehicle]`` table: model kind, parameters, tyres and speed."""
    model = vehicle.choice("model", MODEL_KINDS, DEFAULT_MODEL)
    params = _vehicle_params(vehicle)
    tyres = _tyres(vehicle, model)
    speed = _speed(vehicle)
    vehicle.done()
    return model, params, tyres, speed


PLAN_ONLY_IGNORED = ("reference", "controller", "fault", "faults", "actuator", "sensors",
                     "simulation")


def load_planning(path: str | Path, overrides: Mapping[str, Any] | None = None
                  ) -> tuple[str, PlanningProblem]:
    """Read the planning problem of a file: its name and :class:`PlanningProblem`.

    Planning needs only ``[vehicle]``, ``[road]``, ``[[obstacles]]`` and ``[planner]``
    (and ``name``, default the file's stem). The tables only a simulation reads
    (:data:`PLAN_ONLY_IGNORED`) may stand in the file and are not read here:
    ``load_scenario`` validates them. Any other key is an error.

    Parameters
    ----------
    path
        TOML scenario file.
    overrides
        Dotted keys to set before validation, e.g. ``{"planner.method": "min-resistance"}``.

    Raises
    ------
    ScenarioError
        With the file and key of the first problem found.
    """
    data = apply_overrides(read_toml(path), overrides or {})
    try:
        root = Table(data, "")
        name = root.string("name", Path(path).stem)
        _, params, _, speed = _vehicle(root.table("vehicle", {}))
        if not root.has("road"):
            raise ScenarioError("is required: planning needs a [road] table", key="road")
        problem = _planning(root, params, speed)
        root.done(allowed_extra=PLAN_ONLY_IGNORED)
    except OhmdriveError as exc:
        raise exc.in_file(str(path)) from None
    return name, problem


def _vehicle_params(vehicle: Table) -> VehicleParams:
    base = build(preset, "vehicle", name=vehicle.string("preset", "dyna"))
    overrides = {k: vehicle.number(k, positive=True) for k in _PARAM_FIELDS if vehicle.has(k)}
    return build(base.with_overrides, "vehicle", **overrides)


def _speed(vehicle: Table) -> SpeedProfile:
    if vehicle.has("vx_profile"):
        if vehicle.has("vx"):
            raise ScenarioError("give either vx or vx_profile, not both", key="vehicle.vx")
        prof = vehicle.table("vx_profile")
        times, speeds = prof.numbers("t"), prof.numbers("vx")
        prof.done()
        return build(SpeedProfile, "vehicle", times=times, speeds=speeds)
    vx = vehicle.number("vx", 10.0, positive=True)
    return SpeedProfile.constant(vx)


def _reference(ref: Table) -> SineReference | StepSteer | LaneChange:
    kind = ref.choice("kind", REFERENCE_KINDS)
    result: SineReference | StepSteer | LaneChange
    if kind == "lane-change":
        result = LaneChange()
    elif kind == "sine":
        result = build(SineReference, "reference", amplitude=ref.number("amplitude"),
                       omega=ref.number("omega", positive=True))
    else:
        result = build(StepSteer, "reference", steer=ref.number("steer"),
                       t0=ref.number("t0", 0.0, nonnegative=True))
    ref.done()
    return result


def _planning(root: Table, params: VehicleParams, speed: SpeedProfile) -> PlanningProblem:
    road_t = root.table("road")
    road = build(Road, "road", **read_fields(Road, road_t))
    road_t.done()
    raw = root.raw("obstacles", [])
    if not isinstance(raw, list):
        raise ScenarioError("must be an array of tables ([[obstacles]])", key="obstacles")
    obstacles = []
    for i, item in enumerate(raw):
        t = Table(item, f"obstacles[{i}]")
        obstacles.append(build(Obstacle, f"obstacles[{i}]", **read_fields(Obstacle, t)))
        t.done()
    plan_t = root.table("planner")
    config = build(PlannerConfig, "planner", **read_fields(PlannerConfig, plan_t))
    margin = plan_t.number("margin", DEFAULT_MARGIN, nonnegative=True)
    plan_t.done()
    # the vehicle's minimum turning radius bounds the curvature (issue 10)
    ego = build(Ego, "vehicle", length=params.length, width=params.width,
                speed=speed.speeds[0], margin=margin,
                min_turning_radius=params.wheelbase / math.tan(params.steer_max))
    validate_layout(road, obstacles, config, ego)
    return PlanningProblem(road, tuple(obstacles), config, ego,
                           max_curvature=drive_bounds(config, ego).max_curvature)


def plan_scenario(s: Scenario) -> tuple[Plan, PlannedPath]:
    """Plan and smooth the scenario's lane change.

    Parameters
    ----------
    s
        The scenario (with a ``[road]`` table).

    Raises
    ------
    NoPathError
        When no collision-free path exists.
    """
    if s.planning is None:
        raise ScenarioError("the scenario has no [road] table to plan on", key="road")
    return plan_problem(s.planning)


def plan_scenario_checked(s: Scenario) -> DrivablePlan:
    """:func:`plan_scenario` with the path's drivability (peaks, over-limit flag).

    Parameters
    ----------
    s
        A scenario with a ``[road]`` table.

    Raises
    ------
    NoPathError
        When no collision-free path exists, or the path breaks a drivability bound and
        ``planner.allow_over_limit`` is not set.
    """
    if s.planning is None:
        raise ScenarioError("the scenario has no [road] table to plan on", key="road")
    return plan_problem_checked(s.planning)


def plan_problem(pb: PlanningProblem) -> tuple[Plan, PlannedPath]:
    """Plan and smooth a lane change (:func:`plan_scenario` without the scenario).

    Parameters
    ----------
    pb
        The planning problem.
    """
    planned = plan_problem_checked(pb)
    return planned.plan, planned.path


def plan_problem_checked(pb: PlanningProblem) -> DrivablePlan:
    """Plan and smooth a planning problem, with the path's drivability.

    Parameters
    ----------
    pb
        The planning problem.

    Raises
    ------
    NoPathError
        When no collision-free path exists, or the path breaks a drivability bound and
        ``planner.allow_over_limit`` is not set.
    """
    return _plan_once(pb)


@functools.lru_cache(maxsize=16)
def _plan_once(pb: PlanningProblem) -> DrivablePlan:
    """:func:`plan_path` of ``pb``, computed once for equal problems (a campaign's runs
    share their road: planning dominated packing a batch). The plan's arrays are made
    read-only, since every caller shares them."""
    planned = plan_path(pb.road, pb.obstacles, pb.config, pb.ego)
    path = planned.path
    path.packed, path.check_derivatives()  # the cached views every user shares, built now
    for part in (planned.plan, path):
        _freeze(vars(part))
    return planned


def _freeze(value: Any) -> None:
    """Make every array in ``value`` (a mapping, sequence or array, nested) read-only."""
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif isinstance(value, Mapping):
        for item in value.values():
            _freeze(item)
    elif isinstance(value, (tuple, list)):
        for item in value:
            _freeze(item)


def _controller(ctrl: Table, reference: SineReference | StepSteer | LaneChange
                ) -> tuple[str, Gains | None]:
    kind = (ctrl.choice("kind", CONTROLLER_KINDS, "open-loop") if isinstance(reference, StepSteer)
            else ctrl.choice("kind", CONTROLLER_KINDS))
    spec = CONTROLLERS[kind]
    if spec.needs_path and not isinstance(reference, LaneChange):
        raise ScenarioError(f"{kind!r} tracks a planned path: needs reference.kind = "
                            "'lane-change'", key="controller.kind")
    if (kind == "open-loop") != isinstance(reference, StepSteer):
        need = "open-loop" if isinstance(reference, StepSteer) else "a closed-loop controller"
        raise ScenarioError(f"{kind!r} does not fit this reference kind: needs {need}",
                            key="controller.kind")
    # Gains of every controller kind may stand in the table, so one file serves a comparison;
    # those of the chosen kind are used, a key that belongs to no kind is an error.
    gains = None
    if spec.gains is not None:
        gains = build(spec.gains, "controller", **read_fields(spec.gains, ctrl))
    ctrl.done(allowed_extra=set(gain_keys()))
    return kind, gains


def _fault(table: Table) -> ActuatorFault:
    fault = build(ActuatorFault, "fault", t=table.number("t"), p=table.number("p", 1.0),
                  d=table.number("d", 0.0))
    table.done()
    return fault


def _tyres(vehicle: Table, model: str) -> TyreParams | None:
    given = {k: vehicle.number(k) for k in _TYRE_KEYS if vehicle.has(k)}
    if model != "nonlinear":
        if given:
            raise ScenarioError("tyre parameters need model = 'nonlinear'",
                                key=f"vehicle.{next(iter(given))}")
        return None
    try:
        return TyreParams(**{_TYRE_KEYS[k]: v for k, v in given.items()})
    except ScenarioError as exc:
        raise exc.under("vehicle") from None


def _limits(table: Table, params: VehicleParams, model: str) -> SteeringLimits | None:
    on = table.boolean("limits", model != "paper")
    if table.has("bandwidth") and table.has("time_constant"):
        raise ScenarioError("give either bandwidth or time_constant, not both",
                            key="actuator.time_constant")
    if table.has("time_constant"):
        tau = table.number("time_constant", positive=True)
        bandwidth = 1.0 / tau
    else:
        default = DEFAULT_SERVO_BANDWIDTH if model != "nonlinear" else 1 / DEFAULT_TIME_CONSTANT
        bandwidth = table.number("bandwidth", default)
    limits = build(SteeringLimits, "actuator",
                   steer_max=table.number("steer_max", params.steer_max),
                   rate_max=table.number("rate_max", params.steer_rate_max),
                   bandwidth=bandwidth)
    table.done()
    return limits if on else None


def _sensors(table: Table) -> Sensors | None:
    if not table.data:
        return None
    channels = {}
    for name in CHANNELS:
        if table.has(name):
            sub = table.table(name)
            channels[name] = build(Channel, f"sensors.{name}", **read_fields(Channel, sub))
            sub.done()
    sensors = build(Sensors, "sensors", delay=table.number("delay", 0.0),
                    seed=table.integer("seed", 0), **channels)
    table.done()
    return sensors


def _make_controller(s: Scenario, model: VehicleModel, path: PlannedPath | None
                     ) -> Controller:
    ctx = ControllerContext(gains=s.gains, params=s.params, vx=s.speed.speeds[0],
                            limits=s.limits, model=model, path=path, speeds=s.speed.speeds)
    try:
        return CONTROLLERS[s.controller].factory(ctx)
    except ScenarioError as exc:
        raise exc.in_file(s.source) from None


def build_closed_loop(s: Scenario) -> ClosedLoop:
    """Assemble the plant, actuator, controller and reference a scenario describes.

    Parameters
    ----------
    s
        The scenario.
    """
    return build_closed_loop_with_state(s)[0]


def build_closed_loop_with_state(s: Scenario) -> tuple[ClosedLoop, NDArray[np.float64]]:
    """:func:`build_closed_loop` and the loop's augmented initial state
    (:meth:`~ohmdrive.sim.ClosedLoop.initial_state`, computed once: it validates the loop).

    Parameters
    ----------
    s
        The scenario.
    """
    model = build_model(s.model, s.params, s.tyres)
    actuator = Actuator(faults=tuple(f for f in s.all_faults
                                     if isinstance(f, ActuatorFaultKind)), limits=s.limits)
    controller: Controller
    reference: Reference | None
    if isinstance(s.reference, StepSteer):
        controller, reference = OpenLoopController(s.reference), None
    else:
        path = None
        if isinstance(s.reference, LaneChange):
            path = plan_scenario(s)[1]
            reference = PathReference(path)
        else:
            reference = s.reference
        controller = _make_controller(s, model, path)
    loop = ClosedLoop(model=model, actuator=actuator, controller=controller,
                      reference=reference, speed=s.speed, start=s.start, sensors=s.sensors,
                      sensor_faults=tuple(f for f in s.faults if isinstance(f, SensorFaultKind)))
    z0 = loop.initial_state()  # an unreachable initial state is an input error: raise it now
    return with_monitor(s, loop), z0  # [diagnosis] reconfigure: the online monitor

