"""Gait-event detection from force plates and markers (offline, zero-phase). ROS-free.

- Force plates: contact while the vertical force exceeds ``contact_on_n`` (20 N), until it
  falls below ``contact_off_n`` (hysteresis); heel strike at the rise, toe-off at the fall,
  both interpolated between samples. Each contact is given to the foot whose heel-toe
  midpoint is nearest the centre of pressure (or to ``plate_sides``).
- Markers, Zeni et al. (2008): heel strike at the maxima of the heel's forward position
  relative to the pelvis, toe-off at the minima of the toe's; positions low-passed first
  (4th-order Butterworth, ``marker_cutoff_hz``, zero phase), extrema refined to sub-frame
  time by a parabola through the three samples around them.
- Markers, event times: Zeni's extrema only locate each stance; heel strike, heel-off and
  toe-off come from the heel and toe heights over their contact level (foot-velocity
  family): the part of the approach or the lift between ``heel_rise_low_m`` and
  ``heel_rise_high_m`` is fitted by a quadratic and extrapolated to zero height (sub-frame,
  not delayed by the thresholds).

Times are in the recording's clock [s]. Events carry the source and a confidence in [0, 1].
"""
from __future__ import annotations

import warnings as pywarnings
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.signal import butter, filtfilt, find_peaks, lfilter

from ..gait_event import GaitEvent, sort_events
from ..io.lab_data import MarkerData, PlateData
from ..io.marker_sets import MarkerSetError, recognise
from .stance_phases import foot_flat, heel_rise

SIDE_PREFIX = {'left': 'L.', 'right': 'R.'}


@dataclass
class DetectionConfig:
    contact_on_n: float = 20.0
    contact_off_n: float = 15.0
    min_contact_s: float = 0.08
    min_flight_s: float = 0.05               # shorter unloaded gaps are one contact
    marker_cutoff_hz: float = 6.0            # Zeni positions
    event_cutoff_hz: float = 30.0            # heights used for the event times
    force_cutoff_hz: float | None = None     # None: threshold the raw force
    min_stride_gap_s: float = 0.5            # between two heel strikes of one foot
    zeni_prominence_m: float = 0.05
    # touch-down / lift levels over the contact height [m] and the impact speed [m/s];
    # None = learnt per trial (see learn_thresholds): from the marker noise in its own
    # stances and its own swing speed, not from one lab's markers
    heel_rise_low_m: float | None = None
    heel_rise_high_m: float | None = None
    impact_speed_m_s: float | None = None    # faster into the last heel_rise_low_m: impact
    # marker names: None = recognised from the recording's marker set (io/marker_sets.py);
    # heel / toe after the side prefix ('Heel' for 'R.Heel') or 'RHEE,LHEE'; pelvis averaged
    heel: str | None = None
    toe: str | None = None
    mtp: str | None = None                   # metatarsal head (optional), as heel / toe
    pelvis: tuple[str, ...] | None = None
    plate_sides: dict = field(default_factory=dict)   # plate name -> 'left'/'right'

    @classmethod
    def for_threshold(cls, contact_on_n: float, **kw) -> 'DetectionConfig':
        """Contact above ``contact_on_n`` [N], off below 3/4 of it (the default 20/15 N)."""
        return cls(contact_on_n=contact_on_n, contact_off_n=0.75 * contact_on_n, **kw)


def lowpass(x: np.ndarray, fs: float, fc: float, causal: bool = False) -> np.ndarray:
    """4th-order Butterworth low-pass along axis 0; NaN gaps bridged linearly first."""
    x = np.asarray(x, float)
    if fc is None or fc >= 0.5 * fs:
        return x.copy()
    b, a = butter(4, fc / (0.5 * fs))
    y = x.copy()
    flat = y.reshape(len(y), -1)
    t = np.arange(len(y))
    for j in range(flat.shape[1]):
        col = flat[:, j]
        ok = np.isfinite(col)
        if ok.sum() < 2:
            continue
        col[~ok] = np.interp(t[~ok], t[ok], col[ok])
        if causal:
            flat[:, j] = lfilter(b, a, col - col[0]) + col[0]
        elif len(col) > 3 * max(len(a), len(b)):
            flat[:, j] = filtfilt(b, a, col)
    return y


def _crossings(t, x, level, rising: bool) -> np.ndarray:
    """Interpolated times where x crosses ``level`` upward (rising) or downward."""
    above = x > level
    idx = np.flatnonzero(above[1:] != above[:-1])
    idx = idx[above[idx + 1]] if rising else idx[~above[idx + 1]]
    x0, x1 = x[idx], x[idx + 1]
    frac = (level - x0) / (x1 - x0)
    return t[idx] + frac * (t[idx + 1] - t[idx])


