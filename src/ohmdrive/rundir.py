"""The folder ``ohmdrive simulate`` writes, and reading it back (for ``ohmdrive animate``).

Layout::

    DIR/trace.csv       every signal at every sample (SimulationResult.to_csv)
    DIR/metrics.json    the metrics (docs/metrics.md)
    DIR/scenario.toml   the scenario file as the user wrote it, byte for byte
    DIR/run.json        {"scenario_file", "overrides", "command"}: how the run was made
    DIR/report.html     the self-contained report

The scenario a run used is ``scenario.toml`` with ``run.json``'s overrides applied.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ohmdrive.errors import OhmdriveError, ScenarioError
from ohmdrive.outputs import write_text_atomic
from ohmdrive.scenario import Scenario, apply_overrides, parse_scenario

if TYPE_CHECKING:
    import pandas as pd

TRACE = "trace.csv"
METRICS = "metrics.json"
SCENARIO = "scenario.toml"
RUN = "run.json"


@dataclass(frozen=True)
class RunDir:
    """A simulated run read back from its folder.

    Attributes
    ----------
    folder : Path
        The run folder.
    scenario : Scenario
        The scenario as simulated (file plus overrides).
    scenario_text : str
        The scenario file as written.
    overrides : dict
        The ``--set`` overrides.
    command : str
        The command that made the run.
    trace : pandas.DataFrame
        The signals of ``trace.csv``.
    """

    folder: Path
    scenario: Scenario
    scenario_text: str
    overrides: dict[str, Any]
    command: str
    trace: pd.DataFrame


def write_inputs(folder: Path, scenario_file: str | Path, overrides: Mapping[str, Any],
                 command: str) -> str:
    """Copy the scenario file into ``folder`` and record the overrides and the command.

    Parameters
    ----------
    folder
        The run folder (exists, writable).
    scenario_file
        The scenario file the run read.
    overrides
        The dotted-key overrides applied to it.
    command
        The command line.

    Returns
    -------
    str
        The scenario file's text.
    """
    text = Path(scenario_file).read_text(encoding="utf-8")
    write_text_atomic(folder / SCENARIO, text)
    record = {"scenario_file": str(scenario_file), "overrides": dict(overrides),
              "command": command}
    write_text_atomic(folder / RUN, json.dumps(record, indent=2, default=str) + "\n")
    return text


def _need(folder: Path, name: str, what: str) -> Path:
    path = folder / name
    if not path.is_file():
        raise ScenarioError(f"no {what} in this folder (write one with `ohmdrive simulate "
                            "SCENARIO --out DIR`)", key=name, file=str(folder))
    return path


def load_run(folder: str | Path) -> RunDir:
    """Read a folder written by ``ohmdrive simulate``.

    Parameters
    ----------
    folder
        The run folder.

    Returns
    -------
    RunDir
        Its scenario, inputs and trace.

    Raises
    ------
    ScenarioError
        If the folder has no trace or no scenario, or they cannot be read.
    """
    import pandas as pd

    root = Path(folder)
    if not root.is_dir():
        raise ScenarioError("no such folder", file=str(root))
    trace_path = _need(root, TRACE, "trace")
    scen_path = _need(root, SCENARIO, "scenario file")
    text = scen_path.read_text(encoding="utf-8")
    record: dict[str, Any] = {}
    if (root / RUN).is_file():
        try:
            record = json.loads((root / RUN).read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ScenarioError(f"malformed JSON: {exc}", file=str(root / RUN)) from None
    overrides = dict(record.get("overrides", {}))
    try:
        scenario = parse_scenario(apply_overrides(tomllib.loads(text), overrides),
                                  source=str(scen_path))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"malformed TOML: {exc}", file=str(scen_path)) from None
    except OhmdriveError as exc:
        raise exc.in_file(str(scen_path)) from None
    try:
        trace = pd.read_csv(trace_path)
    except (ValueError, OSError) as exc:
        raise ScenarioError(f"cannot read the trace: {exc}", file=str(trace_path)) from None
    for col in ("t", "y", "psi", "delta"):
        if col not in trace.columns:
            raise ScenarioError("missing column", key=col, file=str(trace_path))
    if len(trace) < 2:
        raise ScenarioError("the trace has fewer than 2 samples", file=str(trace_path))
    return RunDir(root, scenario, text, overrides, str(record.get("command", "")), trace)
