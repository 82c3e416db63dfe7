"""``figure8``: the paper's 3.2 x 1.6 m figure-8, two laps at 1 m (Sec. IV-B, Fig. 8).

The vehicle starts hovering at the figure's centre, switches to duct mode at 1 s (duct runs),
flies two laps (12.5 s each at full speed, raised-cosine speed ramps of 3 s at both ends) from
t = 1.5 s and holds the centre for 1.5 s at the end. No objects. The tracking window of the
metrics is the figure itself (from the start of the first lap to the end of the second).

Scenario defaults (``param_overrides``, the caller's overrides win): the air of the open
arena. The interaction scenarios hover slowly next to a wall or an object, in the slow, large
recirculation eddies the defaults of ``DisturbanceParams`` describe (0.19 N with 1.2 s
correlation; torque 0.01 N m, 0.3 s). The figure-8 flies at up to ~0.9 m/s through the open
middle of the arena, through its own wake and the room's recirculating downwash, so the air
it meets changes on the time it takes to cross a wake, not on an eddy's turnover:

* ``gust_force_std_n`` 0.22 N, ``gust_force_tau_s`` 0.3 s: ~2.3 % of the weight; 0.3 s is
  the time to cross a ~0.25 m wake at ~0.8 m/s.
* ``gust_torque_std_n_m`` 0.0135 N m (FITTED, see below), ``gust_torque_tau_s`` 0.05 s: the
  body torque of unsteady prop wash and duct-inlet flow (~4 % of the roll/pitch authority),
  turbulent on a
  few times the ~20 ms scale of the induced flow through the rotors (0.2 m at ~10 m/s). It
  shakes the attitude (with the EKF attitude error it sets the duct mode's mean |pitch|)
  with less of the slow tilt that moves the vehicle.

Calibration (docs/sim_calibration.md, ``scripts/fit_sim.py``): the two gust amplitudes are the
figure-8's fitted parameters, on the duct mode only: ``gust_torque_std_n_m`` from the logged
mean |pitch| (0.69 deg) and ``gust_force_std_n`` from the xy RMSE (6.2 cm); the quad mode's
figures are then predictions. Fit record (seeds 0-2, through the written and re-loaded logs,
with the 5 ms residual Vicon lag of SensorParams): torque 0.010 N m gave 0.557 deg (runs 0.532,
0.522, 0.618): stale; 0.0135 N m gives 0.684 deg (0.645, 0.649, 0.758), band [0.573, 0.807];
gust force 0.22 N gives 6.10 cm (6.85, 5.78, 5.68), band [4.68, 7.72]: kept.

Faster gusts average out within one run, so single seeds scatter less. Earlier tuning record (ground
truth, ``simulate_batch("figure8", mode, range(10), results=False).summary``, mean +- sample
std, 500 Hz physics): xy RMSE duct 5.95 +- 0.57 cm (seeds 0-9: 4.9-6.8), quad 6.15 +- 0.61 cm
(5.0-7.0); mean |pitch| duct 0.64 +- 0.04 deg (0.58-0.70), quad 2.01 +- 0.15 deg (1.84-2.27)
(paper: 6.2 / 7.5 cm, 0.69 / 1.86 deg). Before (the interaction gusts and a 0.4 deg / 3 s EKF
attitude error): duct 6.5 +- 1.0 cm (5.1-8.5), quad 6.7 +- 1.0 cm (5.3-8.7).

Limits: most of the RMSE is still the seeded disturbances' (with every random input off,
attitude-loop lag and drag alone give 1.6 / 1.1 cm duct / quad), hence the remaining
+-0.6 cm scatter. The quad mode's extra error comes from rejecting the gusts (its x force
goes through the attitude loop, the duct mode's straight through the fans): 0.3 cm, not the
paper's 1.3 cm, so the quad mode lands ~1.5 cm below the paper's 7.5 cm.
"""

from __future__ import annotations

from types import MappingProxyType

from ductam_logs.model.trial import Task
from ductam_logs.sim.scenarios.base import ScenarioSpec, figure_outcome
from ductam_logs.sim.trajectories import FigureEight

__all__ = ["OPEN_ARENA_AIR", "SPEC", "TRAJECTORY"]

TRAJECTORY = FigureEight(size_m=(3.2, 1.6), height_m=1.0, lap_s=12.5, laps=2.0, ramp_s=3.0,
                         start_s=1.5)

#: Gusts of the open arena the figure-8 crosses (see the module docstring): N, s, N m, s.
OPEN_ARENA_AIR = MappingProxyType({
    "gust_force_std_n": 0.22,
    "gust_force_tau_s": 0.3,
    "gust_torque_std_n_m": 0.0135,
    "gust_torque_tau_s": 0.05,
})

SPEC = ScenarioSpec(
    name="figure8",
    task=Task.FIGURE8,
    duration_s=TRAJECTORY.start_s + TRAJECTORY.duration_s + 1.5,
    initial_position_m=(0.0, 0.0, 1.0),
    trajectory=TRAJECTORY,
    outcome=figure_outcome,
    param_overrides=OPEN_ARENA_AIR,
    tracking_window_s=(TRAJECTORY.start_s, TRAJECTORY.start_s + TRAJECTORY.duration_s),
    description="3.2 x 1.6 m figure-8, two laps at 1 m height (paper Sec. IV-B)",
)