def plate_contacts(plate: PlateData, cfg: DetectionConfig) -> list[tuple[float, float]]:
    """(t_on, t_off) of each contact on one plate (hysteresis thresholds); NaN for an end
    outside the recording (loaded at its start or end)."""
    fz = plate.force[:, 2]
    if cfg.force_cutoff_hz:
        fz = lowpass(fz, plate.rate_hz, cfg.force_cutoff_hz)
    ons = _crossings(plate.t, fz, cfg.contact_on_n, True)
    offs = _crossings(plate.t, fz, cfg.contact_off_n, False)
    out: list[list[float]] = []
    nxt = np.searchsorted(offs, ons, side='right')               # first fall after each rise
    for t_on, k in zip(ons, nxt):
        t_off = float(offs[k]) if k < len(offs) else float('nan')   # nan: loaded at the end
        if out and (t_on <= out[-1][1] or t_on - out[-1][1] < cfg.min_flight_s):
            out[-1][1] = t_off                                    # a dip, not a flight
            continue
        out.append([float(t_on), t_off])
    # a plate loaded from the start shows its first toe-off only
    if len(offs) and (not len(ons) or offs[0] < ons[0]):
        out.insert(0, [float('nan'), float(offs[0])])
    return [(a, b) for a, b in out
            if not (np.isfinite(a) and np.isfinite(b)) or b - a >= cfg.min_contact_s]


def _foot_mid(markers: MarkerData, side: str, cfg: DetectionConfig) -> np.ndarray | None:
    p = SIDE_PREFIX[side]
    try:
        return 0.5 * (markers.marker(p + cfg.heel) + markers.marker(p + cfg.toe))
    except ValueError:
        return None


_SIDE_FRACTIONS = np.linspace(0.1, 0.9, 9)        # instants of a contact compared


def _sides_of_contacts(plate, spans: np.ndarray, markers, cfg) -> list[tuple[str | None, float]]:
    """Foot on the plate in each contact ``spans`` (k, 2) [s]: (side, confidence).

    The centre of pressure and each foot's heel-toe midpoint (horizontal) are compared at
    nine instants across the contact (10 % ... 90 %); the foot with the smaller median
    distance is on the plate, confidence 1 - nearer / farther."""
    if plate.name in cfg.plate_sides:
        return [(cfg.plate_sides[plate.name], 1.0)] * len(spans)
    if markers is None or not len(spans) or len(markers.t) < 2:
        return [(None, 0.0)] * len(spans)
    at = spans[:, :1] + _SIDE_FRACTIONS * (spans[:, 1:] - spans[:, :1])       # (k, 9)
    ip = np.clip(np.searchsorted(plate.t, at), 0, len(plate.t) - 1)
    cop = plate.cop[ip, :2]                                                   # (k, 9, 2)
    im = np.clip(np.searchsorted(markers.t, at), 0, len(markers.t) - 1)
    inside = (at >= markers.t[0]) & (at <= markers.t[-1])
    d = {}
    for side in ('left', 'right'):
        mid = _foot_mid(markers, side, cfg)
        if mid is None:
            continue
        dist = np.linalg.norm(mid[im, :2] - cop, axis=2)
        dist[~inside] = np.nan
        with pywarnings.catch_warnings():
            pywarnings.simplefilter('ignore', RuntimeWarning)   # all-NaN rows: no markers
            d[side] = np.nanmedian(dist, axis=1)
    out = []
    for k in range(len(spans)):
        dk = {s: float(v[k]) for s, v in d.items() if np.isfinite(v[k])}
        if not dk:
            out.append((None, 0.0))
            continue
        best = min(dk, key=dk.get)
        other = max(dk.values()) if len(dk) > 1 else 2 * dk[best] + 0.1
        out.append((best, float(np.clip(1.0 - dk[best] / max(other, 1e-9), 0.0, 1.0))))
    return out


