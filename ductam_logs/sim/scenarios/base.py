"""The scenario framework: a frozen :class:`ScenarioSpec` says what a run is; the runner
(:mod:`ductam_logs.sim.runner`) does the rest.

How a scenario plugs in (see ``figure8.py`` for the smallest example)::

    SPEC = ScenarioSpec(
        name="cart", task=Task.CART, duration_s=14.0,
        initial_position_m=(0.0, 0.0, 0.8), initial_yaw_rad=0.0,
        trajectory=Segments(...),              # 1. the nominal reference (precomputed table)
        mode_schedule=default_mode_schedule,   # 2. when the controller is in quad / duct mode
        interactions=make_cart,                # 3. ctx -> objects implementing Interaction
        guidance=make_push_guidance,           # 4. optional: ctx -> Guidance (edits the setpoint)
        abort=default_abort,                   # 5. per-run stop rule (crash, flip, ...)
        outcome=cart_outcome,                  # 6. RunRecord -> Outcome, from the physics
        param_overrides={"gust_force_std_n": 0.1},  # scenario defaults of SimParams
    )

and add the module name to ``SCENARIO_MODULES`` in ``scenarios/__init__.py`` (each module
exposes ``SPEC``).

1. ``trajectory`` (:class:`~ductam_logs.sim.trajectories.Trajectory`) is sampled once at every
   physics step; the loop starts each step from that row, broadcast to all runs.
2. ``mode_schedule(mode, params)`` returns ``((t_s, Mode.QUAD | Mode.DUCT), ...)``, sorted; the
   default takes off in quad and switches to duct at ``controller.duct_mode_switch_s`` when the
   requested mode is duct. Every switch becomes an event (kind "mode", text "quad"/"duct").
3. ``interactions(ctx)`` builds the objects of a batch of ``ctx.n`` runs (vectorized; per-run
   randomization from ``ctx.rng(i)``). Each step the runner calls ``obj.step(t, dt, state)`` with
   the TRUE vehicle state and adds the returned wrench. Objects are tracked by the mocap under
   ``obj.name`` unless they have ``tracked = False``. An object that also implements
   :class:`ForceSensor` is logged as a rig (``recording.rig``, ``LoggingRates.rig_hz``).
4. ``guidance(ctx)`` returns a :class:`Guidance` whose ``update(g)`` runs every step before the
   controller with a :class:`GuidanceInput`: it may edit ``g.setpoint`` in place per run (e.g.
   "push forward into the object until the cart has moved 2 m, then hold": move ``p``/``v``
   ahead of the estimate, set ``a`` as a feed-forward, let ``yaw`` follow a door with
   ``yaw = estimated yaw``, or ask for a duct force through ``duct_force_n``), switch
   modes per run through ``g.duct`` and write log messages with ``g.log(mask, text)``.
   It sees what the onboard computer would (estimate, contact flags of the last step) and, for
   operator-like decisions, the truth.
5. ``abort(a)`` gets an :class:`AbortInput` and returns an (n,) bool mask of runs to stop now
   (their recordings end there, a "log" event with the reason is added). The loop ends early
   when every run has stopped.
6. ``outcome(record)`` computes the :class:`~ductam_logs.sim.result.Outcome` of one run from its
   :class:`RunRecord` (true trajectory, object tracks, contact intervals, rig readings).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from ductam_logs.model.trial import Mode, Task
from ductam_logs.sim import so3
from ductam_logs.sim.controller import Setpoint
from ductam_logs.sim.disturbances import Purpose, run_rng
from ductam_logs.sim.interaction import Interaction, VehicleState
from ductam_logs.sim.params import SimParams
from ductam_logs.sim.result import ContactTruth, Outcome
from ductam_logs.sim.trajectories import Trajectory

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

__all__ = [
    "AbortInput",
    "ForceSensor",
    "Guidance",
    "GuidanceInput",
    "ObjectTrack",
    "RunRecord",
    "ScenarioContext",
    "ScenarioSpec",
    "contact_intervals",
    "default_abort",
    "default_mode_schedule",
    "figure_outcome",
]


@dataclass(frozen=True)
class ScenarioContext:
    """What factories receive when a batch starts.

    Attributes:
        n: number of runs (rows of every state array).
        seeds: the seed of each run.
        mode: the requested mode.
        params: the simulator parameters in force (scenario overrides applied).
    """

    n: int
    seeds: tuple[int, ...]
    mode: Mode
    params: SimParams

    @property
    def dt(self) -> float:
        return self.params.dt

    def rng(self, i: int) -> np.random.Generator:
        """Run ``i``'s generator for scenario randomization (independent of the noise)."""
        return run_rng(self.seeds[i], Purpose.SCENARIO)


