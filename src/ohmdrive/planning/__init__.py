"""Lane-change planning on a diamond resistance network.

``plan(road, obstacles, config, ego)`` finds a raw lattice path; ``smooth(plan, method, road,
obstacles, ego)`` turns it into a collision-free :class:`Path` with analytic derivatives.
This package knows nothing of control or vehicle models.
"""

from ohmdrive.planning.network import Plan, PlannerConfig, plan
from ohmdrive.planning.path import Path
from ohmdrive.planning.road import Ego, Obstacle, Road, validate_layout
from ohmdrive.planning.smoothing import smooth, transitions

__all__ = [
    "Ego",
    "Obstacle",
    "Path",
    "Plan",
    "PlannerConfig",
    "Road",
    "plan",
    "smooth",
    "transitions",
    "validate_layout",
]