def plate_events(plate: PlateData, markers: MarkerData | None, cfg: DetectionConfig,
                 warnings: list[str]) -> list[GaitEvent]:
    out = []
    contacts = plate_contacts(plate, cfg)
    spans = np.array([(t_on if np.isfinite(t_on) else plate.t[0],
                       t_off if np.isfinite(t_off) else plate.t[-1])
                      for t_on, t_off in contacts]).reshape(-1, 2)
    for (t_on, t_off), (a, b), (side, conf) in zip(
            contacts, spans, _sides_of_contacts(plate, spans, markers, cfg)):
        if side is None:
            warnings.append(f'{plate.name}: contact {a:.3f}-{b:.3f} s not assigned to a '
                            'foot (no markers; set plate_sides)')
            continue
        if np.isfinite(t_on):
            out.append(GaitEvent(t_on, side, 'heel_strike', 'force_plate', conf, plate.name))
        if np.isfinite(t_off):
            out.append(GaitEvent(t_off, side, 'toe_off', 'force_plate', conf, plate.name))
    return out


def _refine_peak(t, y, i) -> float:
    """Sub-sample time of an extremum at sample i (parabola through i-1, i, i+1)."""
    if i <= 0 or i >= len(y) - 1:
        return float(t[i])
    y0, y1, y2 = float(y[i - 1]), float(y[i]), float(y[i + 1])
    den = y0 - 2 * y1 + y2
    if den == 0 or not np.isfinite(den):
        return float(t[i])
    off = 0.5 * (y0 - y2) / den
    return float(t[i] + min(max(off, -1.0), 1.0) * (t[i + 1] - t[i]))


def _pelvis(markers: MarkerData, cfg: DetectionConfig) -> np.ndarray:
    ps = [markers.marker(n) for n in cfg.pelvis]
    return np.nanmean(np.stack(ps), axis=0)


def zeni_events(markers: MarkerData, side: str, cfg: DetectionConfig,
                warnings: list[str]) -> list[GaitEvent]:
    """Heel strike and toe-off of one foot from markers (Zeni et al. 2008)."""
    p = SIDE_PREFIX[side]
    try:
        heel, toe = markers.marker(p + cfg.heel), markers.marker(p + cfg.toe)
        pelvis = _pelvis(markers, cfg)
    except ValueError as exc:
        warnings.append(f'{side}: no kinematic events ({exc})')
        return []
    fs = markers.rate_hz
    # forward (x) positions only: Zeni's coordinates
    heel, toe, pelvis = (lowpass(m[:, 0], fs, cfg.marker_cutoff_hz) for m in (heel, toe, pelvis))
    forward = np.sign(np.nanmedian(toe - heel)) or 1.0
    h_rel = (heel - pelvis) * forward
    t_rel = (toe - pelvis) * forward
    dist = max(1, int(cfg.min_stride_gap_s * fs))
    out = []
    for y, kind in ((h_rel, 'heel_strike'), (-t_rel, 'toe_off')):
        ok = np.isfinite(y)
        if ok.sum() < 3:
            continue
        yy = np.where(ok, y, np.nanmin(y))
        peaks, props = find_peaks(yy, distance=dist, prominence=cfg.zeni_prominence_m)
        for i, prom in zip(peaks, props['prominences']):
            if i == 0 or i == len(yy) - 1:
                continue
            conf = float(np.clip(prom / (4 * cfg.zeni_prominence_m), 0.0, 1.0))
            out.append(GaitEvent(_refine_peak(markers.t, yy, i), side, kind, 'markers', conf,
                                 p + (cfg.heel if kind == 'heel_strike' else cfg.toe)))
    return out


def _quad_root(tt: np.ndarray, hh: np.ndarray, t_ref: float) -> float | None:
    """Time where a least-squares quadratic of height h(t) reaches 0, nearest ``t_ref`` (its
    vertex if it never does); None with fewer than three distinct samples. (A handful of
    samples: plain floats are faster here than numpy calls.)"""
    if len(tt) < 3:
        return None
    x = [v - t_ref for v in tt.tolist()]
    scale = max(max(abs(v) for v in x), 1e-9)                 # well-conditioned in u
    u = [v / scale for v in x]
    h = hh.tolist()
    u2 = [v * v for v in u]
    s0, s1, s2 = float(len(u)), sum(u), sum(u2)
    s3, s4 = sum(a * b for a, b in zip(u2, u)), sum(v * v for v in u2)
    r2, r1, r0 = (sum(a * b for a, b in zip(u2, h)), sum(a * b for a, b in zip(u, h)),
                  sum(h))
    # normal equations [s4 s3 s2; s3 s2 s1; s2 s1 s0] [a b c]' = [r2 r1 r0]' (Cramer)
    det = s4 * (s2 * s0 - s1 * s1) - s3 * (s3 * s0 - s1 * s2) + s2 * (s3 * s1 - s2 * s2)
    if abs(det) < 1e-12 * s0 ** 3:
        return None
    a = (r2 * (s2 * s0 - s1 * s1) - s3 * (r1 * s0 - s1 * r0) + s2 * (r1 * s1 - s2 * r0)) / det
    b = (s4 * (r1 * s0 - s1 * r0) - r2 * (s3 * s0 - s1 * s2) + s2 * (s3 * r0 - r1 * s2)) / det
    c = (s4 * (s2 * r0 - r1 * s1) - s3 * (s3 * r0 - r1 * s2) + r2 * (s3 * s1 - s2 * s2)) / det
    if abs(a) < 1e-12 * max(abs(b), abs(c), 1e-300):
        return t_ref - scale * c / b if b else None
    disc = b * b - 4 * a * c
    if disc < 0:
        return t_ref - scale * b / (2 * a)
    sq = disc ** 0.5
    roots = ((-b + sq) / (2 * a), (-b - sq) / (2 * a))
    return t_ref + scale * min(roots, key=abs)


