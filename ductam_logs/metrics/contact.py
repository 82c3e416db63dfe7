"""Contact detection: when the vehicle touches an object, for how long, with what force.

Three independent methods, each returning :class:`ContactResult`:

(a) :func:`contacts_from_force` - a measured force channel (a rig's scale / stand, a wrench
    sensor): magnitude of (fx, fy, fz), N.
(b) :func:`contacts_from_external_force` - no force sensor needed: the external force on the
    vehicle estimated from Newton's law, ``F_ext = m a - (R F_b + m g)`` (Eq. 5 rearranged; world
    z up, ``g = (0, 0, -g)``), with ``F_b`` from the thrust model of
    :class:`~ductam_logs.model.trial.VehicleParams` and the logged RPMs (rotors ``k_r rpm^2``
    along z_b; each duct ``+k_push rpm^2`` for rpm > 0, ``-k_pull rpm^2`` for rpm < 0 along x_b).
    ``a`` comes from the IMU (``m a - m g = R m f``, f the specific force, so
    ``F_ext = R (m f - F_b)``) or from positions differentiated twice; everything is put on a
    uniform grid and low-pass filtered with a zero-phase Butterworth filter (no delay).
    The default magnitude is the horizontal one (world x, y): interactions push and pull
    sideways, while the vertical channel carries most of the thrust-model error.
(c) :func:`contacts_from_object_motion` - where the mocap tracks objects: the object moves (or
    turns) while the vehicle is near it. No force; it also counts an object still coasting or
    falling after release, so it is a fallback.

Intervals: hysteresis on the magnitude (on above ``on_threshold_n``; the interval extends back
and forward to where the magnitude is at or below ``off_threshold_n``), intervals closer than
``merge_gap_s`` merged, shorter than ``min_duration_s`` dropped. Each contact carries start, end,
duration (s, trial clock), mean and peak magnitude (N) inside it.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.base import NotApplicable, SourceRole, Window, select_stream
from ductam_logs.metrics.dsp import butter2_lowpass_sos, sosfiltfilt
from ductam_logs.metrics.resample import interp_columns, slerp_quat, uniform_grid
from ductam_logs.model import rotations
from ductam_logs.model.frames import matrix_from_quat
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial, VehicleParams

__all__ = [
    "AccelerationSource",
    "Contact",
    "ContactMethod",
    "ContactResult",
    "ContactSettings",
    "ExternalForceEstimate",
    "ForceAxis",
    "body_force",
    "contacts_from_external_force",
    "contacts_from_force",
    "contacts_from_object_motion",
    "detect_intervals",
    "estimate_external_force",
]

FloatArray = npt.NDArray[np.float64]


class ContactMethod(StrEnum):
    FORCE_SENSOR = "force_sensor"
    EXTERNAL_FORCE = "external_force"
    OBJECT_MOTION = "object_motion"
    LOG_EVENTS = "log_events"       #: the flight log's own messages (contact_events.py)


class ForceAxis(StrEnum):
    """Which magnitude of the (estimated) force the thresholds apply to."""

    HORIZONTAL = "horizontal"  # world x, y
    NORM = "norm"              # all three
    BODY_X = "body_x"          # |component along x_b| (estimate only; sensors: |fx|)


class AccelerationSource(StrEnum):
    AUTO = "auto"          # the IMU when there is one, else positions
    IMU = "imu"
    POSITION = "position"


@dataclass(frozen=True)
class ContactSettings:
    """Hysteresis thresholds (N) and durations (s) of contact detection."""

    on_threshold_n: float = 1.0
    off_threshold_n: float = 0.5
    min_duration_s: float = 0.2
    merge_gap_s: float = 0.15

    def __post_init__(self) -> None:
        if not (0 <= self.off_threshold_n <= self.on_threshold_n):
            raise MetricsError("contact", f"need 0 <= off ({self.off_threshold_n} N) <= on "
                               f"({self.on_threshold_n} N)")
        if self.min_duration_s < 0 or self.merge_gap_s < 0:
            raise MetricsError("contact", "min_duration_s and merge_gap_s must be >= 0")


@dataclass(frozen=True)
class Contact:
    """One contact interval (trial clock, s) and its force magnitude (N; None when unknown)."""

    start_s: float
    end_s: float
    mean_force_n: float | None
    peak_force_n: float | None
    method: ContactMethod
    body: str = ""

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class ContactResult:
    """Contacts found by one method on one source (``source`` id or ``"estimate"``)."""

    contacts: tuple[Contact, ...]
    method: ContactMethod
    source: str
    settings: ContactSettings
    detail: str = ""

    @property
    def total_duration_s(self) -> float:
        return float(sum(c.duration_s for c in self.contacts))

    @property
    def longest(self) -> Contact | None:
        return max(self.contacts, key=lambda c: c.duration_s, default=None)


@dataclass(frozen=True, eq=False)
class ExternalForceEstimate:
    """``data``: columns t (s), fx, fy, fz (world N), fx_b (N along x_b), magnitude (N, the
    chosen axis); ``acceleration``: what the acceleration came from."""

    data: pd.DataFrame
    acceleration: str
    cutoff_hz: float
    axis: ForceAxis


# --------------------------------------------------------------------------- intervals
def detect_intervals(
    t: npt.ArrayLike, magnitude: npt.ArrayLike, settings: ContactSettings
) -> tuple[tuple[int, int], ...]:
    """Index pairs ``(first, last)`` (inclusive) of the contact intervals of ``magnitude``.

    NaN counts as below every threshold.
    """
    tt = np.asarray(t, dtype=np.float64)
    m = np.nan_to_num(np.asarray(magnitude, dtype=np.float64), nan=0.0)
    above_off = m > settings.off_threshold_n
    if tt.size == 0 or not np.any(m >= settings.on_threshold_n):
        return ()
    # runs of "above off"; keep those that reach "on" somewhere
    edges = np.diff(np.concatenate([[0], above_off.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    on_cum = np.concatenate([[0], np.cumsum(m >= settings.on_threshold_n)])
    runs = [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)
            if on_cum[b + 1] - on_cum[a] > 0]
    merged: list[tuple[int, int]] = []
    for a, b in runs:
        if merged and tt[a] - tt[merged[-1][1]] <= settings.merge_gap_s:
            merged[-1] = (merged[-1][0], b)
        else:
            merged.append((a, b))
    return tuple((a, b) for a, b in merged if tt[b] - tt[a] >= settings.min_duration_s)


def _contacts(t: FloatArray, mag: FloatArray, settings: ContactSettings, method: ContactMethod,
              body: str, with_force: bool = True) -> tuple[Contact, ...]:
    out = []
    for a, b in detect_intervals(t, mag, settings):
        seg = mag[a:b + 1]
        seg = seg[np.isfinite(seg)]
        out.append(Contact(
            float(t[a]), float(t[b]),
            float(seg.mean()) if with_force and seg.size else None,
            float(seg.max()) if with_force and seg.size else None, method, body))
    return tuple(out)


# --------------------------------------------------------------------------- (a) sensor
def contacts_from_force(
    force: Stream, settings: ContactSettings | None = None, window: Window | None = None,
    axis: ForceAxis = ForceAxis.NORM,
) -> ContactResult | NotApplicable:
    """Contacts from a measured force stream (magnitude of fx, fy, fz; NaN axes ignored)."""
    cfg = settings or ContactSettings()
    part = Window.of(window).clip(force.data)
    f = part[["fx", "fy", "fz"]].to_numpy(np.float64)
    have = np.isfinite(f).any(axis=0)
    if len(part) < 2 or not have.any():
        return NotApplicable(f"force stream {force.source}:{force.topic} has no finite samples "
                             "in the window")
    if axis is ForceAxis.BODY_X:
        mag = np.abs(f[:, 0])
    else:
        cols = [0, 1] if axis is ForceAxis.HORIZONTAL else [0, 1, 2]
        sub = np.where(np.isfinite(f[:, cols]), f[:, cols], 0.0)
        mag = np.linalg.norm(sub, axis=1)
        mag[~np.isfinite(f[:, cols]).any(axis=1)] = np.nan
    t = part["t"].to_numpy(np.float64)
    return ContactResult(_contacts(t, mag, cfg, ContactMethod.FORCE_SENSOR, force.body),
                         ContactMethod.FORCE_SENSOR, force.source, cfg,
                         f"|F| ({axis.value}) of {force.source}:{force.topic}")


# --------------------------------------------------------------------------- (b) estimate
def body_force(rpm: FloatArray, params: VehicleParams) -> FloatArray:
    """Body-frame thrust F_b (N, (M, 3)) from rpm columns rpm1..rpm6 (M, 6), Eq. (1)."""
    rotors = rpm[:, :4]
    ducts = rpm[:, 4:6]
    fz = params.rotor_thrust_n_per_rpm2 * np.sum(rotors**2, axis=1)
    duct = np.where(ducts >= 0, params.duct_push_n_per_rpm2 * ducts**2,
                    -params.duct_pull_n_per_rpm2 * ducts**2)
    fx = np.sum(duct, axis=1)
    return np.stack([fx, np.zeros_like(fx), fz], axis=1)


def _lowpass(x: FloatArray, dt: float, cutoff: float) -> FloatArray:
    if x.shape[0] <= 15:
        return x
    return sosfiltfilt(butter2_lowpass_sos(cutoff, 1.0 / dt), x, axis=0)


def _on_grid(frame: pd.DataFrame, cols: list[str], grid: FloatArray, dt: float,
             max_gap_s: float) -> FloatArray:
    """Values of ``cols`` on ``grid``: bin means for a stream faster than the grid (anti-alias),
    linear interpolation otherwise; NaN where there is no data."""
    t = frame["t"].to_numpy(np.float64)
    v = frame[cols].to_numpy(np.float64)
    ok = np.isfinite(t) & np.all(np.isfinite(v), axis=1)
    t, v = t[ok], v[ok]
    if t.size >= 2 and float(np.median(np.diff(t))) < 0.5 * dt:
        idx = np.rint((t - grid[0]) / dt).astype(np.int64)
        inside = (idx >= 0) & (idx < grid.size)
        idx, vv = idx[inside], v[inside]
        cnt = np.bincount(idx, minlength=grid.size).astype(np.float64)
        out = np.full((grid.size, len(cols)), np.nan)
        for j in range(len(cols)):
            s = np.bincount(idx, weights=vv[:, j], minlength=grid.size)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[:, j] = np.where(cnt > 0, s / cnt, np.nan)
        good = np.isfinite(out[:, 0])
        if good.sum() >= 2:  # fill empty bins shorter than the gap limit
            gi = np.flatnonzero(good)
            for j in range(len(cols)):
                filled = np.interp(grid, grid[gi], out[gi, j])
                out[:, j] = filled
            nxt = np.searchsorted(grid[gi], grid)
            nxt = np.clip(nxt, 1, gi.size - 1)
            gap = grid[gi][nxt] - grid[gi][nxt - 1]
            out[(gap > max_gap_s) | (grid < grid[gi[0]]) | (grid > grid[gi[-1]])] = np.nan
        return out
    return interp_columns(frame.loc[ok], grid, cols, max_gap_s=max_gap_s)


def _fill(x: FloatArray) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    good = np.all(np.isfinite(x), axis=1)
    if good.sum() < 2:
        return x, good
    idx = np.arange(x.shape[0])
    out = np.stack([np.interp(idx, idx[good], x[good, j]) for j in range(x.shape[1])], axis=1)
    return out, good


def estimate_external_force(
    trial: Trial,
    params: VehicleParams | None = None,
    *,
    acceleration: AccelerationSource = AccelerationSource.AUTO,
    position_roles: tuple[str, ...] = (SourceRole.MOCAP.value, SourceRole.FLIGHT_LOG.value, "*"),
    cutoff_hz: float = 5.0,
    dt_s: float = 0.01,
    axis: ForceAxis = ForceAxis.HORIZONTAL,
    window: Window | None = None,
    max_gap_s: float = 0.2,
) -> ExternalForceEstimate | NotApplicable:
    """External force on the vehicle, world frame, N (see the module docstring).

    Not applicable without RPM (rotors and ducts), attitude, or an acceleration source.
    """
    p = params or trial.meta.vehicle
    rpm_s = trial.stream(StreamKind.RPM)
    if rpm_s is None or rpm_s.samples < 2:
        return NotApplicable("no rpm stream: the thrust model needs logged RPMs")
    rpm_cols = [f"rpm{i}" for i in range(1, 7)]
    rpm_f = rpm_s.data.copy()
    rpm_vals = rpm_f[rpm_cols].to_numpy(np.float64)
    if not np.isfinite(rpm_vals[:, :4]).all(axis=1).any():
        return NotApplicable("rotor rpm1..rpm4 are never all finite")
    # a vehicle without ducts (or ducts not logged): no duct force
    rpm_f[["rpm5", "rpm6"]] = np.nan_to_num(rpm_vals[:, 4:6], nan=0.0)
    att_s = trial.stream(StreamKind.ATTITUDE)
    if att_s is None or att_s.samples < 2:
        return NotApplicable("no attitude stream: F_ext needs the body-to-world rotation")
    imu = trial.stream(StreamKind.ACCELERATION)
    use_imu = (acceleration is AccelerationSource.IMU
               or (acceleration is AccelerationSource.AUTO and imu is not None
                   and imu.samples > 10))
    pos: Stream | NotApplicable = NotApplicable("not needed")
    if use_imu:
        if imu is None or imu.samples < 10:
            return NotApplicable("no acceleration (IMU) stream")
        spans = [rpm_s.data["t"], att_s.data["t"], imu.data["t"]]
    else:
        pos = select_stream(trial, StreamKind.POSITION, position_roles)
        if isinstance(pos, NotApplicable):
            return NotApplicable(f"no acceleration source: {pos.reason}")
        spans = [rpm_s.data["t"], att_s.data["t"], pos.data["t"]]
    t0 = max(float(s.iloc[0]) for s in spans)
    t1 = min(float(s.iloc[-1]) for s in spans)
    win = Window.of(window)
    if win.start_s is not None:
        t0 = max(t0, win.start_s)
    if win.end_s is not None:
        t1 = min(t1, win.end_s)
    if t1 - t0 < 20 * dt_s:
        return NotApplicable(f"rpm, attitude and acceleration overlap only {max(t1 - t0, 0):.3f} s")
    grid = uniform_grid(t0, t1, dt_s)
    rpm_g, rpm_ok = _fill(_on_grid(rpm_f, rpm_cols, grid, dt_s, max_gap_s))
    att = att_s.data
    q = slerp_quat(grid, att["t"].to_numpy(np.float64),
                   att[["qw", "qx", "qy", "qz"]].to_numpy(np.float64), max_gap_s=max_gap_s)
    q_ok = np.all(np.isfinite(q), axis=1)
    q_fill = np.where(q_ok[:, None], q, np.array([1.0, 0.0, 0.0, 0.0]))
    rot = matrix_from_quat(q_fill)
    f_b = body_force(rpm_g, p)
    m = p.mass_kg
    if use_imu:
        assert imu is not None
        acc, acc_ok = _fill(_on_grid(imu.data, ["ax", "ay", "az"], grid, dt_s, max_gap_s))
        f_ext_b = m * acc - f_b
        f_ext = np.einsum("nij,nj->ni", rot, f_ext_b)
        source = f"imu {imu.source}:{imu.topic}"
    else:
        assert isinstance(pos, Stream)
        xyz, acc_ok = _fill(interp_columns(pos.data, grid, ["x", "y", "z"], max_gap_s))
        xyz = _lowpass(xyz, dt_s, cutoff_hz)
        a_w = np.gradient(np.gradient(xyz, dt_s, axis=0), dt_s, axis=0)
        weight = np.array([0.0, 0.0, m * p.gravity_m_s2])
        f_ext = m * a_w - np.einsum("nij,nj->ni", rot, f_b) + weight
        source = f"positions {pos.source}:{pos.topic} differentiated twice"
    f_ext = _lowpass(f_ext, dt_s, cutoff_hz)
    valid = rpm_ok & q_ok & acc_ok
    f_ext[~valid] = np.nan
    fx_b = np.einsum("nij,ni->nj", rot, f_ext)[:, 0]
    if axis is ForceAxis.HORIZONTAL:
        mag = np.hypot(f_ext[:, 0], f_ext[:, 1])
    elif axis is ForceAxis.NORM:
        mag = np.linalg.norm(f_ext, axis=1)
    else:
        mag = np.abs(fx_b)
    data = pd.DataFrame({"t": grid, "fx": f_ext[:, 0], "fy": f_ext[:, 1], "fz": f_ext[:, 2],
                         "fx_b": fx_b, "magnitude": mag})
    return ExternalForceEstimate(data, source, cutoff_hz, axis)


def contacts_from_external_force(
    trial: Trial,
    settings: ContactSettings | None = None,
    window: Window | None = None,
    *,
    acceleration: AccelerationSource = AccelerationSource.AUTO,
    axis: ForceAxis = ForceAxis.HORIZONTAL,
    cutoff_hz: float = 5.0,
) -> ContactResult | NotApplicable:
    """Contacts from the external-force estimate (method b)."""
    cfg = settings or ContactSettings()
    est = estimate_external_force(trial, acceleration=acceleration, axis=axis,
                                  cutoff_hz=cutoff_hz, window=window)
    if isinstance(est, NotApplicable):
        return est
    t = est.data["t"].to_numpy(np.float64)
    mag = est.data["magnitude"].to_numpy(np.float64)
    body = trial.meta.objects[0] if trial.meta.objects else ""
    return ContactResult(_contacts(t, mag, cfg, ContactMethod.EXTERNAL_FORCE, body),
                         ContactMethod.EXTERNAL_FORCE, "estimate", cfg,
                         f"|F_ext| ({axis.value}) from {est.acceleration}, "
                         f"low-pass {cutoff_hz} Hz")


# --------------------------------------------------------------------------- (c) objects
def contacts_from_object_motion(
    trial: Trial,
    body: str,
    *,
    window: Window | None = None,
    min_speed_m_s: float = 0.03,
    min_rate_rad_s: float = 0.05,
    max_distance_m: float = 1.0,
    min_duration_s: float = 0.2,
    cutoff_hz: float = 2.0,
    dt_s: float = 0.01,
) -> ContactResult | NotApplicable:
    """Contacts as the stretches where object ``body`` moves or turns with the vehicle near it."""
    obj = select_stream(trial, StreamKind.POSITION, ("*",), body=body)
    if isinstance(obj, NotApplicable):
        return obj
    veh = select_stream(trial, StreamKind.POSITION, (obj.source, SourceRole.MOCAP.value, "*"))
    if isinstance(veh, NotApplicable):
        return veh
    win = Window.of(window)
    o = win.clip(obj.data)
    if len(o) < 20:
        return NotApplicable(f"only {len(o)} samples of object {body!r} in the window")
    tt = o["t"].to_numpy(np.float64)
    grid = uniform_grid(float(tt[0]), float(tt[-1]), dt_s)
    p_o, ok_o = _fill(interp_columns(o, grid, ["x", "y", "z"], 0.2))
    p_o = _lowpass(p_o, dt_s, cutoff_hz)
    speed = np.linalg.norm(np.gradient(p_o, dt_s, axis=0), axis=1)
    moving = speed > min_speed_m_s
    att = trial.stream(StreamKind.ATTITUDE, body=body)
    if att is not None and att.samples > 20:
        q = slerp_quat(grid, att.data["t"].to_numpy(np.float64),
                       att.data[["qw", "qx", "qy", "qz"]].to_numpy(np.float64), 0.2)
        qok = np.all(np.isfinite(q), axis=1)
        if qok.sum() > 20:
            # rotation vector relative to the first orientation, filtered, then differentiated
            # (a rate magnitude from noisy sample-to-sample angles would be biased upward)
            qf = np.where(qok[:, None], q, q[qok][0])
            r = rotations.from_quat_wxyz(qf)
            rv = rotations.as_rotvec(rotations.compose(rotations.inv(r[:1]), r))
            rv = _lowpass(rv, dt_s, cutoff_hz)
            rate = np.linalg.norm(np.gradient(rv, dt_s, axis=0), axis=1)
            moving |= rate > min_rate_rad_s
    p_v = interp_columns(veh.data, grid, ["x", "y", "z"], 0.2)
    near = np.linalg.norm(p_v - p_o, axis=1) <= max_distance_m
    active = (moving & near & ok_o).astype(np.float64)
    cfg = ContactSettings(on_threshold_n=0.5, off_threshold_n=0.5, min_duration_s=min_duration_s)
    contacts = _contacts(grid, active, cfg, ContactMethod.OBJECT_MOTION, body, with_force=False)
    return ContactResult(contacts, ContactMethod.OBJECT_MOTION, obj.source, cfg,
                         f"object {body!r} speed > {min_speed_m_s} m/s or rate > "
                         f"{min_rate_rad_s} rad/s within {max_distance_m} m of the vehicle")