@runtime_checkable
class ForceSensor(Protocol):
    """An interaction that also measures a force (scale, thrust stand)."""

    def force_reading(self) -> FloatArray:
        """(n, 6) fx, fy, fz N, tx, ty, tz N m in the sensor's axes (+x = vehicle pushes)."""
        ...


@dataclass
class GuidanceInput:
    """What :meth:`Guidance.update` sees at one step (arrays (n, ...), mutable setpoint).

    Attributes:
        t: time, s; step: step index.
        setpoint: the reference of this step (edit in place).
        duct: (n,) bool, the mode of each run this step (edit in place to switch).
        p_est, v_est, rot_est: the estimator's state (what the onboard computer knows).
        truth: the true vehicle state (for operator-like decisions only).
        in_contact: (n,) bool, any interaction touching the vehicle at the last step.
        contact_force_w: (n, 3) N, total interaction force on the vehicle at the last step.
    """

    t: float
    step: int
    setpoint: Setpoint
    duct: BoolArray
    p_est: FloatArray
    v_est: FloatArray
    rot_est: FloatArray
    truth: VehicleState
    in_contact: BoolArray
    contact_force_w: FloatArray
    messages: list[tuple[float, BoolArray, str, str]] = field(default_factory=list)

    def log(self, mask: BoolArray | bool, text: str, level: str = "info") -> None:
        """Log ``text`` (a PX4-style logged message / event kind "log") for runs in ``mask``."""
        m = np.broadcast_to(np.asarray(mask, dtype=bool), self.duct.shape).copy()
        if m.any():
            self.messages.append((self.t, m, text, level))


class Guidance(Protocol):
    """Task-specific reference behaviour, called every physics step before the controller."""

    def update(self, g: GuidanceInput) -> None: ...


@dataclass(frozen=True, eq=False)
class AbortInput:
    """What an abort rule sees: ``t`` s, the true ``state`` and its Euler angles (n, 3) rad
    (ZYX roll, pitch, yaw; computed when a rule first reads them: the built-in rules look at
    the tilt alone)."""

    t: float
    state: VehicleState

    @cached_property
    def euler(self) -> FloatArray:
        """(n, 3) roll, pitch, yaw (ZYX, rad) of ``state.rot``."""
        return so3.euler_zyx(self.state.rot)


AbortRule = Callable[[AbortInput], tuple[BoolArray, str]]


def default_abort(a: AbortInput) -> tuple[BoolArray, str]:
    """Crash rule: CoM below 5 cm or tilt above 75 deg (a real pilot would kill the motors)."""
    tilt = np.arccos(np.clip(a.state.rot[:, 2, 2], -1.0, 1.0))
    bad = (a.state.p[:, 2] < 0.05) | (tilt > math.radians(75.0))
    return bad, "crash: vehicle below 5 cm or tilted beyond 75 deg"


def default_mode_schedule(mode: Mode, params: SimParams) -> tuple[tuple[float, Mode], ...]:
    """Quad from t = 0; duct runs switch at ``controller.duct_mode_switch_s``."""
    if mode is Mode.DUCT:
        return ((0.0, Mode.QUAD), (params.controller.duct_mode_switch_s, Mode.DUCT))
    return ((0.0, Mode.QUAD),)