def _percentile(x: np.ndarray, q: float) -> float:
    """``np.nanpercentile(x, q)`` (linear) of a 1-D array, without its per-call overhead."""
    x = x[np.isfinite(x)]
    if not len(x):
        return float('nan')
    pos = q / 100.0 * (len(x) - 1)
    k = int(pos)
    if k + 1 >= len(x):
        return float(np.max(x))
    p = np.partition(x, (k, k + 1))
    return float(p[k] + (pos - k) * (p[k + 1] - p[k]))


def _run_start(mask: np.ndarray, j: int) -> int:
    """Smallest i <= j with mask[i:j] all true (the start of the run ending before j)."""
    false = np.flatnonzero(~mask[:j])
    return int(false[-1]) + 1 if len(false) else 0


def _transition(t, h, start: int, stop: int, low: float, high: float, rising: bool):
    """Lift-off (rising) or touch-down time of a marker whose height over its contact level
    is ``h``, searched in samples [start, stop). The segment between ``low`` and ``high``
    next to the contact is fitted by a quadratic and extrapolated to zero height: exact
    for a soft (quadratic) and for an impact (linear) approach, and not delayed by the
    threshold. Returns (time, confidence) or None."""
    a0, b0 = max(start, 0), min(stop, len(h))
    if b0 - a0 < 2:
        return None
    hs = h[a0:b0]
    if rising:
        m = hs > high
        j = int(np.argmax(m))
        if not m[j]:
            # the window ends before the rise passes `high` over this level (a live stream
            # decides at the frame the rise passes it over the running minimum, which lies
            # lower by the noise): the band ends at the last sample, if it is above `low`
            j = len(hs) - 1
            if not hs[j] > low:
                return None
        lo = _run_start(hs > low, j)
        if lo == 0 and hs[0] > low:
            return None                      # never near the ground in the window
        s0, s1 = a0 + lo, a0 + j + 1
        t_ref = t[s0 - 1] if lo > 0 else t[s0]
    else:
        m = hs <= low
        j = int(np.argmax(m))
        if not m[j] or j == 0:
            return None
        s0, s1 = a0 + _run_start(hs <= high, j), a0 + j
        t_ref = t[a0 + j]
    if rising and s1 - s0 < 3:
        # a fast lift crosses the band in fewer than three frames: the fit also takes the
        # last samples at the contact level, where the rise starts
        s0 = max(a0, s1 - 3)
    tt, hh = t[s0:s1], h[s0:s1]
    t0 = _quad_root(tt, hh, t_ref)
    if t0 is None:
        # too few samples between the levels: interpolate the low crossing
        k = max(s0 - 1, 0) if rising else a0 + j - 1
        h0, h1 = h[k], h[k + 1]
        t0 = t[k] + (low - h0) / (h1 - h0) * (t[k + 1] - t[k]) if h1 != h0 else t[k]
        return float(t0), 0.5
    conf = 1.0 if len(tt) >= 4 else 0.8
    dt = t[1] - t[0]
    # a root far outside the fitted segment means the fit is not to be trusted
    if not (tt[0] - 3 * dt <= t0 <= tt[-1] + 3 * dt):
        return None
    return float(t0), conf


def _impact_time(t0: float, t1: float, h0: float, h1: float, impact_speed: float):
    """Touch-down of a heel coming down from height ``h0`` (time ``t0``) to ``h1`` (``t1``)
    faster than ``impact_speed``: its constant-velocity approach extrapolated to zero height
    (at most a frame after ``t1``). None for a slower approach."""
    dt = t1 - t0
    v_in = (h0 - h1) / dt
    if v_in <= impact_speed:
        return None
    return float(min(t0 + h0 / v_in, t1 + dt))


