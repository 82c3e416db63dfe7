"""Time (and optional spatial) alignment of a trial's sources onto the flight log.

Each source arrives on its own clock (the loader starts every source at t = 0 unless the manifest
gives ``clock_offset_s``). Before any metric, the clock offset of every other source that sees the
vehicle (the motion capture, an onboard bag) is estimated against the **reference source** (the
flight log, whose clock the controller used) by cross-correlating shared signals:

* height ``z`` (world z up; invariant to a horizontal translation or yaw between the frames), and
* speed ``|v|`` (invariant to any rigid transform between the frames),

both resampled on a uniform grid (``dt_s``, default 5 ms), low-pass filtered (zero phase) and
normalized. The normalized cross-correlation (NCC) is computed with validity masks (gaps do not
count), averaged over the signals that vary enough, searched within ``max_lag_s`` and refined
below one grid step by a parabola through the peak and its two neighbours.

Quality: ``peak`` is the NCC at the peak (1 = identical shapes); ``ambiguity`` is the highest NCC
outside the main lobe divided by the peak (near 1 = another lag fits almost as well, as with a
periodic trajectory and no takeoff in the log). An estimate with ``peak < min_peak`` or
``ambiguity > max_ambiguity`` is *not applied* and the report says why and by how much.

A source without a vehicle position but with a force stream (a rig's log) is aligned by the
same method on its force magnitude against the external-force estimate of
:func:`~ductam_logs.metrics.contact.estimate_external_force` (flight-log clock). A sensor's own
lag (a load cell's filter) is absorbed into that offset, so its contacts line up with the
flight log.

Estimator lag (:func:`estimator_lag`): the position-based offset of the motion capture is
found against the flight log's *estimated* position, so a lag of that estimate (an
uncompensated Vicon latency in the EKF) is absorbed into the offset: the mocap is shifted onto
the lagging estimate and the tracking error, measured on the shifted mocap against the
reference, comes out smaller than the truth. The check times the aligned mocap a second way,
against a signal of the flight log with no estimator in it: the IMU's specific force, rotated
to the world by the logged attitude, gives the horizontal acceleration magnitude |a_xy|; the
mocap's second derivative gives the same. Their lag (searched within +-0.25 s around the
applied offset) is what the position offset absorbed: ``lag_s`` > 0 means the flight log's
position lags its own IMU by that much. It is flagged above ``max_estimator_lag_s``.

Spatial alignment (optional, default none: PX4's EKF fuses the Vicon pose, so both share the
Vicon frame): ``translation_yaw`` (4 DOF) or ``se3`` (Umeyama, no scale) of the other source's
poses onto the reference positions at matched times.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.base import NotApplicable, SourceRole, source_role
from ductam_logs.metrics.dsp import (
    FftCorrelator,
    butter2_lowpass_sos,
    correlation_lags_full,
    sosfiltfilt,
)
from ductam_logs.metrics.resample import interp_columns, uniform_grid
from ductam_logs.model.frames import euler_zyx_from_quat, matrix_from_quat, quat_from_matrix
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial

__all__ = [
    "AlignedTrial",
    "AlignmentReport",
    "AlignmentSettings",
    "EstimatorLag",
    "OffsetEstimate",
    "SourceAlignment",
    "SpatialMethod",
    "SpatialTransform",
    "align_trial",
    "estimate_offset",
    "estimate_series_offset",
    "estimate_spatial",
    "estimator_lag",
]

FloatArray = npt.NDArray[np.float64]


class SpatialMethod(StrEnum):
    """Spatial alignment of another source's frame onto the reference's."""

    NONE = "none"
    TRANSLATION_YAW = "translation_yaw"
    SE3 = "se3"


@dataclass(frozen=True)
class AlignmentSettings:
    """How offsets are estimated (times in s).

    Attributes:
        dt_s: grid step of the correlation (the parabola refines below it).
        max_lag_s: largest offset searched, either way.
        cutoff_hz: low-pass cutoff applied to both signals before correlating.
        min_overlap_s: least overlap of the two signals at a candidate lag.
        min_overlap_fraction: least overlap as a fraction of the shorter signal (both
            sources recorded the same run: a lag overlapping a small part of it is implausible).
        min_peak: least NCC peak for the estimate to be applied.
        max_ambiguity: largest secondary/primary peak ratio for it to be applied.
        max_gap_s: samples further apart are a gap (masked, not interpolated).
        spatial: optional spatial alignment applied after the time offset.
        reference_source: source id to align onto (default: the flight log).
        max_estimator_lag_s: an estimator lag (:func:`estimator_lag`) beyond this is flagged,
            s: 20 ms, four times the method's scatter on clean simulated flights (a few ms)
            and a 1.8 cm along-track error at the figure-8's 0.9 m/s.
    """

    dt_s: float = 0.005
    max_lag_s: float = 20.0
    cutoff_hz: float = 2.0
    min_overlap_s: float = 5.0
    min_overlap_fraction: float = 0.6
    min_peak: float = 0.7
    max_ambiguity: float = 0.98
    max_gap_s: float = 0.2
    spatial: SpatialMethod = SpatialMethod.NONE
    reference_source: str | None = None
    max_estimator_lag_s: float = 0.02

    def __post_init__(self) -> None:
        if not (self.dt_s > 0 and self.max_lag_s > 0 and self.cutoff_hz > 0):
            raise MetricsError("alignment", "dt_s, max_lag_s and cutoff_hz must be > 0")
        if self.cutoff_hz >= 0.5 / self.dt_s:
            raise MetricsError("alignment", f"cutoff {self.cutoff_hz} Hz >= Nyquist of dt_s")


@dataclass(frozen=True)
class OffsetEstimate:
    """``offset_s`` is added to the other source's times to put it on the reference clock."""

    offset_s: float
    peak: float
    ambiguity: float
    signals: tuple[str, ...]
    overlap_s: float


