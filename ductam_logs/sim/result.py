"""What one simulated run produces, before it is written to files.

The simulator (``ductam_logs.sim``) fills these; the writers (``ductam_logs.sim.writers``) turn
them into real-format logs. All times are on the **simulation clock** (s, 0 at the start of the
run); the realistic clocks of each file are given by :class:`SimClocks` and recorded in the
ground truth only.
"""

from __future__ import annotations

from dataclasses import dataclass

from ductam_logs.model.trial import Mode, Stream, Task, Trial

__all__ = ["ContactTruth", "Outcome", "SimClocks", "SimRecording", "SimResult"]


@dataclass(frozen=True)
class ContactTruth:
    """One true contact interval between the vehicle and an object (sim clock, s; N)."""

    body: str
    start_s: float
    end_s: float
    mean_force_n: float
    peak_force_n: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class Outcome:
    """The physical result of a scenario run (from the physics, not a script).

    Attributes:
        success: the task's goal was reached (cart moved, door shut, drawer open, crate
            toppled, rig reached full duct power; figure-8 completed both laps).
        reason: one sentence saying why (e.g. "static friction 6.0 N never exceeded").
        contacts: true contact intervals.
        object_displacement_m: net translation of the main object (cart, drawer, crate), m.
        object_rotation_rad: net rotation of the main object (door angle, crate tilt), rad.
        vehicle_yaw_change_rad: vehicle yaw at the end minus at first contact, rad.
        max_abs_pitch_rad: largest |pitch| of the vehicle during the run, rad.
        max_push_force_n / max_pull_force_n: largest rig reading each way (rig trials), N.
    """

    scenario: str
    mode: Mode
    success: bool
    reason: str
    contacts: tuple[ContactTruth, ...] = ()
    object_displacement_m: float | None = None
    object_rotation_rad: float | None = None
    vehicle_yaw_change_rad: float | None = None
    max_abs_pitch_rad: float = 0.0
    max_push_force_n: float | None = None
    max_pull_force_n: float | None = None


@dataclass(frozen=True)
class SimClocks:
    """Realistic time bases of the written files (ground truth only).

    Attributes:
        ulog_boot_us_at_t0: PX4 time since boot (us) at sim t = 0 (boot happened earlier).
        vicon_frame1_s: sim time of Vicon frame 1 (mocap recording started then), s.
        mcap_wall_ns_at_t0: ROS wall clock (ns since the Unix epoch) at sim t = 0.
        rig_start_s: sim time at which the rig's force logger started, s.
    """

    ulog_boot_us_at_t0: int
    vicon_frame1_s: float
    mcap_wall_ns_at_t0: int
    rig_start_s: float = 0.0


@dataclass(frozen=True, eq=False)
class SimRecording:
    """What each instrument recorded, as trial-model streams on the sim clock.

    Attributes:
        fcu: the flight controller's view (for the ULog): estimator ``position`` /
            ``attitude`` / ``angular_velocity`` of body ``vehicle``, ``reference``,
            ``attitude_reference``, ``actuators``, ``rpm``, ``acceleration`` and ``events``
            (mode switches with kind "mode" and text "duct"/"quad"; log messages at contact).
        mocap: the motion capture at 100 Hz with noise and latency: ``position`` and
            ``attitude`` per tracked body, bodies named by their mocap subject (the vehicle's
            subject is :attr:`vehicle_subject`).
        imu: high-rate ``acceleration`` and ``angular_velocity`` (body FLU).
        rig: the force rig's ``force`` readings (scale / stand), empty when no rig.
        vehicle_subject: the mocap subject name of the vehicle (e.g. ``"DuctAM"``).
    """

    fcu: tuple[Stream, ...]
    mocap: tuple[Stream, ...]
    imu: tuple[Stream, ...]
    rig: tuple[Stream, ...] = ()
    vehicle_subject: str = "DuctAM"


@dataclass(frozen=True, eq=False)
class SimResult:
    """One run: its ground truth, what the instruments recorded, the clocks and the outcome.

    Attributes:
        truth: the true state on the sim clock (vehicle and objects), as a trial.
        recording: what the instruments saw (see :class:`SimRecording`).
        clocks: the files' time bases.
        outcome: what physically happened.
        scenario / mode / seed: what was run.
    """

    scenario: str
    task: Task
    mode: Mode
    seed: int
    truth: Trial
    recording: SimRecording
    clocks: SimClocks
    outcome: Outcome