def _touch_down(t, h, start: int, stop: int, low: float, impact_speed: float, vz):
    """Heel-strike time from the heel height ``h`` over its contact level.

    Impact (the heel enters the last ``low`` metres faster than ``impact_speed``): the
    constant-velocity approach is extrapolated to zero height. Soft landing: the heel
    vertical velocity ``vz`` crosses zero (the heel stops descending). Returns (time,
    confidence) or None."""
    idx = np.arange(max(start, 1), min(stop, len(h)))
    below = idx[h[idx] <= low]
    if not len(below):
        return None
    j = below[0]
    dt = t[j] - t[j - 1]
    t0 = _impact_time(t[j - 1], t[j], h[j - 1], h[j], impact_speed)
    if t0 is not None:
        return t0, 0.9
    sel = np.arange(max(j - 3, 0), min(j + int(0.2 / dt), len(h) - 1))
    c = _crossings(t[sel], vz[sel], 0.0, True)
    if not len(c):
        return float(t[j]), 0.4
    return float(c[0]), 0.9


def _lift_off(t, z, i0: int, i1: int, low: float, high: float, rise_speed: float = 0.0):
    """Time a marker leaves its contact level, searched in samples [i0, i1).

    The lift is the first rise of more than ``high`` above the running minimum; its contact
    level is the height where that monotonic rise starts (for a toe marker that dips as the
    foot rolls over the toes, the bottom of the dip)."""
    if i1 - i0 < 3:
        return None
    seg = z[i0:i1]
    m = seg - np.fmin.accumulate(seg) > high           # above the running minimum (NaN-safe)
    j = int(np.argmax(m))
    if not m[j]:
        return None
    dt = (t[i1 - 1] - t[i0]) / (i1 - 1 - i0) if rise_speed else 0.0
    # back to where the rise starts (a step slower than rise_speed)
    slow = np.flatnonzero(~(seg[1:j + 1] - seg[:j] > rise_speed * dt))
    k = int(slow[-1]) + 1 if len(slow) else 0
    level = seg[k]
    # searched to i1, not to j: the rise is measured from the running minimum, the fit from
    # the level where the rise starts (higher by the noise): it may pass `high` a frame later
    return _transition(t, z - level, i0 + k, i1, low, high, rising=True)


@dataclass(frozen=True)
class LearntThresholds:
    """Per-trial levels of one foot (see :func:`learn_thresholds`)."""
    noise_m: float                # marker height noise in stance (robust sigma)
    low_m: float                  # touch-down / lift level over the contact height
    high_m: float                 # a lift has risen this far above the contact height
    impact_speed_m_s: float       # arriving faster than this at low_m: an impact


NOISE_LOW = 4.0                   # low level: this many noise sigmas ...
MIN_LOW_M = 0.001                 # ... and at least 1 mm
HIGH_PER_LOW = 2.5                # high level: this many low levels
IMPACT_FRACTION = 0.15            # of the heel's peak descent speed in swing


def _noise_sigma(z: np.ndarray) -> float:
    """Robust sigma of white noise on a smooth signal: MAD of the second difference
    (var(d2) = 6 sigma^2 for white noise), NaN-safe."""
    d2 = np.diff(z[np.isfinite(z)], 2)
    if len(d2) < 5:
        return float('nan')
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))


def levels_from_noise(noise_m: float) -> tuple[float, float]:
    """(low, high) levels [m] for a marker height noise sigma [m]: ``NOISE_LOW`` sigmas, at
    least ``MIN_LOW_M``; high ``HIGH_PER_LOW`` times low. (Offline and live share it.)"""
    low = max(NOISE_LOW * noise_m, MIN_LOW_M)
    return low, HIGH_PER_LOW * low


def impact_speed_from(peak_descent_m_s: float) -> float:
    """Impact speed [m/s] for a heel's peak descent speed in swing [m/s]."""
    return IMPACT_FRACTION * max(peak_descent_m_s, 0.0)