@dataclass(frozen=True, eq=False)
class ObjectTrack:
    """True pose history of one object: ``t`` (T,), ``p`` (T, 3) m, ``q`` (T, 4) wxyz; and the
    wrench it exerted on the vehicle, ``force_w`` (T, 3) N world, ``in_contact`` (T,)."""

    name: str
    t: FloatArray
    p: FloatArray
    q: FloatArray
    force_w: FloatArray
    in_contact: npt.NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class RunRecord:
    """One run's physics, for the scenario's outcome (truth rate, sim clock).

    Attributes:
        t: (T,) s; p, v: (T, 3); rot: (T, 3, 3); euler: (T, 3) roll, pitch, yaw rad;
        ref_p: (T, 3) reference position; duct: (T,) bool mode.
        objects: object tracks; contacts: true contact intervals (from the runner).
        rig: (R, 7) t + the rig's six readings, or None.
        aborted_at_s / abort_reason: when and why the abort rule stopped the run.
    """

    scenario: str
    mode: Mode
    seed: int
    t: FloatArray
    p: FloatArray
    v: FloatArray
    rot: FloatArray
    euler: FloatArray
    ref_p: FloatArray
    duct: npt.NDArray[np.bool_]
    objects: tuple[ObjectTrack, ...]
    contacts: tuple[ContactTruth, ...]
    rig: FloatArray | None
    aborted_at_s: float | None
    abort_reason: str


def contact_intervals(name: str, t: FloatArray, in_contact: npt.NDArray[np.bool_],
                      force_w: FloatArray) -> tuple[ContactTruth, ...]:
    """Contiguous true contact intervals of one object (mean / peak |force|, N)."""
    out: list[ContactTruth] = []
    if t.size == 0:
        return ()
    c = np.concatenate([[False], in_contact.astype(bool), [False]])
    starts = np.flatnonzero(~c[:-1] & c[1:])
    ends = np.flatnonzero(c[:-1] & ~c[1:])
    mag = np.sqrt(np.sum(force_w ** 2, axis=1))
    for s, e in zip(starts, ends, strict=True):
        seg = mag[s:e]
        out.append(ContactTruth(body=name, start_s=float(t[s]), end_s=float(t[e - 1]),
                                mean_force_n=float(seg.mean()), peak_force_n=float(seg.max())))
    return tuple(out)


def figure_outcome(record: RunRecord) -> Outcome:
    """Tracking tasks: success when the run was not aborted; the reason gives the xy RMSE."""
    err = record.p[:, :2] - record.ref_p[:, :2]
    rmse = float(np.sqrt(np.mean(np.sum(err ** 2, axis=1)))) if err.size else float("nan")
    max_pitch = float(np.max(np.abs(record.euler[:, 1]))) if record.euler.size else 0.0
    if record.aborted_at_s is not None:
        return Outcome(record.scenario, record.mode, False,
                       f"aborted at {record.aborted_at_s:.2f} s: {record.abort_reason}",
                       max_abs_pitch_rad=max_pitch)
    return Outcome(record.scenario, record.mode, True,
                   f"completed; xy RMSE {100 * rmse:.1f} cm", max_abs_pitch_rad=max_pitch)


def _no_interactions(ctx: ScenarioContext) -> Sequence[Interaction]:
    return ()


@dataclass(frozen=True)
class ScenarioSpec:
    """A complete description of one scenario (see the module docstring).

    Attributes:
        name: scenario name (one of ``SCENARIOS``); task: the trial task.
        duration_s: simulated time, s.
        initial_position_m / initial_yaw_rad: the vehicle starts hovering there at rest.
        trajectory: the nominal reference.
        mode_schedule: (mode, params) -> ((t, Mode), ...).
        interactions: ctx -> objects; guidance: ctx -> Guidance, or None.
        abort: per-run stop rule; outcome: RunRecord -> Outcome.
        param_overrides: scenario defaults of SimParams (``with_overrides`` names); the
            caller's overrides win. Logging is configured here too: the stream rates are
            ``logging.*`` (e.g. ``{"logging.rig_hz": 80.0}``), the recorded streams follow
            from the objects (tracked bodies, force sensors; see ``ductam_logs.sim.build``).
        tracking_window_s: (start, end) of the part of the run the tracking metrics use, s.
        description: one sentence for ``--help`` and the README.
    """

    name: str
    task: Task
    duration_s: float
    initial_position_m: tuple[float, float, float]
    trajectory: Trajectory
    initial_yaw_rad: float = 0.0
    mode_schedule: Callable[[Mode, SimParams], tuple[tuple[float, Mode], ...]] = \
        default_mode_schedule
    interactions: Callable[[ScenarioContext], Sequence[Interaction]] = _no_interactions
    guidance: Callable[[ScenarioContext], Guidance] | None = None
    abort: AbortRule = default_abort
    outcome: Callable[[RunRecord], Outcome] = figure_outcome
    param_overrides: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    tracking_window_s: tuple[float, float] | None = None
    description: str = ""
