"""The analysis panels of any trial, built from its streams (PX4 Flight Review's set and more).

In page order: the x-y path; position and velocity per axis, every source of the vehicle's pose
against the setpoint; roll, pitch, yaw against the attitude setpoint; body rates; actuator
outputs per channel (rotors 1-4, ducts 5-6); motor and duct speed; interaction force; raw
acceleration, acceleration and angular-rate spectra and spectrograms, IMU vibration metrics
(vibration); estimator innovations and test ratios; the other tracked bodies; mocap markers;
logged messages; parameters changed in flight (:mod:`.px4`). DuctAM trials add, after the
tracking panels, those of :mod:`.ductam` (tracking error, path coloured by error, object
motion, contact force, duct speed against the push). Flight-mode, disarmed and contact
intervals shade every time panel, parameter changes mark it. A panel whose streams are
absent is not drawn; for PX4 logs the panels Flight Review users expect but whose topics the
log lacks (or logs as 0 throughout) are listed as :class:`Omitted`.

Units: m, m/s, deg, deg/s, rpm, N, m/s^2; spectra in (unit)^2/Hz, spectrograms in dB.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ductam_logs.metrics.world_frames import imu_orientation_note
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial
from ductam_logs.reports.panels.ductam import ductam_panels
from ductam_logs.reports.panels.model import (
    Band,
    Image,
    Line,
    Omitted,
    Panel,
    PanelKind,
    PanelSet,
    SeriesTable,
)
from ductam_logs.reports.panels.px4 import (
    Px4Panels,
    estimator_panels,
    parameter_marks,
    parameter_panel,
    vibration_panels,
)
from ductam_logs.reports.panels.series import make_table, make_xy_table
from ductam_logs.reports.panels.shading import bands_for, contact_bands

__all__ = ["AXIS_COLOURS", "CHANNEL_COLOURS", "build_panels"]

FloatArray = npt.NDArray[np.float64]

AXIS_COLOURS = ("#1f77b4", "#2ca02c", "#d62728")
#: Rotors 1-4 and ducts 5-6: six clearly different hues (ducts purple and brown).
CHANNEL_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                   "#e377c2", "#17becf")
SOURCE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2")
#: Second, third ... source of one quantity (none of them an axis colour).
OTHER_SOURCES = ("#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")
SETPOINT = "#111111"
MAX_BODIES = 8
#: Time columns of a spectrogram at most (neighbouring columns averaged): 240 columns of 129
#: frequencies keep the 10-minute flight's page under its 3 MB budget (400 took 0.2 MB more).
SPECTROGRAM_COLUMNS = 240


def _finite(stream: Stream, cols: Sequence[str]) -> list[str]:
    data = stream.data
    return [c for c in cols if c in data.columns and bool(data[c].notna().any())]


def _label(stream: Stream) -> str:
    return stream.topic or stream.source


class _Builder:
    """Collects panels and omissions for one trial."""

    def __init__(self, trial: Trial, contacts: Sequence[tuple[float, float]]) -> None:
        self.trial = trial
        self.bands: tuple[Band, ...] = (bands_for(trial) + contact_bands(contacts)
                                        + parameter_marks(trial))
        self.panels: list[Panel] = []
        self.omitted: list[Omitted] = []
        self.is_px4 = any(s.format == "ulog" for s in trial.sources)

    def vehicle(self, kind: StreamKind) -> list[Stream]:
        return [s for s in self.trial.find(kind, self.trial.meta.vehicle_body) if s.samples]

    def add(self, panel: Panel) -> None:
        if panel.lines or panel.image is not None:
            self.panels.append(panel)

    def omit(self, title: str, reason: str, group: str) -> None:
        self.omitted.append(Omitted(title, reason, group))

    # ------------------------------------------------------------------ tracking
    def path(self) -> None:
        tables: list[SeriesTable] = []
        lines: list[Line] = []
        moving = [s for s in self.vehicle(StreamKind.POSITION)
                  if len(_finite(s, ["x", "y"])) == 2 and s.samples > 1]
        extent = max((_xy_extent(s) for s in moving), default=0.0)
        if not moving and self.vehicle(StreamKind.POSITION):
            self.omit("Path, top view", "no vehicle position stream has an x-y position (the "
                      "estimator did not estimate it, or only z is logged).", "Tracking")
            return
        if moving and extent < 0.01:
            self.omit("Path, top view", f"the vehicle's x-y position spans {extent * 100:.2f} cm "
                      "(it did not move): see the position panels.", "Tracking")
            return
        for i, s in enumerate(moving):
            tables.append(make_xy_table(s.data["t"], s.data["x"], s.data["y"]))
            lines.append(Line(len(tables) - 1, "y", _label(s),
                              SOURCE_COLOURS[i % len(SOURCE_COLOURS)]))
        with_ref = ""
        for s in self.vehicle(StreamKind.REFERENCE)[:1]:
            if len(_finite(s, ["x", "y"])) == 2:
                tables.append(make_xy_table(s.data["t"], s.data["x"], s.data["y"]))
                lines.append(Line(len(tables) - 1, "y", f"setpoint ({_label(s)})", SETPOINT,
                                  "dashed"))
                with_ref = " and the position setpoint"
        self.add(Panel("path", "Path, top view", "x-y of every source of the vehicle's "
                       f"position (world frame, z up){with_ref}.",
                       PanelKind.XY, "x (m)", "y (m)", tuple(tables), tuple(lines), height=380,
                       group="Tracking"))

    def per_axis(self, kind: StreamKind, ref_kind: StreamKind | None, axes: Sequence[str],
                 names: Sequence[str], unit: str, scale: float, group: str,
                 key: str, what: str) -> None:
        streams = self.vehicle(kind)
        refs = self.vehicle(ref_kind)[:1] if ref_kind is not None else []
        for j, (axis, name) in enumerate(zip(axes, names, strict=True)):
            tables: list[SeriesTable] = []
            lines: list[Line] = []
            drawn: list[str] = []
            for i, s in enumerate(streams):
                if _finite(s, [axis]):
                    drawn.append(s.source)
                    tables.append(make_table(s.data["t"], [_values(s, axis) * scale], [axis]))
                    colour = AXIS_COLOURS[j] if i == 0 else \
                        OTHER_SOURCES[(i - 1) % len(OTHER_SOURCES)]
                    lines.append(Line(len(tables) - 1, axis, _label(s), colour))
            if not lines:
                continue
            has_ref = False
            for r in refs:
                if _finite(r, [axis]):
                    drawn.append(r.source)
                    tables.append(make_table(r.data["t"], [_values(r, axis) * scale], [axis]))
                    lines.append(Line(len(tables) - 1, axis, f"setpoint ({_label(r)})", SETPOINT,
                                      "dashed"))
                    has_ref = True
            caption = (f"{what} {name} of every source against the setpoint." if has_ref
                       else f"{what} {name} of every source; no setpoint for this axis in "
                       "the log." if ref_kind is not None
                       else f"{what} {name} of every source (no setpoint is logged for it).")
            imu = [n for x in streams if _finite(x, [axis])
                   and (n := imu_orientation_note(self.trial, x))] if kind is \
                StreamKind.ATTITUDE else []
            if imu:
                caption += " " + imu[0][0].upper() + imu[0][1:] + "."
            self.add(Panel(f"{key}-{axis}", f"{what}: {name}", caption,
                           PanelKind.TIME, "time (s)", f"{name} ({unit})", tuple(tables),
                           tuple(lines), self.bands, group=group, sources=tuple(drawn)))

    # ------------------------------------------------------------------ actuators, rpm, force
    def channels(self, kind: StreamKind, cols: Sequence[str], labels: Sequence[str],
                 unit: str, scale: float, key: str, title: str, group: str,
                 note: str = "") -> None:
        for n, s in enumerate(s for s in self.trial.find(kind) if s.samples):
            present = _finite(s, cols)
            if not present:
                continue
            table = make_table(s.data["t"], [s.data[c].to_numpy(np.float64) * scale
                                             for c in present], present)
            lines = tuple(Line(0, c, labels[list(cols).index(c)],
                               CHANNEL_COLOURS[list(cols).index(c) % len(CHANNEL_COLOURS)])
                          for c in present)
            body = "" if s.body in ("", self.trial.meta.vehicle_body) else f" ({s.body})"
            self.add(Panel(f"{key}-{n}", f"{title}{body}: {_label(s)}",
                           f"{title} from {_label(s)} (source {s.source}), one line per "
                           f"channel.{note}",
                           PanelKind.TIME, "time (s)", unit, (table,), lines, self.bands,
                           group=group, sources=(s.source,)))

    # ------------------------------------------------------------------ vibration
    def vibration(self) -> None:
        acc = self.vehicle(StreamKind.ACCELERATION)
        gyro = self.vehicle(StreamKind.ANGULAR_VELOCITY)
        if acc:
            s = acc[0]
            present = _finite(s, ["ax", "ay", "az"])
            if present:
                table = make_table(s.data["t"], [s.data[c] for c in present], present)
                self.add(Panel("accel-raw", f"Raw acceleration: {_label(s)}",
                               "Body-frame specific force (gravity included). Rule of thumb in "
                               "PX4's log guide: z touching x/y in hover means too much "
                               "vibration.", PanelKind.TIME, "time (s)", "acceleration (m/s²)",
                               (table,), tuple(Line(0, c, c[-1], AXIS_COLOURS[i])
                                               for i, c in enumerate(present)), self.bands,
                               group="Vibration", sources=(s.source,)))
        for streams, cols, unit, scale, key, what in (
                (acc, ["ax", "ay", "az"], "(m/s²)²/Hz", 1.0, "accel", "acceleration"),
                (gyro, ["wx", "wy", "wz"], "(deg/s)²/Hz", float(np.degrees(1.0)), "gyro",
                 "angular rate")):
            if not streams:
                continue
            # a stream constant in every sample (a mocap odometry with zero rates) measured
            # nothing: its spectrum would be the numeric floor
            varying = [x for x in streams if _varies(x, cols)]
            if not varying:
                self.omit(f"{what.capitalize()} spectrum", f"{_label(streams[0])} is constant "
                          "in every sample (not measured).", "Vibration")
                continue
            s = varying[0]
            spec = _spectra(s, cols, scale)
            if spec is None:
                self.omit(f"{what.capitalize()} spectrum", f"{_label(s)} has too few evenly "
                          "spaced samples for a spectrum (needs 64 at a steady rate).",
                          "Vibration")
                continue
            freq, psd, fs = spec
            table = SeriesTable(freq, psd, tuple(cols))
            self.add(Panel(f"{key}-psd", f"{what.capitalize()} power spectral density: "
                           f"{_label(s)}", f"Welch estimate over the whole log, sample rate "
                           f"{fs:.0f} Hz (Nyquist {fs / 2:.0f} Hz). Flight Review's "
                           "vibration levels are set on the vibration metrics, not on a "
                           "spectrum.", PanelKind.SPECTRUM,
                           "frequency (Hz)", unit, (table,),
                           tuple(Line(0, c, c[-1], AXIS_COLOURS[i]) for i, c in enumerate(cols)
                                 if np.isfinite(psd[:, i]).any()),
                           log_y=True, group="Vibration"))
            image = _spectrogram(s, cols, scale)
            if image is not None:
                self.add(Panel(f"{key}-spectrogram", f"{what.capitalize()} spectrogram: "
                               f"{_label(s)}", "Power spectral density over time, sum of the "
                               "three axes, in dB (as Flight Review's \"Power Spectral "
                               "Density\" plots): ideally only the lowest few Hz are bright.",
                               PanelKind.SPECTROGRAM, "time (s)", "frequency (Hz)",
                               image=image, height=220, group="Vibration"))
        self.extend(vibration_panels(self.trial, self.bands, self.is_px4))

    def extend(self, more: Px4Panels) -> None:
        for panel in more.panels:
            self.add(panel)
        self.omitted += more.omitted

    # ------------------------------------------------------------------ other bodies, markers
    def bodies(self) -> None:
        vehicle = self.trial.meta.vehicle_body
        shown = 0
        for body in self.trial.bodies(StreamKind.POSITION):
            if body == vehicle:
                continue
            streams = [s for s in self.trial.find(StreamKind.POSITION, body) if s.samples > 1]
            if not streams:
                continue
            if shown >= MAX_BODIES:
                self.omit(f"Body {body}", f"more than {MAX_BODIES} bodies: only the first "
                          f"{MAX_BODIES} are drawn.", "Bodies")
                continue
            s = streams[0]
            present = _finite(s, ["x", "y", "z"])
            if not present:
                continue
            table = make_table(s.data["t"], [s.data[c] for c in present], present)
            self.add(Panel(f"body-{shown}", f"Position of {body}: {_label(s)}",
                           (f"x, y, z of the TF frame {body} relative to its parent frame, as "
                            f"published on {s.topic} (not composed into a world frame; source "
                            f"{s.source})." if s.topic.rsplit("/", 1)[-1] in ("tf", "tf_static")
                            else f"World x, y, z of the tracked body {body} (source "
                            f"{s.source})."),
                           PanelKind.TIME, "time (s)", "position (m)", (table,),
                           tuple(Line(0, c, c, AXIS_COLOURS[i]) for i, c in enumerate(present)),
                           self.bands, group="Bodies", sources=(s.source,)))
            shown += 1
        for n, s in enumerate(s for s in self.trial.find(StreamKind.MARKERS) if s.samples):
            data = s.data
            ok = data[["x", "y", "z"]].notna().all(axis=1).to_numpy()
            t = data["t"].to_numpy(np.float64)
            frames, index = np.unique(t, return_inverse=True)
            visible = np.bincount(index, weights=ok.astype(np.float64), minlength=frames.size)
            names = data["marker"].nunique()
            table = make_table(frames, [visible], ["visible"])
            self.add(Panel(f"markers-{n}", f"Visible markers of {s.body}: {_label(s)}",
                           f"Markers with a position in each frame, of {names} named; dips are "
                           "occlusions.", PanelKind.TIME, "time (s)", "markers", (table,),
                           (Line(0, "visible", "visible markers", CHANNEL_COLOURS[n % 8]),),
                           self.bands, height=180, group="Bodies", sources=(s.source,)))

    # ------------------------------------------------------------------ messages
    def messages(self) -> None:
        rows_t: list[float] = []
        rows_level: list[float] = []
        drawn: list[str] = []
        levels = {"debug": 0.0, "info": 1.0, "warning": 2.0, "error": 3.0}
        for s in self.trial.find(StreamKind.EVENTS):
            logs = s.data[s.data["kind"] == "log"]
            drawn += [s.source] if len(logs) else []
            rows_t += logs["t"].astype(float).tolist()
            rows_level += [levels.get(str(v), 1.0) for v in logs["level"]]
        if not rows_t:
            return
        t = np.asarray(rows_t)
        lv = np.asarray(rows_level)
        table = SeriesTable(t, lv[:, None], ("level",))
        self.add(Panel("messages", "Logged messages", "One mark per logged message at its "
                       "time: 0 debug, 1 info, 2 warning, 3 error (texts in the events table "
                       "below).", PanelKind.TIME, "time (s)", "level", (table,),
                       (Line(0, "level", "message", "#444444", "dots"),), self.bands,
                       height=150, group="Events", sources=tuple(drawn)))

    def px4_omissions(self) -> None:
        if self.is_px4 and not self.vehicle(StreamKind.RATE_REFERENCE):
            self.omit("Body-rate setpoint", "topic vehicle_rates_setpoint not in this log: the "
                      "rate panels show the estimate only.", "Attitude")


def _values(stream: Stream, column: str) -> FloatArray:
    values = stream.data[column].to_numpy(np.float64)
    if column == "yaw" and stream.kind in (StreamKind.ATTITUDE, StreamKind.ATTITUDE_REFERENCE):
        out = values.copy()
        ok = np.isfinite(out)
        out[ok] = np.unwrap(out[ok])
        return out
    return values


def _uniform(stream: Stream, cols: Sequence[str], scale: float
             ) -> tuple[FloatArray, FloatArray, float] | None:
    """The stream resampled onto an even grid at its median rate: (t, values (N, k), fs)."""
    t = stream.data["t"].to_numpy(np.float64)
    if t.size < 64:
        return None
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        return None
    grid = np.arange(t[0], t[-1], dt)
    if grid.size < 64:
        return None
    values = np.full((grid.size, len(cols)), np.nan)
    for i, c in enumerate(cols):
        v = stream.data[c].to_numpy(np.float64) * scale
        ok = np.isfinite(v)
        if ok.sum() >= 64:
            values[:, i] = np.interp(grid, t[ok], v[ok])
    return grid, values, 1.0 / dt


def _xy_extent(stream: Stream) -> float:
    """The larger of the x and y ranges over the finite samples, m (0 when none)."""
    xy = stream.data[["x", "y"]].to_numpy(np.float64)
    out = 0.0
    for col in xy.T:
        v = col[np.isfinite(col)]
        if v.size:
            out = max(out, float(v.max() - v.min()))
    return out


def _varies(stream: Stream, cols: list[str]) -> bool:
    """Some column of ``cols`` takes more than one finite value."""
    for c in cols:
        if c in stream.data:
            v = stream.data[c].to_numpy(np.float64)
            v = v[np.isfinite(v)]
            if v.size and float(v.max()) != float(v.min()):
                return True
    return False


def _spectra(stream: Stream, cols: Sequence[str], scale: float
             ) -> tuple[FloatArray, FloatArray, float] | None:
    from ductam_logs.reports.panels.spectra import welch

    uni = _uniform(stream, cols, scale)
    if uni is None:
        return None
    _, values, fs = uni
    nper = int(min(1024, 2 ** np.floor(np.log2(values.shape[0] / 4)))) \
        if values.shape[0] >= 256 else 64
    out = []
    freq = np.zeros(0)
    for i in range(values.shape[1]):
        col = values[:, i]
        if np.isfinite(col).all():
            freq, p = welch(col - col.mean(), fs=fs, nperseg=nper)
        else:
            p = None
        out.append(p)
    if not freq.size:
        return None
    psd = np.column_stack([p if p is not None else np.full(freq.size, np.nan) for p in out])
    keep = freq > 0
    return freq[keep], np.maximum(psd[keep], 1e-12), fs


def _spectrogram(stream: Stream, cols: Sequence[str], scale: float) -> Image | None:
    from ductam_logs.reports.panels.spectra import spectrogram

    uni = _uniform(stream, cols, scale)
    if uni is None or uni[1].shape[0] < 512:
        return None
    t, values, fs = uni
    ok = [i for i in range(values.shape[1]) if np.isfinite(values[:, i]).all()]
    if not ok:
        return None
    nper = 256
    total = None
    times = np.zeros(0)
    freq = np.zeros(0)
    for i in ok:
        freq, times, sxx = spectrogram(values[:, i] - values[:, i].mean(), fs=fs, nperseg=nper,
                                       noverlap=nper // 2)
        total = sxx if total is None else total + sxx
    assert total is not None
    step = max(1, int(np.ceil(times.size / SPECTROGRAM_COLUMNS)))
    if step > 1:
        cut = (times.size // step) * step
        total = total[:, :cut].reshape(total.shape[0], -1, step).mean(axis=2)
        times = times[:cut].reshape(-1, step).mean(axis=1)
    db = 10.0 * np.log10(np.maximum(total, 1e-12))
    return Image(db.astype(np.float64), float(t[0] + times[0]), float(t[0] + times[-1]),
                 float(freq[0]), float(freq[-1]), "PSD (dB)")


def build_panels(trial: Trial, contacts: Sequence[tuple[float, float]] = ()) -> PanelSet:
    """Every panel the trial's streams allow, in page order, and what is left out and why."""
    b = _Builder(trial, contacts)
    b.path()
    b.per_axis(StreamKind.POSITION, StreamKind.REFERENCE, ("x", "y", "z"), ("x", "y", "z"), "m",
               1.0, "Tracking", "pos", "Position")
    b.per_axis(StreamKind.POSITION, StreamKind.REFERENCE, ("vx", "vy", "vz"),
               ("vx", "vy", "vz"), "m/s", 1.0, "Tracking", "vel", "Velocity")
    extra, left_out = ductam_panels(trial, b.bands, contacts)
    for panel in extra:
        b.add(panel)
    b.omitted += left_out
    deg = float(np.degrees(1.0))
    b.per_axis(StreamKind.ATTITUDE, StreamKind.ATTITUDE_REFERENCE, ("roll", "pitch", "yaw"),
               ("roll", "pitch", "yaw"), "deg", deg, "Attitude", "att", "Attitude")
    b.per_axis(StreamKind.ANGULAR_VELOCITY, StreamKind.RATE_REFERENCE, ("wx", "wy", "wz"),
               ("roll rate", "pitch rate", "yaw rate"), "deg/s", deg, "Attitude", "rate",
               "Body rate")
    veh = trial.meta.vehicle
    stated = set(trial.meta.vehicle_stated)
    roles = ("" if {"rotor_channels", "duct_channels"} <= stated else
             f" Which output is a rotor or a duct is assumed (the paper's DuctAM: rotors "
             f"{veh.rotor_channels}, ducts {veh.duct_channels}); the log does not say.")
    pwm = ("" if {"pwm_min_us", "pwm_max_us"} <= stated else
           f" PWM is normalised with the assumed range {veh.pwm_min_us:g}..{veh.pwm_max_us:g} "
           "us (a value outside -1..1 is outside that range).")
    b.channels(StreamKind.ACTUATORS, [f"u{i}" for i in range(1, 7)],
               ["rotor 1", "rotor 2", "rotor 3", "rotor 4", "duct 5", "duct 6"],
               "normalized command", 1.0, "act", "Actuator outputs", "Actuators", roles + pwm)
    b.channels(StreamKind.RPM, [f"rpm{i}" for i in range(1, 7)],
               ["rotor 1", "rotor 2", "rotor 3", "rotor 4", "duct 5", "duct 6"],
               "speed (rpm)", 1.0, "rpm", "Motor and duct speed", "Actuators", roles)
    if b.is_px4 and not [s for s in trial.find(StreamKind.RPM) if s.samples]:
        b.omit("Motor and duct speed", "no esc_status with rpm in this log.", "Actuators")
    b.channels(StreamKind.FORCE, ["fx", "fy", "fz"], ["fx", "fy", "fz"], "force (N)", 1.0,
               "force", "Interaction force", "Force")
    b.vibration()
    b.extend(estimator_panels(trial, b.bands, b.is_px4))
    b.bodies()
    b.messages()
    b.extend(parameter_panel(trial, b.bands, b.is_px4))
    b.px4_omissions()
    return PanelSet(tuple(b.panels), tuple(b.omitted))