def learn_thresholds(t, heel_z, toe_z, stances, fs: float,
                     cfg: DetectionConfig) -> LearntThresholds:
    """Levels of one foot, learnt from its own trial (values set in ``cfg`` win).

    Noise: from the heel and toe heights within the stances (where the markers are nearly
    still). Low level: ``NOISE_LOW`` sigmas, at least ``MIN_LOW_M``; high level:
    ``HIGH_PER_LOW`` low levels. Impact speed: ``IMPACT_FRACTION`` of the heel's median peak
    descent speed in the swings (a heel that arrives with a sizeable part of its swing speed
    lands with an impact; one that settles slowly lands softly)."""
    inside = np.zeros(len(t), bool)
    for a, b in stances:
        a = t[0] if not np.isfinite(a) else a
        b = t[-1] if not np.isfinite(b) else b
        inside |= (t >= a) & (t <= b)
    cuts = np.flatnonzero(np.diff(inside.astype(int))) + 1       # stance / swing runs
    in_stance = [run[0] for run in np.split(inside, cuts)]
    sig = []
    for z in (heel_z, toe_z):
        vals = [_noise_sigma(r) for r, f in zip(np.split(z, cuts), in_stance)
                if f and len(r) > 6]
        vals = [v for v in vals if np.isfinite(v)]
        if vals:
            sig.append(float(np.median(vals)))
    noise = max(sig) if sig else 0.0
    low = cfg.heel_rise_low_m or levels_from_noise(noise)[0]
    high = cfg.heel_rise_high_m or HIGH_PER_LOW * low
    if cfg.impact_speed_m_s:
        impact = cfg.impact_speed_m_s
    else:
        v = np.gradient(lowpass(heel_z, fs, cfg.marker_cutoff_hz), t)
        peaks = []
        for (_, b0), (a1, _) in zip(stances, stances[1:]):        # each swing
            sw = (t > b0) & (t < a1)
            if sw.sum() >= 3:
                peaks.append(-float(np.nanmin(v[sw])))
        peak = float(np.median(peaks)) if peaks else -float(np.nanmin(v))
        impact = impact_speed_from(peak) if np.isfinite(peak) else 0.5
    return LearntThresholds(noise, low, high, impact)


