"""``figure8``: the paper's 3.2 x 1.6 m figure-8, two laps at 1 m (Sec. IV-B, Fig. 8).

The vehicle starts hovering at the figure's centre, switches to duct mode at 1 s (duct runs),
flies two laps (12.5 s each at full speed, raised-cosine speed ramps of 3 s at both ends) from
t = 1.5 s and holds the centre for 1.5 s at the end. No objects. The tracking window of the
metrics is the figure itself (from the start of the first lap to the end of the second).
"""

from __future__ import annotations

from ductam_logs.model.trial import Task
from ductam_logs.sim.scenarios.base import ScenarioSpec, figure_outcome
from ductam_logs.sim.trajectories import FigureEight

__all__ = ["SPEC", "TRAJECTORY"]

TRAJECTORY = FigureEight(size_m=(3.2, 1.6), height_m=1.0, lap_s=12.5, laps=2.0, ramp_s=3.0,
                         start_s=1.5)

SPEC = ScenarioSpec(
    name="figure8",
    task=Task.FIGURE8,
    duration_s=TRAJECTORY.start_s + TRAJECTORY.duration_s + 1.5,
    initial_position_m=(0.0, 0.0, 1.0),
    trajectory=TRAJECTORY,
    outcome=figure_outcome,
    tracking_window_s=(TRAJECTORY.start_s, TRAJECTORY.start_s + TRAJECTORY.duration_s),
    description="3.2 x 1.6 m figure-8, two laps at 1 m height (paper Sec. IV-B)",
)
