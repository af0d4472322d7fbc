"""ohmdrive: resistance-network lane-change planning and fault-tolerant lateral control."""

from ohmdrive.errors import NoPathError, OhmdriveError, OutputError, ScenarioError

__all__ = ["NoPathError", "OhmdriveError", "OutputError", "ScenarioError", "__version__"]
__version__ = "0.1.0"
