"""The physics loop's recording short cuts give the samples the step-by-step recording gives.

Without a guidance the loop fills the setpoint streams (``truth_ref``, ``ref``) in bulk after
the loop and lets the reference rows broadcast over the runs; with one it records them every
step from its per-run setpoint copy. A guidance that changes nothing must therefore give the
same bits in every stream, also for runs that abort (the bulk fill stops where the loop did).
The stream schedules the loop looks up are the steps ``Channel.due`` walks through.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ductam_logs.model.trial import Mode, Task
from ductam_logs.sim import _prepare
from ductam_logs.sim.runner import Channel, RecordLevel, run_raw
from ductam_logs.sim.scenarios.base import GuidanceInput, ScenarioContext, ScenarioSpec
from ductam_logs.sim.trajectories import Hover


class _Idle:
    """A guidance that leaves the setpoint and the modes as they are."""

    def update(self, g: GuidanceInput) -> None:
        del g


def _idle(ctx: ScenarioContext) -> _Idle:
    del ctx
    return _Idle()


def _same_channels(a: dict[str, Channel], b: dict[str, Channel]) -> None:
    assert a.keys() == b.keys()
    for name in a:
        x, y = a[name], b[name]
        assert x.count == y.count, name
        np.testing.assert_array_equal(x.t, y.t, err_msg=name)
        np.testing.assert_array_equal(x.data[: x.count], y.data[: y.count], err_msg=name)


@pytest.mark.parametrize("level", [RecordLevel.FULL, RecordLevel.TRUTH])
def test_bulk_setpoint_streams_equal_step_by_step_recording(level: RecordLevel) -> None:
    spec, params, _ = _prepare("figure8", {})
    guided = dataclasses.replace(spec, guidance=_idle)
    seeds = (0, 5)
    plain = run_raw(spec, Mode.DUCT, seeds, params, level=level, duration_s=3.0)
    step = run_raw(guided, Mode.DUCT, seeds, params, level=level, duration_s=3.0)
    assert plain.steps_run == step.steps_run == 1500
    _same_channels(plain.channels, step.channels)


def test_bulk_setpoint_streams_stop_where_an_aborted_loop_stopped() -> None:
    _, params, _ = _prepare("figure8", {})
    spec = ScenarioSpec(
        name="test", task=Task.UNKNOWN, duration_s=4.0, initial_position_m=(0.0, 0.0, 1.0),
        trajectory=Hover((0.0, 0.0, 1.0)),
        abort=lambda a: (np.abs(a.state.p[:, 0]) > 0.004, "drifted 4 mm"))
    plain = run_raw(spec, Mode.QUAD, (21, 22), params)
    step = run_raw(dataclasses.replace(spec, guidance=_idle), Mode.QUAD, (21, 22), params)
    assert plain.steps_run == step.steps_run < 2000  # stopped early
    _same_channels(plain.channels, step.channels)


@pytest.mark.parametrize(("decim", "slip"), [(1, 0), (2, 0), (5, 0), (5, 4), (3, 2), (7, 1)])
def test_schedule_is_the_steps_due_walks_through(decim: int, slip: int) -> None:
    walked = Channel(decim=decim, width=1, n=1, steps=500, slip_every=slip)
    want = []
    for k in range(500):
        due = walked.due(k)
        want.append(due)
        if due:
            walked.put(k * 0.002, np.zeros((1, 1)))
    assert Channel(decim=decim, width=1, n=1, steps=500, slip_every=slip).schedule() == want