@dataclass(frozen=True)
class SpatialTransform:
    """``p_ref = rotation @ p_other + translation_m``; ``rms_residual_m`` after the fit."""

    method: SpatialMethod
    rotation: tuple[tuple[float, ...], ...]
    translation_m: tuple[float, float, float]
    rms_residual_m: float

    @property
    def matrix(self) -> FloatArray:
        return np.array(self.rotation, dtype=np.float64)

    @property
    def yaw_deg(self) -> float:
        r = self.matrix
        return float(np.degrees(np.arctan2(r[1, 0], r[0, 0])))


@dataclass(frozen=True)
class SourceAlignment:
    """What was found and done for one source (``offset_s`` None when it could not be estimated).

    ``applied`` says whether the offset was added to the source's times; ``reason`` says why not
    (or is None).
    """

    source: str
    role: str
    offset_s: float | None
    peak: float | None
    ambiguity: float | None
    signals: tuple[str, ...]
    applied: bool
    reason: str | None = None
    spatial: SpatialTransform | None = None

    def describe(self) -> str:
        if self.offset_s is None:
            return f"{self.source}: not aligned ({self.reason})"
        state = "applied" if self.applied else f"NOT applied ({self.reason})"
        return (f"{self.source}: offset {self.offset_s:+.4f} s, peak {self.peak:.3f}, "
                f"ambiguity {self.ambiguity:.3f} [{'+'.join(self.signals)}], {state}")


@dataclass(frozen=True)
class EstimatorLag:
    """How much the flight log's position lags its IMU, timed on the aligned mocap.

    Attributes:
        source: the mocap source timed.
        lag_s: lag of the position offset's timing behind the IMU's, s (> 0: the estimate
            lags and the alignment absorbed it).
        peak: normalized cross-correlation of the two |a_xy| signals at the lag.
        flagged: |lag_s| > the settings' ``max_estimator_lag_s``.
        threshold_s: that limit, s.
    """

    source: str
    lag_s: float
    peak: float
    flagged: bool
    threshold_s: float

    def describe(self) -> str:
        state = "FLAGGED: the clock alignment absorbed an estimator lag; tracking errors " \
                "are understated" if self.flagged else "ok"
        return (f"estimator lag {self.lag_s * 1e3:+.1f} ms ({self.source} |a_xy| vs IMU, "
                f"NCC {self.peak:.3f}; limit {self.threshold_s * 1e3:.0f} ms): {state}")


@dataclass(frozen=True)
class AlignmentReport:
    """Alignment of every source onto ``reference_source`` (None: nothing to align onto).

    ``estimator_lag``: the lag check (:func:`estimator_lag`), or the reason it could not run.
    """

    reference_source: str | None
    sources: tuple[SourceAlignment, ...]
    reason: str | None = None
    estimator_lag: EstimatorLag | NotApplicable | None = None

    @property
    def ok(self) -> bool:
        """True when every source that could be correlated was aligned."""
        return all(s.applied or s.offset_s is None for s in self.sources)

    def for_source(self, source_id: str) -> SourceAlignment | None:
        return next((s for s in self.sources if s.source == source_id), None)


@dataclass(frozen=True, eq=False)
class AlignedTrial:
    trial: Trial
    report: AlignmentReport


# --------------------------------------------------------------------------- signals
@dataclass(frozen=True, eq=False)
class _GridSignal:
    t0: float
    values: FloatArray
    mask: npt.NDArray[np.bool_]


