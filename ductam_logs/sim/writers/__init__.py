"""Writers: one simulated run to one trial directory of real-format files.

>>> from ductam_logs.sim.writers import write_trial
>>> trial_dir = write_trial(result, Path("out/cart-duct-s0"))      # doctest: +SKIP
>>> ductam_logs.load(trial_dir)                                      # doctest: +SKIP

The directory gets (file names are fixed):

==================  =========  ===========  =============================================
file                format     role         module
==================  =========  ===========  =============================================
flight.ulg          ulog       flight_log   :mod:`.ulog_px4` (with :mod:`.ulog`)
mocap.csv           vicon-csv  mocap        :mod:`.vicon_csv`
onboard.mcap        rosbag     onboard      :mod:`.mcap_ros2`
rig_force.csv       force-csv  rig          :mod:`.force_csv` (rig trials only; with
                                            several rigs ``rig_force_<body>.csv``)
trial.toml          manifest                :mod:`.manifest` (written last)
ground_truth/ +     parquet +               :mod:`.ground_truth` (true states, clocks,
ground_truth.json   json                    offsets, outcome)
==================  =========  ===========  =============================================

Formats: ``"ulog"`` -> flight.ulg, ``"csv"`` -> mocap.csv and rig_force.csv, ``"mcap"`` ->
onboard.mcap. Every file is written to a temporary name and renamed into place.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from types import MappingProxyType
from typing import Final

import numpy as np

from ductam_logs.errors import SimError
from ductam_logs.model.trial import VEHICLE
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.writers.force_csv import rig_streams, write_force_csv
from ductam_logs.sim.writers.ground_truth import write_ground_truth
from ductam_logs.sim.writers.manifest import write_manifest
from ductam_logs.sim.writers.mcap_ros2 import TRANSPORT_DELAY_NS, write_onboard_mcap
from ductam_logs.sim.writers.records import FileClock, WrittenFile
from ductam_logs.sim.writers.ulog import write_ulog
from ductam_logs.sim.writers.ulog_px4 import flight_ulog
from ductam_logs.sim.writers.vicon_csv import VICON_RATE_HZ, mocap_subjects, write_vicon_csv

__all__ = ["FILE_NAMES", "FORMATS", "FileClock", "WrittenFile", "write_trial"]

#: The formats :func:`write_trial` accepts.
FORMATS: Final = ("ulog", "csv", "mcap")
#: File names inside a trial directory.
FILE_NAMES: Final = MappingProxyType({
    "ulog": "flight.ulg", "mocap": "mocap.csv", "mcap": "onboard.mcap", "rig": "rig_force.csv",
})


def _bodies(result: SimResult) -> MappingProxyType[str, str]:
    subject = result.recording.vehicle_subject
    names = {s: (VEHICLE if s == subject else s) for s in mocap_subjects(result)}
    names.setdefault(subject, VEHICLE)
    return MappingProxyType(names)


def _ulog(result: SimResult, directory: Path) -> WrittenFile:
    log = flight_ulog(result)
    write_ulog(directory / FILE_NAMES["ulog"], log)
    boot = result.clocks.ulog_boot_us_at_t0
    start = log.start_us if log.start_us is not None else boot
    first = (start - boot) / 1e6 if log.topics or log.messages else None
    samples = {t.format_name: int(t.data.size) for t in log.topics}
    samples["logged_messages"] = len(log.messages)
    return WrittenFile(
        name=FILE_NAMES["ulog"], format="ulog", role="flight_log", source_id="fcu",
        frame="ned_flip", clock=FileClock("px4_boot_us", -boot / 1e6, first,
                                          MappingProxyType({"boot_us_at_sim_t0": boot,
                                                            "header_start_us": start})),
        samples=MappingProxyType(samples),
    )


def _mocap(result: SimResult, directory: Path) -> WrittenFile:
    write_vicon_csv(result, directory / FILE_NAMES["mocap"])
    from ductam_logs.sim.writers._streams import poses_of

    samples: dict[str, int] = {}
    for s in mocap_subjects(result):
        p = poses_of(result.recording.mocap, s)
        samples[s] = int(np.count_nonzero(p.valid)) if p is not None else 0
    f1 = result.clocks.vicon_frame1_s
    return WrittenFile(
        name=FILE_NAMES["mocap"], format="vicon-csv", role="mocap", source_id="mocap",
        clock=FileClock("vicon_frame", f1, f1,
                        MappingProxyType({"first_frame": 1, "rate_hz": VICON_RATE_HZ})),
        bodies=_bodies(result), samples=MappingProxyType(samples),
    )


def _mcap(result: SimResult, directory: Path) -> WrittenFile:
    summary = write_onboard_mcap(result, directory / FILE_NAMES["mcap"])
    wall = result.clocks.mcap_wall_ns_at_t0
    first = None if summary.first_stamp_ns is None else (summary.first_stamp_ns - wall) / 1e9
    return WrittenFile(
        name=FILE_NAMES["mcap"], format="rosbag", role="onboard", source_id="onboard",
        clock=FileClock(
            "ros_header_stamp_ns", -wall / 1e9, first,
            MappingProxyType({"wall_ns_at_sim_t0": wall, "transport_delay_ns": TRANSPORT_DELAY_NS,
                              **({"first_stamp_ns": summary.first_stamp_ns}
                                 if summary.first_stamp_ns is not None else {}),
                              **({"first_log_time_ns": summary.first_log_ns}
                                 if summary.first_log_ns is not None else {})}),
            MappingProxyType({"ros_log_time_ns": -(wall + TRANSPORT_DELAY_NS) / 1e9}),
        ),
        bodies=_bodies(result), samples=summary.counts,
    )


def _rigs(result: SimResult, directory: Path) -> list[WrittenFile]:
    rigs = rig_streams(result)
    out: list[WrittenFile] = []
    for force in rigs:
        single = len(rigs) == 1
        name = FILE_NAMES["rig"] if single else f"rig_force_{_safe(force.body)}.csv"
        write_force_csv(result, directory / name, force)
        out.append(WrittenFile(
            name=name, format="force-csv", role="rig",
            source_id="rig" if single else f"rig_{_safe(force.body)}",
            clock=FileClock("csv_seconds", result.clocks.rig_start_s,
                            float(force.data["t"].iloc[0])),
            bodies=MappingProxyType({"rig": force.body or "rig"}),
            samples=MappingProxyType({force.body or "rig": force.samples}),
        ))
    return out


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name) or "rig"


def _check_formats(formats: Iterable[str]) -> tuple[str, ...]:
    if isinstance(formats, str):
        formats = [f.strip() for f in formats.split(",") if f.strip()]
    chosen = tuple(dict.fromkeys(str(f) for f in formats))
    unknown = [f for f in chosen if f not in FORMATS]
    if unknown:
        raise SimError("formats", f"unknown format(s) {', '.join(unknown)}; valid: "
                       + ", ".join(FORMATS))
    if not chosen:
        raise SimError("formats", "no format chosen; valid: " + ", ".join(FORMATS))
    return chosen


def write_trial(result: SimResult, out_dir: Path,
                formats: Iterable[str] = FORMATS, note: str = "") -> Path:
    """Write ``result`` as one trial directory ``out_dir`` (created); returns ``out_dir``.

    Args:
        result: the simulated run.
        out_dir: the trial directory itself (``trial.toml`` and the files directly inside).
        formats: any of ``"ulog"``, ``"csv"`` (mocap CSV, plus the rig CSV on rig trials),
            ``"mcap"``; a comma-separated string is accepted too.
        note: appended to the manifest's ``notes`` (e.g. where the parameters came from).

    Raises:
        SimError: an unknown or empty format list (naming the valid ones), or recording data
            that cannot be put on the files' clocks (e.g. times before PX4 boot).
        ReportError: the directory or a file cannot be written.
    """
    chosen = _check_formats(formats)
    directory = Path(out_dir)
    if directory.exists() and not directory.is_dir():
        raise SimError(directory, "exists and is not a directory")
    directory.mkdir(parents=True, exist_ok=True)
    written: list[WrittenFile] = []
    if "ulog" in chosen:
        written.append(_ulog(result, directory))
    if "csv" in chosen and mocap_subjects(result):
        written.append(_mocap(result, directory))
    if "mcap" in chosen:
        written.append(_mcap(result, directory))
    if "csv" in chosen:
        written.extend(_rigs(result, directory))
    write_ground_truth(result, written, directory)
    write_manifest(result, written, directory, note)
    return directory
