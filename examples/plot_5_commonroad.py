"""
A CommonRoad scenario
=====================

One of the CommonRoad scenarios shipped with ohmdrive (``curve-slow-car``: a two-lane curve
with a slower car ahead in the ego lane), read with commonroad-io, planned with the drivable
planner on the curvilinear frame of the route, driven in closed loop (bicycle plant, the robust
``rbf-ftc`` tuning) and judged with CommonRoad's drivability checker, as
``ohmdrive simulate FILE.xml`` does (docs/commonroad.md). It needs the ``commonroad`` extra.
"""

from importlib import resources
from pathlib import Path

import matplotlib.pyplot as plt

from ohmdrive.interop.commonroad.figure import figure
from ohmdrive.interop.commonroad.run import plan_scenario, simulate_scenario, xml_scenario

xml = Path(str(resources.files("ohmdrive") / "scenarios" / "commonroad" / "curve-slow-car.xml"))
s = xml_scenario(xml)
task, plan = plan_scenario(s)
run = simulate_scenario(s, task, plan)

c = run.checks
print(f"planning problem {task.problem_id} of {xml.name}: {s.controller} on the {s.model} plant")
print(f"collision      : {c['collision']}")
print(f"road departure : {c['road_departure']}")
print(f"goal reached   : {c['goal_reached']}")
print(f"feasible       : {c['feasible']} ({c['vehicle_model']} model of the {c['vehicle_type']})")
print(f"min clearance  : {c['min_clearance_m']:.3f} m")

# %%
# The map with the obstacles at three instants, the plan and the driven path; on the right
# the cross-track error to the plan and the clearance to the nearest obstacle. ``figure``
# returns a bare :class:`matplotlib.figure.Figure`; it is attached to a pyplot manager so
# that it is shown (and scraped into this page).
fig = figure(task, plan, run)
manager = plt.figure(figsize=fig.get_size_inches()).canvas.manager
manager.canvas.figure = fig
fig.set_canvas(manager.canvas)
plt.show()
