"""CommonRoad scenarios in, CommonRoad solutions out (extra ``ohmdrive[commonroad]``).

``reader`` turns a CommonRoad XML file into ohmdrive's own typed objects, ``route`` finds the
lanelets to the goal and the reference path, ``frame`` is the curvilinear (Frenet) frame along
it, ``planner`` plans in ``(s, d)`` with ohmdrive's resistance network, ``drive`` tracks the
plan in the global frame, ``solution`` writes the CommonRoad solution and ``check`` judges it
with the CommonRoad drivability checker. See ``docs/commonroad.md``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from ohmdrive.errors import ScenarioError

EXTRA = "commonroad"
INSTALL_HINT = "pip install 'ohmdrive[commonroad]'"


def require(module: str = "commonroad", file: str | None = None) -> ModuleType:
    """Import ``module`` of the CommonRoad extra, or raise a :class:`ScenarioError` that says
    which extra to install.

    Parameters
    ----------
    module
        ``"commonroad"`` (commonroad-io) or ``"commonroad_dc"`` (drivability checker).
    file
        The input file, named in the error.
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ScenarioError(f"CommonRoad files need the optional extra '{EXTRA}' "
                            f"({module} is not installed): {INSTALL_HINT}",
                            file=file) from None
