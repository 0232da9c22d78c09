"""Per-trial touch-down / lift levels and impact speed of one foot, learnt from its own
marker noise and swing speed rather than from one lab's markers. ROS-free; heights [m],
speeds [m/s], times [s]."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import DetectionConfig
from .signals import lowpass, noise_sigmas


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
    # the samples with a <= t <= b for some stance (t ascending): +1 / -1 at each stance's
    # first and one-past-last sample, summed
    ab = np.array(stances, float).reshape(-1, 2)
    i0 = np.searchsorted(t, np.where(np.isfinite(ab[:, 0]), ab[:, 0], t[0]), 'left')
    i1 = np.searchsorted(t, np.where(np.isfinite(ab[:, 1]), ab[:, 1], t[-1]), 'right')
    keep = i0 < i1
    mark = np.zeros(len(t) + 1, int)
    np.add.at(mark, i0[keep], 1)
    np.add.at(mark, i1[keep], -1)
    inside = np.cumsum(mark[:-1]) > 0
    cuts = np.flatnonzero(np.diff(inside.astype(int))) + 1       # stance / swing runs
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts, [len(t)]))
    runs = [(s, e) for s, e in zip(starts.tolist(), ends.tolist())
            if inside[s] and e - s > 6]                          # the stance runs
    sig = []
    for z in (heel_z, toe_z):
        vals = noise_sigmas(z, runs)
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
        # each swing: b0 < t < a1 between one stance's end and the next one's start
        b0, a1 = ab[:-1, 1], ab[1:, 0]
        s0, s1 = np.searchsorted(t, b0, 'right'), np.searchsorted(t, a1, 'left')
        sw = np.isfinite(b0) & np.isfinite(a1) & (s1 - s0 >= 3)
        peaks = [-float(np.nanmin(v[a:b])) for a, b in zip(s0[sw].tolist(), s1[sw].tolist())]
        peak = float(np.median(peaks)) if peaks else -float(np.nanmin(v))
        impact = impact_speed_from(peak) if np.isfinite(peak) else 0.5
    return LearntThresholds(noise, low, high, impact)