def kinematic_events(markers: MarkerData, side: str, stances: list[tuple[float, float]],
                     cfg: DetectionConfig, warnings: list[str]) -> list[GaitEvent]:
    """Heel strike, foot-flat, heel-off, toe-joint-off and toe-off of one foot from heel,
    toe and (where there is one) metatarsal-head heights.

    ``stances``: coarse (start, end) of each stance (force plate, or Zeni events). Contact
    levels are the 10th percentile of each marker's height in the stance.
    """
    p = SIDE_PREFIX[side]
    try:
        heel, toe = markers.marker(p + cfg.heel), markers.marker(p + cfg.toe)
    except ValueError as exc:
        warnings.append(f'{side}: no kinematic events ({exc})')
        return []
    t_all, fs = markers.t, markers.rate_hz
    fc = min(cfg.event_cutoff_hz, 0.4 * fs)
    zh_all, zt_all = lowpass(heel[:, 2], fs, fc), lowpass(toe[:, 2], fs, fc)
    try:
        zm_all = lowpass(markers.marker(p + cfg.mtp)[:, 2], fs, fc) if cfg.mtp else None
    except ValueError:
        zm_all = None                           # no metatarsal-head marker on this foot
    vz_all = np.gradient(zh_all, t_all)
    learnt = learn_thresholds(t_all, heel[:, 2], toe[:, 2], stances, fs, cfg)
    lo, hi, impact = learnt.low_m, learnt.high_m, learnt.impact_speed_m_s
    out = []
    win = int(round(0.2 * fs))
    last_base = None
    for a, b in stances:
        open_start = not np.isfinite(a)             # stance under way when recording began
        i_a = 0 if open_start else int(np.searchsorted(t_all, a))
        i_b = len(t_all) - 1 if not np.isfinite(b) else int(np.searchsorted(t_all, b))
        if i_b - i_a < 3:
            continue
        # the samples this stance's searches can reach, indices relative to w0
        w0 = max(i_a - win - 5, 0)
        w1 = min(max(i_b, i_a + win) + 2 * win + 5, len(t_all))
        t, zh, zt, vz = t_all[w0:w1], zh_all[w0:w1], zt_all[w0:w1], vz_all[w0:w1]
        zm = zm_all[w0:w1] if zm_all is not None else None
        i_a, i_b = i_a - w0, i_b - w0
        base_h = _percentile(zh[i_a:i_b], 10)
        # touch-down onto the heel marker's lowest height around the strike when that lies
        # clearly (more than the touch-down level) below its stance level: a marker on the
        # back of the calcaneus sits lower while the foot is still pitched toes-up than in
        # flat foot, and rises as the foot rotates flat
        strike_level = heel_strike_level(zh[max(i_a - win, 0):i_a + win], base_h, lo)
        hs = None if open_start else _touch_down(t, zh - strike_level, i_a - win, i_a + win,
                                                 lo, impact, vz)
        if hs is not None:
            out.append(GaitEvent(hs[0], side, 'heel_strike', 'markers', hs[1], p + cfg.heel))
        i_hs = np.searchsorted(t, hs[0]) if hs is not None else i_a
        i_end = min(i_b + win, len(zt))
        # heel rise from the heel's own plateau (not the loading-response rebound)
        ho = heel_rise(t, zh, i_hs + 2, i_end, fs)
        if ho is not None:
            out.append(GaitEvent(ho[0], side, 'heel_off', 'markers', ho[1], p + cfg.heel))
        else:
            warnings.append(f'{side}: heel-off not found in stance {_span(a, b)}')
        i_ho = np.searchsorted(t, ho[0]) if ho is not None else i_hs
        # foot-flat: the whole forefoot (metatarsal head and toe) down on its plateau
        if hs is not None:
            i_ff_end = i_ho if ho is not None else i_b
            ffs = [(r, name) for z, name in ((zm, p + cfg.mtp), (zt, p + cfg.toe))
                   if z is not None
                   and (r := foot_flat(t, z, i_hs, i_ff_end, fs, lo, hi)) is not None]
            if ffs:
                ff, f_name = max(ffs, key=lambda x: x[0][0])
                out.append(GaitEvent(ff[0], side, 'foot_flat', 'markers', ff[1], f_name))
        if zm is not None and ho is not None:
            tj = _lift_off(t, zm, i_ho, i_end, lo, hi)
            if tj is not None:
                out.append(GaitEvent(tj[0], side, 'toe_joint_off', 'markers', tj[1],
                                     p + cfg.mtp))
            else:
                warnings.append(f'{side}: toe-joint-off not found in stance {_span(a, b)}')
        to = _lift_off(t, zt, i_ho, i_end, lo, hi)
        if to is not None:
            out.append(GaitEvent(to[0], side, 'toe_off', 'markers', to[1], p + cfg.toe))
        else:
            warnings.append(f'{side}: toe-off not found in stance {_span(a, b)}')
        last_base = base_h
    # a landing after the last toe-off, too close to the recording's end for Zeni to see:
    # the heel coming down to the last stance's contact level
    if stances and np.isfinite(stances[-1][1]) and last_base is not None:
        i0 = int(np.searchsorted(t_all, stances[-1][1] + cfg.min_contact_s))
        if len(t_all) - i0 >= 3:
            # this stance's own level is not seen; the heel may settle lower than in the
            # last stance (the heights of one marker differ from stance to stance)
            level = min(last_base, float(np.nanmin(zh_all[i0:])))
            hs = _touch_down(t_all, zh_all - level, i0, len(t_all), lo,
                             impact, vz_all)
            if hs is not None and hs[0] > stances[-1][1] + cfg.min_contact_s:
                out.append(GaitEvent(hs[0], side, 'heel_strike', 'markers', 0.8 * hs[1],
                                     p + cfg.heel))
    return out


def heel_strike_level(zh_near: np.ndarray, stance_level: float, low: float) -> float:
    """Level [m] a heel touches down onto: its stance level, or its lowest height around
    the strike ``zh_near`` if that is more than ``low`` below it. (Offline and live.)"""
    lowest = float(np.nanmin(zh_near)) if len(zh_near) else stance_level
    return lowest if stance_level - lowest > low else stance_level


def _span(a: float, b: float) -> str:
    """'1.200-1.850 s', with the recording's start or end for an open stance."""
    return (f'{a:.3f}' if np.isfinite(a) else 'start') + '-' + \
        (f'{b:.3f} s' if np.isfinite(b) else 'end of recording')


def _stances(events: list[GaitEvent], side: str, source: str) -> list[tuple[float, float]]:
    """(heel strike, toe-off) of each stance; a stance cut by the recording's start or end
    has NaN for the end it lacks (a leading toe-off, a trailing heel strike)."""
    ev = sort_events(e for e in events if e.side == side and e.source == source
                     and e.type in ('heel_strike', 'toe_off'))
    out = []
    if ev and ev[0].type == 'toe_off':
        out.append((float('nan'), ev[0].time_s))
    for a, b in zip(ev, ev[1:]):
        if a.type == 'heel_strike' and b.type == 'toe_off':
            out.append((a.time_s, b.time_s))
    if ev and ev[-1].type == 'heel_strike':
        out.append((ev[-1].time_s, float('nan')))
    return out


