"""Model-level segments, parameters and events: analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from ductam_logs.model.parameters import Parameter, ParameterChange, ParameterSet
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.segments import (
    Abort,
    AbortKind,
    FlightSegments,
    SegmentKind,
    intervals_from_samples,
    merge_segments,
)
from ductam_logs.model.trial import SourceInfo, Stream, Trial, TrialMeta


def test_intervals_from_samples_split_at_changes() -> None:
    got = intervals_from_samples(SegmentKind.ARMING, [0, 1, 2, 3, 4],
                                 ["disarmed", "armed", "armed", "disarmed", "disarmed"], "s", "x")
    assert [(i.value, i.t_start_s, i.t_end_s) for i in got] == [
        ("disarmed", 0, 1), ("armed", 1, 3), ("disarmed", 3, 4)]
    with pytest.raises(ValueError, match="3 times but 2 values"):
        intervals_from_samples(SegmentKind.ARMING, [0, 1, 2], ["a", "b"], "s", "x")


def test_mask_value_at_first_abort_and_shift() -> None:
    arm = intervals_from_samples(SegmentKind.ARMING, [0, 2, 6], ["disarmed", "armed", "armed"],
                                 "a", "vehicle_status")
    seg = merge_segments([
        FlightSegments(arm, (Abort(AbortKind.KILL, 5.0, "kill", "a", "actuator_armed"),)),
        FlightSegments((), (Abort(AbortKind.ABORT, 4.0, "abort: x", "b", "log"),), ("b: none",)),
    ])
    np.testing.assert_array_equal(seg.mask(SegmentKind.ARMING, "armed", [1, 2, 3, 6, 7]),
                                  [False, True, True, True, False])
    assert seg.value_at(SegmentKind.ARMING, 1.0) == "disarmed"
    assert seg.value_at(SegmentKind.FLIGHT_MODE, 1.0) is None
    assert seg.first_abort() is not None and seg.first_abort().source == "b"
    shifted = seg.shifted("a", 10.0)
    assert shifted.armed()[0].t_start_s == 12.0
    assert sorted(a.t_s for a in shifted.aborts) == [4.0, 15.0]
    assert shifted.missing == ("b: none",)


def test_parameter_set_non_default_and_changes() -> None:
    ps = ParameterSet("log", (Parameter("A", 1, 1, "system"), Parameter("B", 2.5, 1.0, "airframe"),
                              Parameter("C", 3)),
                      (ParameterChange("A", 4.0, 1), ParameterChange("C", 5.0, 4),
                       ParameterChange("C", 6.0, 4)))
    assert [p.name for p in ps.non_default()] == ["B"]
    assert [(c.name, c.t_s) for c in ps.changed_in_flight()] == [("C", 5.0)]
    assert ps.shifted(1.0).changes[0].t_s == 5.0


def _unsorted(t: list[float], text: list[str]):
    import pandas as pd

    return pd.DataFrame({"t": np.asarray(t, dtype=np.float64),
                         "kind": pd.array(["log"] * len(t), dtype="string"),
                         "level": pd.array(["info"] * len(t), dtype="string"),
                         "text": pd.array(text, dtype="string")})


def test_events_frames_are_always_time_sorted_and_trial_events_merges_sources() -> None:
    fcu = Stream(StreamKind.EVENTS, "", _unsorted([9.8, 0.5, 3.0], ["c", "a", "b"]), "fcu")
    assert fcu.data["t"].tolist() == [0.5, 3.0, 9.8]
    assert fcu.data["text"].tolist() == ["a", "b", "c"]
    onboard = Stream(StreamKind.EVENTS, "", _unsorted([0.004, 5.0], ["x", "y"]), "onboard")
    trial = Trial(TrialMeta("t"), (SourceInfo("fcu", "f", "ulog"), SourceInfo("onboard", "o",
                                                                              "mcap")),
                  (fcu, onboard))
    ev = trial.events()
    assert ev["t"].tolist() == [0.004, 0.5, 3.0, 5.0, 9.8]
    assert ev["source"].tolist() == ["onboard", "fcu", "fcu", "onboard", "fcu"]
    assert list(ev.columns) == ["t", "kind", "level", "text", "source"]
    assert len(Trial(TrialMeta("e"), (), ()).events()) == 0


def test_with_source_offset_moves_segments_and_parameter_changes() -> None:
    seg = FlightSegments(intervals_from_samples(SegmentKind.FLIGHT_MODE, [0, 1], ["MANUAL",
                                                                                   "OFFBOARD"],
                                                "fcu", "vehicle_status"))
    trial = Trial(TrialMeta("t"), (SourceInfo("fcu", "f", "ulog"),), (), segments=seg,
                  parameters=(ParameterSet("fcu", (), (ParameterChange("A", 1.0, 2),)),))
    moved = trial.with_source_offset("fcu", 0.5)
    assert [i.t_start_s for i in moved.segments.of("flight_mode")] == [0.5, 1.5]
    assert moved.parameters_of("fcu").changes[0].t_s == 1.5
    assert moved.parameters_of("other").count == 0


def test_parquet_round_trip_keeps_segments_and_parameters(tmp_path) -> None:
    seg = FlightSegments(
        intervals_from_samples(SegmentKind.ARMING, [0, 1, 2], ["disarmed", "armed", "armed"],
                               "fcu", "vehicle_status.arming_state"),
        (Abort(AbortKind.KILL, 1.5, "actuator_armed.manual_lockdown set", "fcu", "a"),),
        ("x: none",))
    params = (ParameterSet("fcu", (Parameter("A", 1, 2, "system"), Parameter("B", 0.5)),
                           (ParameterChange("A", 1.0, 3),)),)
    trial = Trial(TrialMeta("t"), (SourceInfo("fcu", "f", "ulog"),), (), segments=seg,
                  parameters=params)
    from ductam_logs.model import read_parquet, write_parquet

    write_parquet(trial, tmp_path / "t")
    back = read_parquet(tmp_path / "t")
    assert back.segments == seg
    assert back.parameters == params