def _lowpass(x: FloatArray, mask: npt.NDArray[np.bool_], dt: float, cutoff: float) -> FloatArray:
    """Zero-phase Butterworth low pass; gaps are bridged linearly first, then masked again."""
    if mask.sum() < 2:
        return x
    idx = np.arange(x.size)
    filled = np.interp(idx, idx[mask], x[mask])
    sos = butter2_lowpass_sos(cutoff, 1.0 / dt)
    if filled.size <= 15:
        return filled
    return sosfiltfilt(sos, filled)


def _signals(
    frame: pd.DataFrame, settings: AlignmentSettings
) -> dict[str, _GridSignal] | NotApplicable:
    t = frame["t"].to_numpy(dtype=np.float64)
    ok = np.isfinite(t) & np.all(np.isfinite(frame[["x", "y", "z"]].to_numpy(np.float64)), axis=1)
    if ok.sum() < 10:
        return NotApplicable(f"only {int(ok.sum())} finite positions")
    tt = t[ok]
    grid = uniform_grid(float(tt[0]), float(tt[-1]), settings.dt_s)
    p = interp_columns(frame.loc[ok], grid, ["x", "y", "z"], max_gap_s=settings.max_gap_s)
    mask = np.all(np.isfinite(p), axis=1)
    dt = settings.dt_s
    pf = np.stack([_lowpass(p[:, i], mask, dt, settings.cutoff_hz) for i in range(3)], axis=1)
    z = pf[:, 2].copy()                   # the height: the filtered z (filtered once)
    vel = np.gradient(pf, dt, axis=0)
    speed = np.linalg.norm(vel, axis=1)
    # the filter's edge transients (at the ends and around gaps) distort the shape: drop
    # one settling time, 1 / cutoff, on each side of every invalid stretch
    settle = _erode(mask, round(1.0 / (settings.cutoff_hz * dt)))
    return {
        "height": _GridSignal(float(grid[0]), z, settle),
        "speed": _GridSignal(float(grid[0]), speed, settle),
    }


def _erode(mask: npt.NDArray[np.bool_], n: int) -> npt.NDArray[np.bool_]:
    """``mask`` with ``n`` samples removed next to each False stretch and at both ends."""
    if n <= 0 or mask.size == 0:
        return mask
    padded = np.concatenate([np.zeros(n, bool), mask, np.zeros(n, bool)]).astype(np.int64)
    csum = np.concatenate([[0], np.cumsum(1 - padded)])
    bad_in_window = csum[2 * n + 1:] - csum[: -2 * n - 1]
    return np.asarray(bad_in_window == 0)


#: Least standard deviation over an overlap for the NCC to be defined (height m, speed m/s).
_MIN_STD = {"height": 0.005, "speed": 0.01}


@dataclass(frozen=True, eq=False)
class _MaskSpectra:
    """What the NCC of two signals needs from their masks alone (shared by the height and
    speed curves, which have the same masks): the correlator, the masks' spectra and the
    overlap count at every lag."""
    mask_a: npt.NDArray[np.bool_]
    mask_b: npt.NDArray[np.bool_]
    corr: FftCorrelator
    spec_a: npt.NDArray[np.complex128]
    spec_b: npt.NDArray[np.complex128]
    overlap: FloatArray

    @staticmethod
    def of(a: _GridSignal, b: _GridSignal) -> _MaskSpectra:
        corr = FftCorrelator(a.values.size, b.values.size)
        spec_a = corr.spectrum_a(a.mask.astype(np.float64))
        spec_b = corr.spectrum_b(b.mask.astype(np.float64))
        return _MaskSpectra(a.mask, b.mask, corr, spec_a, spec_b,
                            np.rint(corr.correlate(spec_a, spec_b)))

    def fits(self, a: _GridSignal, b: _GridSignal) -> bool:
        return self.mask_a is a.mask and self.mask_b is b.mask