def detect_events(markers: MarkerData | None, plates: list[PlateData],
                  cfg: DetectionConfig | None = None) -> tuple[list[GaitEvent], list[str]]:
    """All events of a recording and the warnings met on the way.

    Force-plate events where a plate saw the foot; marker events for every stance found by
    the Zeni method (which only locates the stances here: the event times come from the
    heel and toe heights, see :func:`kinematic_events`).
    """
    cfg = cfg or DetectionConfig()
    warnings: list[str] = []
    events: list[GaitEvent] = []
    names = {}
    if markers is not None:
        try:
            markers, cfg, names = _chosen_markers(markers, cfg, warnings)
        except MarkerSetError as exc:
            warnings.append(f'no marker events and no marker side assignment: {exc}')
            markers = None
    for plate in plates:
        events += plate_events(plate, markers, cfg, warnings)
    if markers is not None:
        events += marker_events(markers, cfg, warnings)
    events = [replace(e, source_id=names.get(e.source_id, e.source_id)) for e in events]
    return sort_events(events), warnings


def _chosen_markers(markers: MarkerData, cfg: DetectionConfig, warnings: list[str]):
    """The recording with its chosen heel, toe and pelvis markers under fixed internal names
    (the detectors' names), the config naming them, and internal -> recording names. The
    choice is reported in ``warnings`` as a 'markers (...)' line."""
    choice = recognise(markers.names, cfg.heel, cfg.toe, cfg.pelvis)
    warnings.append(choice.describe())
    if choice.missing_mtp():
        warnings.append(choice.missing_mtp())
    extra, cols, back = [], [], {}
    for side, p in SIDE_PREFIX.items():
        roles = [('heel', choice.heel[side]), ('toe', choice.toe[side])]
        if side in choice.mtp:
            roles.append(('mtp', choice.mtp[side]))
        for role, name in roles:
            extra.append(f'{p}{_INTERNAL[role]}')
            cols.append(markers.marker(name))
            back[extra[-1]] = name
    with pywarnings.catch_warnings():
        pywarnings.simplefilter('ignore', RuntimeWarning)          # all-NaN frames
        cols.append(np.nanmean(np.stack([markers.marker(n) for n in choice.pelvis]), axis=0))
    extra.append(_INTERNAL['pelvis'])
    m = MarkerData(markers.t, markers.frame, list(markers.names) + extra,
                   np.concatenate([markers.positions, np.stack(cols, axis=1)], axis=1))
    return m, replace(cfg, heel=_INTERNAL['heel'], toe=_INTERNAL['toe'],
                      mtp=_INTERNAL['mtp'], pelvis=(_INTERNAL['pelvis'],)), back


_INTERNAL = {'heel': '__heel__', 'toe': '__toe__', 'mtp': '__mtp__', 'pelvis': '__pelvis__'}


def marker_events(markers: MarkerData, cfg: DetectionConfig,
                  warnings: list[str]) -> list[GaitEvent]:
    """Marker events of both feet: stances located by Zeni, times from the heights."""
    out: list[GaitEvent] = []
    for side in ('left', 'right'):
        coarse = _stances(zeni_events(markers, side, cfg, warnings), side, 'markers')
        out += kinematic_events(markers, side, coarse, cfg, warnings)
    return out


def match_events(reference: list[GaitEvent], test: list[GaitEvent],
                 tolerance_s: float) -> tuple[int, int, list[float]]:
    """For each reference event, the nearest test event of the same side and type.
    Returns (n_reference, n_within_tolerance, signed errors test - reference [s])."""
    errors, hits = [], 0
    for r in reference:
        cands = [e.time_s - r.time_s for e in test if e.side == r.side and e.type == r.type]
        if not cands:
            continue
        err = min(cands, key=abs)
        if abs(err) <= 0.5:                       # beyond half a second: a different event
            errors.append(err)
            hits += abs(err) <= tolerance_s
    return len(reference), hits, errors


def parse_plate_sides(entries) -> dict[str, str]:
    """``['plate_0=right', 'plate_1=left']`` -> {plate: side}; ValueError naming the bad
    entry (empty entries are allowed: ROS cannot declare an empty string array)."""
    out = {}
    for e in entries:
        e = str(e).strip()
        if not e:
            continue
        name, sep, side = e.partition('=')
        if not sep or not name.strip() or side.strip() not in ('left', 'right'):
            raise ValueError(f'plate_sides entry {e!r}: expected PLATE=left or PLATE=right')
        out[name.strip()] = side.strip()
    return out
