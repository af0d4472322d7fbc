"""Sweep files (TOML): a base scenario, axes over scenario keys, controllers to compare.

The format is documented in ``docs/sweep.md``. Every generated scenario is validated by
:func:`ohmdrive.scenario.parse_scenario` (the schema stays in one place); a bad axis is a
:class:`~ohmdrive.errors.ScenarioError` naming the sweep file and ``axes.KEY``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ohmdrive.errors import OhmdriveError, ScenarioError
from ohmdrive.scenario import Scenario, apply_overrides, parse_scenario, read_toml
from ohmdrive.schema import Table
from ohmdrive.sim.batch import FailureBounds

SPEC_FORMAT = 1
DISTRIBUTIONS = ("uniform", "log-uniform")
DEFAULT_CHUNK = 256


@dataclass(frozen=True)
class Axis:
    """One swept scenario key.

    Attributes
    ----------
    key : str
        Dotted scenario key (``"fault.p"``).
    values : tuple
        Grid values (empty for a random axis).
    low, high : float
        Range of a random axis.
    dist : str or None
        ``"uniform"`` or ``"log-uniform"`` for a random axis, None for a grid axis.
    """

    key: str
    values: tuple[Any, ...] = ()
    low: float = math.nan
    high: float = math.nan
    dist: str | None = None

    @property
    def is_random(self) -> bool:
        """Whether the axis is sampled."""
        return self.dist is not None


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep.

    Attributes
    ----------
    name : str
        Sweep name.
    source : str
        The sweep file.
    base : dict
        The base scenario (parsed TOML, with ``[set]`` applied).
    base_source : str
        Where the base came from (file or ``"<inline>"``).
    axes : tuple of Axis
        Grid axes (Cartesian product, first axis slowest) and random axes (sampled jointly,
        ``samples`` draws, innermost).
    samples : int
        Random draws (1 without random axes).
    seed : int
        Seed of the random draws.
    controllers : tuple of str
        Controller kinds compared (each scenario runs with each).
    chunk_size : int
        Scenarios per chunk (the unit of work, output and resumption).
    failure : FailureBounds
        Failure criteria.
    trace_scenarios : tuple of int
        Scenario numbers whose decimated traces are kept.
    trace_every : int
        Decimation of the traces.
    plot_axes : tuple of str
        The two axes of the heat maps.
    tuning : dict
        ``[tuning.KIND]`` tables: the ``[controller]`` table of kind ``KIND`` (replacing the
        base's, whose gains belong to the base's kind; axes on ``controller.*`` keys still
        apply). Kinds without one run with the base's table, kind replaced.
    """

    name: str
    source: str
    base: dict[str, Any]
    base_source: str
    axes: tuple[Axis, ...]
    samples: int
    seed: int
    controllers: tuple[str, ...]
    chunk_size: int
    failure: FailureBounds
    trace_scenarios: tuple[int, ...]
    trace_every: int
    plot_axes: tuple[str, ...]
    tuning: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def grid_axes(self) -> tuple[Axis, ...]:
        """Axes with listed values."""
        return tuple(a for a in self.axes if not a.is_random)

    @property
    def random_axes(self) -> tuple[Axis, ...]:
        """Sampled axes."""
        return tuple(a for a in self.axes if a.is_random)

    @property
    def n_scenarios(self) -> int:
        """Number of generated scenarios (before the controllers multiply them)."""
        n = 1
        for a in self.grid_axes:
            n *= len(a.values)
        return n * (self.samples if self.random_axes else 1)

    @property
    def n_chunks(self) -> int:
        """Number of chunks."""
        return -(-self.n_scenarios // self.chunk_size)

    def chunk_range(self, k: int) -> range:
        """Scenario numbers of chunk ``k``.

        Parameters
        ----------
        k
            Chunk number.
        """
        return range(k * self.chunk_size, min((k + 1) * self.chunk_size, self.n_scenarios))

    def random_values(self) -> dict[str, np.ndarray[Any, np.dtype[np.float64]]]:
        """The draws of every random axis (deterministic in ``seed``)."""
        rng = np.random.default_rng(self.seed)
        out = {}
        for a in self.random_axes:
            if a.dist == "log-uniform":
                out[a.key] = np.exp(rng.uniform(math.log(a.low), math.log(a.high), self.samples))
            else:
                out[a.key] = rng.uniform(a.low, a.high, self.samples)
        return out

    def axis_values(self, i: int, draws: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Values of every axis in scenario ``i``.

        Parameters
        ----------
        i
            Scenario number.
        draws
            The random draws (:meth:`random_values`), if any axis is random.
        """
        rest = i
        out: dict[str, Any] = {}
        n_rand = self.samples if self.random_axes else 1
        sample, rest = rest % n_rand, rest // n_rand
        for a in reversed(self.grid_axes):
            rest, j = divmod(rest, len(a.values))
            out[a.key] = a.values[j]
        if self.random_axes:
            d = draws if draws is not None else self.random_values()
            for a in self.random_axes:
                out[a.key] = float(d[a.key][sample])
        return {a.key: out[a.key] for a in self.axes}

    def scenario_data(self, values: Mapping[str, Any], controller: str) -> dict[str, Any]:
        """The scenario mapping of one run.

        Parameters
        ----------
        values
            Axis values of the scenario.
        controller
            Controller kind.
        """
        table = self.tuning.get(controller)
        ctrl = {"controller": {**table, "kind": controller}} if table is not None else \
            {"controller.kind": controller}
        return apply_overrides(self.base, {**ctrl, **values})

    def build(self, values: Mapping[str, Any], controller: str) -> Scenario:
        """Validate one run's scenario; a problem names the sweep file and the axis keys.

        Parameters
        ----------
        values
            Axis values of the scenario.
        controller
            Controller kind.
        """
        try:
            return parse_scenario(self.scenario_data(values, controller),
                                  source=self.base_source)
        except OhmdriveError as exc:
            where = ", ".join(f"{k}={v!r}" for k, v in values.items())
            key = "axes" if not values else "axes." + ",".join(values)
            raise ScenarioError(f"scenario ({where}, controller={controller!r}) is invalid: "
                                f"{exc}", key=key, file=self.source) from None

    def payload(self) -> dict[str, Any]:
        """Everything that determines the results, as JSON-able data (hashed, sent to workers)."""
        return {
            "format": SPEC_FORMAT, "name": self.name, "source": self.source, "base": self.base,
            "base_source": self.base_source,
            "axes": [{"key": a.key, "values": list(a.values), "low": a.low, "high": a.high,
                      "dist": a.dist} for a in self.axes],
            "samples": self.samples, "seed": self.seed, "controllers": list(self.controllers),
            "chunk_size": self.chunk_size,
            "failure": {"error_bound": self.failure.error_bound,
                        "lane_bound": self.failure.lane_bound,
                        "estimate_bound": self.failure.estimate_bound},
            "traces": {"scenarios": list(self.trace_scenarios), "every": self.trace_every},
            "plot_axes": list(self.plot_axes),
            **({"tuning": self.tuning} if self.tuning else {}),
        }

    def digest(self) -> str:
        """SHA-256 of what determines the results (not the file name or the plot axes)."""
        p = self.payload()
        for key in ("source", "base_source", "plot_axes"):
            p.pop(key)
        text = json.dumps(p, sort_keys=True, separators=(",", ":"), allow_nan=True)
        return hashlib.sha256(text.encode()).hexdigest()


def spec_from_payload(p: Mapping[str, Any]) -> SweepSpec:
    """Rebuild a :class:`SweepSpec` from :meth:`SweepSpec.payload` (on a worker).

    Parameters
    ----------
    p
        A payload (:meth:`SweepSpec.payload`).
    """
    axes = tuple(Axis(a["key"], tuple(a["values"]), a["low"], a["high"], a["dist"])
                 for a in p["axes"])
    return SweepSpec(name=p["name"], source=p["source"], base=dict(p["base"]),
                     base_source=p["base_source"], axes=axes, samples=p["samples"],
                     seed=p["seed"], controllers=tuple(p["controllers"]),
                     chunk_size=p["chunk_size"], failure=FailureBounds(**p["failure"]),
                     trace_scenarios=tuple(p["traces"]["scenarios"]),
                     trace_every=p["traces"]["every"], plot_axes=tuple(p["plot_axes"]),
                     tuning={k: dict(v) for k, v in p.get("tuning", {}).items()})


def _axis(name: str, raw: object) -> Axis:
    t = Table(raw, f"axes.{name}")
    if t.has("values"):
        values = t.raw("values", None)
        if not isinstance(values, list) or not values:
            raise ScenarioError("must be a non-empty array", key=t.key("values"))
        t.done()
        return Axis(name, tuple(values))
    low, high = t.number("min"), t.number("max")
    if low > high:
        raise ScenarioError(f"min {low:g} is greater than max {high:g}", key=t.key("min"))
    if t.has("random"):
        dist = t.choice("random", DISTRIBUTIONS)
        if dist == "log-uniform" and low <= 0:
            raise ScenarioError("a log-uniform axis needs min > 0", key=t.key("min"))
        t.done()
        return Axis(name, (), low, high, dist)
    num = t.integer("num", minimum=1)
    if num > 1 and low == high:
        raise ScenarioError(f"min = max = {low:g} with num = {num}: give num = 1",
                            key=t.key("num"))
    t.done()
    values = tuple(float(v) for v in np.linspace(low, high, num)) if num > 1 else (low,)
    return Axis(name, values)


def parse_sweep(data: Mapping[str, Any], source: str, folder: Path) -> SweepSpec:
    """Validate a sweep given as a mapping (``folder``: where a base file path is relative to).

    Parameters
    ----------
    data
        The parsed sweep file.
    source
        Where it came from (for messages).
    folder
        Folder that relative base paths start from.
    """
    root = Table(data, "")
    sweep = root.table("sweep")
    name = sweep.string("name")
    if sweep.has("base") and root.has("base"):
        raise ScenarioError("give either sweep.base (a file) or a [base] table, not both",
                            key="sweep.base")
    if sweep.has("base"):
        base_path = folder / sweep.string("base")
        base = read_toml(base_path)
        base_source = str(base_path)
    else:
        raw_base = root.raw("base", None)
        base = dict(raw_base) if isinstance(raw_base, Mapping) else {}
        if not base:
            raise ScenarioError("a sweep needs a base scenario: sweep.base = FILE or a [base] "
                                "table", key="sweep.base")
        base_source = f"{source} [base]"
    fixed_t = root.table("set", {})
    fixed = dict(fixed_t.data)
    fixed_t.used.update(fixed)
    _refuse_non_finite(base, "base" if not sweep.has("base") else "",
                       source if not sweep.has("base") else base_source)
    _refuse_non_finite(fixed, "set", source)
    base = apply_overrides(base, fixed)
    default_ctrl = str(base.get("controller", {}).get("kind", "rbf-ftc"))
    ctrl_raw = sweep.raw("controllers", [default_ctrl])
    if not isinstance(ctrl_raw, list) or not ctrl_raw \
            or not all(isinstance(c, str) for c in ctrl_raw):
        raise ScenarioError("must be a non-empty array of controller kinds",
                            key="sweep.controllers")
    if len(set(ctrl_raw)) != len(ctrl_raw):
        raise ScenarioError("lists a controller twice", key="sweep.controllers")
    chunk = sweep.integer("chunk_size", DEFAULT_CHUNK, minimum=1)
    seed = sweep.integer("seed", 0)
    samples_given = sweep.has("samples")
    samples = sweep.integer("samples", 1, minimum=1)
    sweep.done()
    axes_t = root.table("axes")
    if not axes_t.data:
        raise ScenarioError("a sweep needs at least one axis", key="axes")
    axes = tuple(_axis(k, v) for k, v in axes_t.data.items())
    axes_t.used.update(axes_t.data)
    if any(a.is_random for a in axes) and not samples_given:
        raise ScenarioError("random axes need sweep.samples (the number of draws)",
                            key="sweep.samples")
    fail_t = root.table("failure", {})
    failure = FailureBounds(error_bound=fail_t.number("error_bound", 50.0, positive=True),
                            lane_bound=fail_t.number("lane_bound", 1.0, positive=True),
                            estimate_bound=fail_t.number("estimate_bound", 1000.0,
                                                         positive=True))
    fail_t.done()
    tr = root.table("traces", {})
    tr_raw = tr.raw("scenarios", [])
    if not isinstance(tr_raw, list) or not all(
            isinstance(i, int) and not isinstance(i, bool) for i in tr_raw):
        raise ScenarioError("must be an array of scenario numbers", key="traces.scenarios")
    every = tr.integer("every", 10, minimum=1)
    tr.done()
    pl = root.table("plots", {})
    grid_keys = [a.key for a in axes]
    px = pl.string("x", grid_keys[0])
    py = pl.string("y", grid_keys[1] if len(grid_keys) > 1 else grid_keys[0])
    for k, v in (("x", px), ("y", py)):
        if v not in grid_keys:
            raise ScenarioError(f"{v!r} is not an axis (axes: {', '.join(grid_keys)})",
                                key=f"plots.{k}")
    pl.done()
    tuning = _tuning(root.raw("tuning", {}), ctrl_raw)
    root.used.add("tuning")
    root.done()
    spec = SweepSpec(name=name, source=source, base=base, base_source=base_source, axes=axes,
                     samples=samples, seed=seed, controllers=tuple(ctrl_raw), chunk_size=chunk,
                     failure=failure, trace_scenarios=tuple(sorted(set(tr_raw))),
                     trace_every=every, plot_axes=(px, py), tuning=tuning)
    for i in spec.trace_scenarios:
        if not 0 <= i < spec.n_scenarios:
            raise ScenarioError(f"scenario {i} does not exist (0..{spec.n_scenarios - 1})",
                                key="traces.scenarios", file=source)
    _check_axes(spec)
    return spec


def _refuse_non_finite(data: Any, prefix: str, file: str) -> None:
    """NaN or infinity anywhere in a base or [set] table is an error, even where an axis
    would later replace the value."""
    if isinstance(data, Mapping):
        for k, v in data.items():
            _refuse_non_finite(v, f"{prefix}.{k}" if prefix else str(k), file)
    elif isinstance(data, list):
        for i, v in enumerate(data):
            _refuse_non_finite(v, f"{prefix}[{i}]", file)
    elif isinstance(data, float) and not math.isfinite(data):
        raise ScenarioError(f"must be finite, got {data}", key=prefix, file=file)


def _blame(spec: SweepSpec, values: Mapping[str, Any], ctrl: str) -> None:
    """Validate one run; an error is keyed by the axis it concerns (``axes.KEY``)."""
    try:
        parse_scenario(spec.scenario_data(values, ctrl), source=spec.base_source)
    except OhmdriveError as exc:
        inner = exc.key or ""
        hit = [k for k in values if inner and (k == inner or k.startswith(inner + ".")
                                               or inner.startswith(k + "."))]
        where = ", ".join(f"{k}={v!r}" for k, v in values.items())
        key = f"axes.{hit[0]}" if hit else "axes"
        raise ScenarioError(f"scenario ({where}, controller={ctrl!r}) is invalid: "
                            f"{inner + ': ' if inner else ''}{exc.message}", key=key,
                            file=spec.source) from None


def _check_axes(spec: SweepSpec) -> None:
    """Validate the first combination, then each axis value with the other axes at their
    first value, for every controller (the full product is validated chunk by chunk)."""
    first = {a.key: (a.values[0] if a.values else a.low) for a in spec.axes}
    for ctrl in spec.controllers:
        _blame(spec, first, ctrl)
        for a in spec.axes:
            for v in (a.values if a.values else (a.low, a.high)):
                _blame(spec, {**first, a.key: v}, ctrl)


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file.

    Parameters
    ----------
    path
        The sweep file.

    Raises
    ------
    ScenarioError
        ``FILE: KEY: problem`` for the first problem found.
    """
    p = Path(path)
    data = read_toml(p)
    try:
        return parse_sweep(data, str(p), p.parent)
    except OhmdriveError as exc:
        raise exc.in_file(str(p)) from None


def _tuning(raw: Any, controllers: list[str]) -> dict[str, dict[str, Any]]:
    """The ``[tuning.KIND]`` tables (each kind one of ``sweep.controllers``, no ``kind``)."""
    if not isinstance(raw, Mapping):
        raise ScenarioError("must be a table of [tuning.KIND] tables", key="tuning")
    out: dict[str, dict[str, Any]] = {}
    for kind, table in raw.items():
        if kind not in controllers:
            raise ScenarioError(f"{kind!r} is not one of sweep.controllers "
                                f"({', '.join(controllers)})", key=f"tuning.{kind}")
        if not isinstance(table, Mapping) or "kind" in table:
            raise ScenarioError("must be a table of controller keys (without kind)",
                                key=f"tuning.{kind}")
        out[str(kind)] = dict(table)
    return out
