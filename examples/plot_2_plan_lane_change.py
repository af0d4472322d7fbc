"""
Plan a lane change on the resistance network
============================================

The road, the stopped car and the planner options of the ``lane-change-fault`` scenario:
plan on the diamond resistance network, smooth the path (curvature-continuous), and draw the
road, the obstacle (inflated by the ego footprint and margin), both paths and the curvature.
"""

import matplotlib.pyplot as plt
import numpy as np

from ohmdrive.plots.planning import draw_obstacles, draw_road
from ohmdrive.report import scenario_path
from ohmdrive.scenario import load_scenario, plan_scenario

s = load_scenario(scenario_path("lane-change-fault"))
raw, path = plan_scenario(s)
pb = s.planning
print(f"{raw.method} plan: resistance {raw.resistance:.4g}, {len(path.x_start)} transition(s), "
      f"peak curvature {np.max(np.abs(path.kappa)):.4g} 1/m "
      f"(limit {pb.max_curvature:.4g} 1/m)")

fig, (ax, ax_k) = plt.subplots(2, 1, sharex=True, figsize=(10, 6), layout="constrained",
                               height_ratios=[2, 1])
draw_road(ax, pb.road)
draw_obstacles(ax, pb.obstacles, pb.ego)
ax.plot(raw.x, raw.y, "k--", lw=1, label=f"raw ({raw.method})")
ax.plot(path.x, path.y, "tab:red", lw=2, label=f"smoothed ({path.method})")
ax.set(ylabel="y [m]", title="resistance-network lane change")
ax.legend(loc="lower right", fontsize=8)
ax_k.plot(path.x, path.kappa, "tab:red")
ax_k.set(xlabel="x along the road [m]", ylabel="curvature [1/m]")
plt.show()