def _masked_ncc(
    a: _GridSignal, b: _GridSignal, min_std: float, masks: _MaskSpectra
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """NCC of a (reference) and b (other) for every lag k (a[i] ~ b[i - k]); also overlap counts.

    ``masks``: :meth:`_MaskSpectra.of` ``(a, b)`` (or of signals with the same masks). Every
    correlation is scipy's ``correlate(x, y, "full", method="fft")``; each array's spectrum is
    computed once."""
    if not masks.fits(a, b):
        raise ValueError("the mask spectra are not those of these signals")
    corr = masks.corr
    va = np.where(a.mask, a.values, 0.0)
    vb = np.where(b.mask, b.values, 0.0)
    # centre for numerical stability (NCC is invariant to it)
    va = np.where(a.mask, va - va[a.mask].mean(), 0.0)
    vb = np.where(b.mask, vb - vb[b.mask].mean(), 0.0)
    spec_va, spec_vb = corr.spectrum_a(va), corr.spectrum_b(vb)
    n = masks.overlap
    sa, sb = corr.correlate(spec_va, masks.spec_b), corr.correlate(masks.spec_a, spec_vb)
    saa = corr.correlate(corr.spectrum_a(va * va), masks.spec_b)
    sbb = corr.correlate(masks.spec_a, corr.spectrum_b(vb * vb))
    sab = corr.correlate(spec_va, spec_vb)
    with np.errstate(invalid="ignore", divide="ignore"):
        num = sab - sa * sb / n
        var_a = np.maximum(saa - sa * sa / n, 0.0) / n
        var_b = np.maximum(sbb - sb * sb / n, 0.0) / n
        ncc = num / (n * np.sqrt(var_a * var_b))
    # where either side hardly varies over the overlap the NCC is noise: leave it undefined
    floor = min_std**2
    ncc[(var_a < floor) | (var_b < floor) | (n < 2)] = np.nan
    ncc = np.clip(ncc, -1.0, 1.0)
    lags = correlation_lags_full(a.values.size, b.values.size).astype(np.float64)
    return lags, np.where(np.isfinite(ncc), ncc, np.nan), n


def _varies(sig: _GridSignal, name: str) -> bool:
    if sig.mask.sum() < 10:
        return False
    spread = float(np.std(sig.values[sig.mask]))
    return spread > (0.01 if name == "height" else 0.02)


def estimate_offset(
    reference: pd.DataFrame,
    other: pd.DataFrame,
    settings: AlignmentSettings | None = None,
) -> OffsetEstimate | NotApplicable:
    """Clock offset of ``other`` relative to ``reference`` (two position frames of one body).

    Returns the offset to add to ``other``'s times, with its quality, or the reason none exists.
    """
    cfg = settings or AlignmentSettings()
    sa, sb = _signals(reference, cfg), _signals(other, cfg)
    if isinstance(sa, NotApplicable):
        return NotApplicable(f"reference: {sa.reason}")
    if isinstance(sb, NotApplicable):
        return NotApplicable(f"other source: {sb.reason}")
    used = tuple(k for k in ("height", "speed") if _varies(sa[k], k) and _varies(sb[k], k))
    if not used:
        return NotApplicable("neither height nor speed varies (std <= 1 cm, 2 cm/s): nothing "
                             "to correlate")
    curves = []
    lags = overlap = np.zeros(0)
    masks: _MaskSpectra | None = None
    for name in used:
        if masks is None or not masks.fits(sa[name], sb[name]):
            masks = _MaskSpectra.of(sa[name], sb[name])
        lags, ncc, overlap = _masked_ncc(sa[name], sb[name], _MIN_STD[name], masks)
        curves.append(ncc)
    shorter = min(_valid_span(sa["height"], cfg), _valid_span(sb["height"], cfg))
    return _peak(lags, np.stack(curves), overlap, sa["height"].t0 - sb["height"].t0, cfg, used,
                 shorter)


def _valid_span(sig: _GridSignal, cfg: AlignmentSettings) -> float:
    return float(np.count_nonzero(sig.mask)) * cfg.dt_s


def _peak(lags: FloatArray, stacked: FloatArray, overlap: FloatArray, base: float,
          cfg: AlignmentSettings, used: tuple[str, ...],
          shorter_s: float) -> OffsetEstimate | NotApplicable:
    """The best lag of the mean NCC curve, refined by a parabola, with its quality."""
    # mean over the signals; one undefined at a lag (height where the overlap holds only level
    # flight) counts 0 there: a lag the distinctive feature cannot confirm scores lower
    defined = np.isfinite(stacked)
    score = np.where(defined.any(axis=0), np.where(defined, stacked, 0.0).mean(axis=0), np.nan)
    dt = cfg.dt_s
    delta = base + lags * dt
    need = max(cfg.min_overlap_s, cfg.min_overlap_fraction * shorter_s)
    allowed = (np.abs(delta) <= cfg.max_lag_s) & (overlap * dt >= need)
    allowed &= np.isfinite(score)
    if not allowed.any():
        return NotApplicable(f"no lag within +-{cfg.max_lag_s} s overlaps >= {need:.1f} s")
    s = np.where(allowed, score, -np.inf)
    k = int(np.argmax(s))
    peak = float(s[k])
    frac = 0.0
    if 0 < k < s.size - 1:
        # refine on the signals defined at the peak and both neighbours (no 0 substitutes)
        both = np.all(defined[:, k - 1:k + 2], axis=1)
        if both.any():
            y0, y1, y2 = (stacked[both, k - 1:k + 2]).mean(axis=0)
            denom = y0 - 2.0 * y1 + y2
            if denom < 0:
                frac = float(np.clip(0.5 * (y0 - y2) / denom, -0.5, 0.5))
    # main lobe: walk down from the peak while the score decreases
    lo = k
    while lo > 0 and np.isfinite(s[lo - 1]) and s[lo - 1] <= s[lo]:
        lo -= 1
    hi = k
    while hi < s.size - 1 and np.isfinite(s[hi + 1]) and s[hi + 1] <= s[hi]:
        hi += 1
    outside = np.concatenate([s[:lo], s[hi + 1:]])
    outside = outside[np.isfinite(outside)]
    second = float(outside.max()) if outside.size else 0.0
    ambiguity = max(second, 0.0) / peak if peak > 0 else 1.0
    return OffsetEstimate(
        offset_s=float(base + (lags[k] + frac) * dt), peak=peak, ambiguity=float(ambiguity),
        signals=used, overlap_s=float(overlap[k] * dt))


def _series(t: FloatArray, x: FloatArray, cfg: AlignmentSettings) -> _GridSignal | None:
    ok = np.isfinite(t) & np.isfinite(x)
    if ok.sum() < 10:
        return None
    tt, xx = t[ok], x[ok]
    grid = uniform_grid(float(tt[0]), float(tt[-1]), cfg.dt_s)
    frame = pd.DataFrame({"t": tt, "v": xx})
    v = interp_columns(frame, grid, ["v"], max_gap_s=cfg.max_gap_s)[:, 0]
    mask = np.isfinite(v)
    v = _lowpass(v, mask, cfg.dt_s, cfg.cutoff_hz)
    return _GridSignal(float(grid[0]), v, _erode(mask, round(1.0 / (cfg.cutoff_hz * cfg.dt_s))))


def estimate_series_offset(
    t_ref: npt.ArrayLike, x_ref: npt.ArrayLike, t_other: npt.ArrayLike, x_other: npt.ArrayLike,
    settings: AlignmentSettings | None = None, min_std: float = 0.1, name: str = "signal",
) -> OffsetEstimate | NotApplicable:
    """Clock offset of one scalar series against another (e.g. a rig's |F| against the
    external-force estimate's), same method as :func:`estimate_offset`."""
    cfg = settings or AlignmentSettings()
    a = _series(np.asarray(t_ref, np.float64), np.asarray(x_ref, np.float64), cfg)
    b = _series(np.asarray(t_other, np.float64), np.asarray(x_other, np.float64), cfg)
    if a is None or b is None:
        return NotApplicable(f"fewer than 10 finite samples of the {name}")
    if np.std(a.values[a.mask]) < min_std or np.std(b.values[b.mask]) < min_std:
        return NotApplicable(f"the {name} hardly varies (std < {min_std:g}): nothing to "
                             "correlate")
    lags, ncc, overlap = _masked_ncc(a, b, min_std, _MaskSpectra.of(a, b))
    shorter = min(_valid_span(a, cfg), _valid_span(b, cfg))
    return _peak(lags, np.stack([ncc]), overlap, a.t0 - b.t0, cfg, (name,), shorter)


# --------------------------------------------------------------------------- spatial
def estimate_spatial(
    p_other: npt.ArrayLike, p_ref: npt.ArrayLike, method: SpatialMethod | str
) -> SpatialTransform | NotApplicable:
    """Rigid transform taking ``p_other`` (N, 3) onto ``p_ref`` (N, 3), least squares.

    ``se3``: Umeyama (1991) without scale; ``translation_yaw``: rotation about z only.
    """
    m = SpatialMethod(method)
    a = np.asarray(p_other, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(p_ref, dtype=np.float64).reshape(-1, 3)
    ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    a, b = a[ok], b[ok]
    if a.shape[0] < 3:
        return NotApplicable(f"only {a.shape[0]} matched positions for spatial alignment")
    if m is SpatialMethod.NONE:
        rot = np.eye(3)
    else:
        ca, cb = a.mean(axis=0), b.mean(axis=0)
        if m is SpatialMethod.SE3:
            cov = (b - cb).T @ (a - ca) / a.shape[0]
            u, _, vt = np.linalg.svd(cov)
            d = np.eye(3)
            if np.linalg.det(u) * np.linalg.det(vt) < 0:
                d[2, 2] = -1.0
            rot = u @ d @ vt
        else:
            xa, xb = a[:, :2] - ca[:2], b[:, :2] - cb[:2]
            s_cos = float(np.sum(xa[:, 0] * xb[:, 0] + xa[:, 1] * xb[:, 1]))
            s_sin = float(np.sum(xa[:, 0] * xb[:, 1] - xa[:, 1] * xb[:, 0]))
            yaw = np.arctan2(s_sin, s_cos)
            c, s = np.cos(yaw), np.sin(yaw)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    trans = b.mean(axis=0) - rot @ a.mean(axis=0)
    resid = b - (a @ rot.T + trans)
    rms = float(np.sqrt(np.mean(np.sum(resid**2, axis=1))))
    return SpatialTransform(
        method=m, rotation=tuple(tuple(float(v) for v in row) for row in rot),
        translation_m=(float(trans[0]), float(trans[1]), float(trans[2])), rms_residual_m=rms)


def _transform_stream(stream: Stream, tf: SpatialTransform) -> Stream:
    rot = tf.matrix
    data = stream.data.copy()
    if stream.kind in (StreamKind.POSITION, StreamKind.MARKERS):
        xyz = data[["x", "y", "z"]].to_numpy(np.float64) @ rot.T + np.array(tf.translation_m)
        data[["x", "y", "z"]] = xyz
        if stream.kind is StreamKind.POSITION:
            data[["vx", "vy", "vz"]] = data[["vx", "vy", "vz"]].to_numpy(np.float64) @ rot.T
    elif stream.kind is StreamKind.ATTITUDE:
        q = data[["qw", "qx", "qy", "qz"]].to_numpy(np.float64)
        ok = np.all(np.isfinite(q), axis=1)
        if ok.any():
            q_new = quat_from_matrix(rot @ matrix_from_quat(q[ok]))
            qa = q.copy()
            qa[ok] = q_new
            data[["qw", "qx", "qy", "qz"]] = qa
            data[["roll", "pitch", "yaw"]] = euler_zyx_from_quat(qa)
    else:
        return stream
    return replace(stream, data=data)


# --------------------------------------------------------------------------- trial
def _reference_source(trial: Trial, cfg: AlignmentSettings) -> str | None:
    body = trial.meta.vehicle_body
    with_pos = [s.source for s in trial.find(StreamKind.POSITION, body) if s.samples > 0]
    if cfg.reference_source is not None:
        trial.source(cfg.reference_source)
        return cfg.reference_source
    for src in with_pos:
        if source_role(trial, src) == SourceRole.FLIGHT_LOG.value:
            return src
    return with_pos[0] if with_pos else None


def align_trial(trial: Trial, settings: AlignmentSettings | None = None) -> AlignedTrial:
    """Estimate and apply the clock offset (and optional spatial transform) of every source.

    Sources without a vehicle position stream (a force rig, say) are listed as not aligned with
    the reason. Never raises on bad data; see :class:`AlignmentReport`.
    """
    cfg = settings or AlignmentSettings()
    body = trial.meta.vehicle_body
    ref_id = _reference_source(trial, cfg)
    if ref_id is None:
        return AlignedTrial(trial, AlignmentReport(None, (), "no vehicle position stream"))
    ref_stream = next(s for s in trial.find(StreamKind.POSITION, body, ref_id) if s.samples)
    results: list[SourceAlignment] = []
    deferred: list[tuple[str, str, Stream]] = []
    out = trial
    for info in trial.sources:
        if info.id == ref_id:
            continue
        role = source_role(trial, info.id)
        mine = [s for s in trial.find(StreamKind.POSITION, body, info.id) if s.samples]
        if not mine:
            forces = [s for s in trial.find(StreamKind.FORCE, None, info.id) if s.samples]
            if forces:
                deferred.append((info.id, role, forces[0]))
            else:
                results.append(SourceAlignment(info.id, role, None, None, None, (), False,
                                               "no vehicle position or force stream to "
                                               "correlate"))
            continue
        est = estimate_offset(ref_stream.data, mine[0].data, cfg)
        if isinstance(est, NotApplicable):
            # (a source with a pose is not aligned on a force it also logs: a load cell's lag
            # would shift every other stream of it)
            results.append(SourceAlignment(info.id, role, None, None, None, (), False, est.reason))
            continue
        why: list[str] = []
        if est.peak < cfg.min_peak:
            why.append(f"peak correlation {est.peak:.3f} < {cfg.min_peak}")
        if est.ambiguity > cfg.max_ambiguity:
            why.append(f"ambiguity {est.ambiguity:.3f} > {cfg.max_ambiguity}")
        applied = not why
        spatial: SpatialTransform | None = None
        if applied:
            out = out.with_source_offset(info.id, est.offset_s)
            if cfg.spatial is not SpatialMethod.NONE:
                moved = next(s for s in out.find(StreamKind.POSITION, body, info.id) if s.samples)
                t_o = moved.data["t"].to_numpy(np.float64)
                p_ref = interp_columns(ref_stream.data, t_o, ["x", "y", "z"], cfg.max_gap_s)
                tf = estimate_spatial(moved.data[["x", "y", "z"]].to_numpy(np.float64), p_ref,
                                      cfg.spatial)
                if isinstance(tf, NotApplicable):
                    why.append(f"spatial alignment: {tf.reason}")
                else:
                    spatial = tf
                    out = out.with_streams(tuple(
                        _transform_stream(s, tf) if s.source == info.id else s
                        for s in out.streams))
        results.append(SourceAlignment(
            info.id, role, est.offset_s, est.peak, est.ambiguity, est.signals, applied,
            "; ".join(why) or None, spatial))
    # force sensors (a rig's log): correlate |F| with the external-force estimate, which is on
    # the flight log's clock (RPMs, attitude, IMU)
    for src, role, force in deferred:
        state = _align_force(out, force, cfg)
        if state.applied and state.offset_s is not None:
            out = out.with_source_offset(src, state.offset_s)
        results.append(replace(state, source=src, role=role))
    order = {info.id: i for i, info in enumerate(trial.sources)}
    results.sort(key=lambda r: order.get(r.source, 0))
    report = AlignmentReport(ref_id, tuple(results))
    return AlignedTrial(out, replace(report, estimator_lag=estimator_lag(out, report, cfg)))


# --------------------------------------------------------------------------- estimator lag
_LAG_SEARCH_S = 0.25
_MIN_ACCEL_STD = 0.15  # m/s^2: less horizontal acceleration variation times nothing
#: Least NCC of the two |a_xy| signals for a lag to be reported: below it (hover, contact
#: pushes with little motion) the two signals share too little shape to time. 0.9: clean
#: simulated figure-8 flights read 0.94 (lag -1 to -2 ms), while the duct-mode cart and door
#: pushes read 0.81-0.84 with spurious lags of -46 to -50 ms (flagged, on logs without any).
_MIN_LAG_NCC = 0.9


def _grid_series(t: FloatArray, x: FloatArray, grid: FloatArray, cfg: AlignmentSettings
                 ) -> FloatArray:
    frame = pd.DataFrame({"t": t, "v": x})
    v = interp_columns(frame, grid, ["v"], max_gap_s=cfg.max_gap_s)[:, 0]
    mask = np.isfinite(v)
    out = _lowpass(v, mask, cfg.dt_s, cfg.cutoff_hz)
    out = np.where(_erode(mask, round(1.0 / (cfg.cutoff_hz * cfg.dt_s))), out, np.nan)
    return np.asarray(out, dtype=np.float64)


def _imu_horizontal_accel(trial: Trial, ref_id: str, grid: FloatArray,
                          cfg: AlignmentSettings) -> FloatArray | NotApplicable:
    body = trial.meta.vehicle_body
    acc = [s for s in trial.find(StreamKind.ACCELERATION, None, ref_id) if s.samples]
    att = [s for s in trial.find(StreamKind.ATTITUDE, body, ref_id) if s.samples]
    if not acc or not att:
        return NotApplicable("the flight log has no IMU acceleration or no attitude")
    a = acc[0].data
    t = a["t"].to_numpy(np.float64)
    q = interp_columns(att[0].data, t, ["qw", "qx", "qy", "qz"], max_gap_s=cfg.max_gap_s)
    ok = np.all(np.isfinite(q), axis=1)
    if ok.sum() < 10:
        return NotApplicable("fewer than 10 IMU samples with an attitude")
    f_b = a[["ax", "ay", "az"]].to_numpy(np.float64)[ok]
    f_w = np.einsum("nij,nj->ni", matrix_from_quat(q[ok]), f_b)
    return _grid_series(t[ok], np.hypot(f_w[:, 0], f_w[:, 1]), grid, cfg)


def _mocap_horizontal_accel(frame: pd.DataFrame, grid: FloatArray,
                            cfg: AlignmentSettings) -> FloatArray:
    p = interp_columns(frame, grid, ["x", "y"], max_gap_s=cfg.max_gap_s)
    mask = np.all(np.isfinite(p), axis=1)
    pf = np.stack([_lowpass(p[:, i], mask, cfg.dt_s, cfg.cutoff_hz) for i in range(2)], axis=1)
    acc = np.gradient(np.gradient(pf, cfg.dt_s, axis=0), cfg.dt_s, axis=0)
    out = np.hypot(acc[:, 0], acc[:, 1])
    return np.where(_erode(mask, round(2.0 / (cfg.cutoff_hz * cfg.dt_s))), out, np.nan)


def estimator_lag(trial: Trial, report: AlignmentReport,
                  settings: AlignmentSettings | None = None) -> EstimatorLag | NotApplicable:
    """The lag check of the module doc on an aligned ``trial`` (its mocap already shifted).

    Returns the reason when there is no applied mocap alignment, no IMU and attitude in the
    flight log, or too little horizontal acceleration to time.
    """
    cfg = settings or AlignmentSettings()
    if report.reference_source is None:
        return NotApplicable("no reference source")
    mocap = next((s for s in report.sources if s.role == SourceRole.MOCAP.value and s.applied),
                 None)
    if mocap is None:
        return NotApplicable("no motion capture aligned by position")
    body = trial.meta.vehicle_body
    pos = [s for s in trial.find(StreamKind.POSITION, body, mocap.source) if s.samples]
    if not pos:
        return NotApplicable(f"{mocap.source} has no vehicle position")
    frame = pos[0].data
    t = frame["t"].to_numpy(np.float64)
    grid = uniform_grid(float(t[0]), float(t[-1]), cfg.dt_s)
    imu = _imu_horizontal_accel(trial, report.reference_source, grid, cfg)
    if isinstance(imu, NotApplicable):
        return imu
    moc = _mocap_horizontal_accel(frame, grid, cfg)
    both = np.isfinite(imu) & np.isfinite(moc)
    if both.sum() * cfg.dt_s < cfg.min_overlap_s:
        return NotApplicable("the IMU and the mocap overlap too briefly")
    if np.std(imu[both]) < _MIN_ACCEL_STD or np.std(moc[both]) < _MIN_ACCEL_STD:
        return NotApplicable(f"horizontal acceleration hardly varies (std < "
                             f"{_MIN_ACCEL_STD} m/s^2): nothing to time the estimate by")
    n = round(_LAG_SEARCH_S / cfg.dt_s)
    shifts = np.arange(-n, n + 1)
    score = np.full(shifts.size, -np.inf)
    size = imu.size
    fin_imu, fin_moc = np.isfinite(imu), np.isfinite(moc)
    for i, k in enumerate(shifts.tolist()):  # moc(t + k dt) against imu(t)
        lo_a, hi_a = max(0, -k), size - max(0, k)
        lo_b, hi_b = max(0, k), size - max(0, -k)
        ok = fin_imu[lo_a:hi_a] & fin_moc[lo_b:hi_b]
        if ok.sum() < 10:
            continue
        a, b = imu[lo_a:hi_a][ok], moc[lo_b:hi_b][ok]
        x, y = a - a.mean(), b - b.mean()
        denom = float(np.sqrt(np.sum(x * x) * np.sum(y * y)))
        if denom > 0:
            score[i] = float(np.sum(x * y) / denom)
    j = int(np.argmax(score))
    if not np.isfinite(score[j]):
        return NotApplicable("no overlap at any lag")
    frac = 0.0
    if 0 < j < score.size - 1 and np.all(np.isfinite(score[j - 1:j + 2])):
        y0, y1, y2 = score[j - 1:j + 2]
        denom = y0 - 2.0 * y1 + y2
        if denom < 0:
            frac = float(np.clip(0.5 * (y0 - y2) / denom, -0.5, 0.5))
    if score[j] < _MIN_LAG_NCC:
        return NotApplicable(f"the IMU's and the mocap's horizontal accelerations correlate "
                             f"too weakly to time (NCC {score[j]:.2f} < {_MIN_LAG_NCC})")
    lag = float((shifts[j] + frac) * cfg.dt_s)
    return EstimatorLag(mocap.source, lag, float(score[j]), abs(lag) > cfg.max_estimator_lag_s,
                        cfg.max_estimator_lag_s)


def _align_force(trial: Trial, force: Stream, cfg: AlignmentSettings) -> SourceAlignment:
    from ductam_logs.metrics.contact import ForceAxis, estimate_external_force

    est = estimate_external_force(trial, axis=ForceAxis.HORIZONTAL)
    if isinstance(est, NotApplicable):
        return SourceAlignment(force.source, "", None, None, None, (), False,
                               f"force stream: no external-force estimate to correlate with "
                               f"({est.reason})")
    f = force.data[["fx", "fy", "fz"]].to_numpy(np.float64)
    mag = np.linalg.norm(np.nan_to_num(f, nan=0.0), axis=1)
    mag[~np.isfinite(f).any(axis=1)] = np.nan
    got = estimate_series_offset(est.data["t"].to_numpy(np.float64),
                                 est.data["magnitude"].to_numpy(np.float64),
                                 force.data["t"].to_numpy(np.float64), mag, cfg,
                                 min_std=0.1, name="|force| (N)")
    if isinstance(got, NotApplicable):
        return SourceAlignment(force.source, "", None, None, None, (), False, got.reason)
    why = []
    if got.peak < cfg.min_peak:
        why.append(f"peak correlation {got.peak:.3f} < {cfg.min_peak}")
    if got.ambiguity > cfg.max_ambiguity:
        why.append(f"ambiguity {got.ambiguity:.3f} > {cfg.max_ambiguity}")
    return SourceAlignment(force.source, "", got.offset_s, got.peak, got.ambiguity,
                           ("|F| vs F_ext estimate",), not why, "; ".join(why) or None)
