"""Heel strike and toe-off from markers by Zeni et al. (2008): the maxima of the heel's
forward position relative to the pelvis and the minima of the toe's. ROS-free; positions
[m] in the lab frame, times [s].

Positions are low-passed first (4th-order Butterworth, ``marker_cutoff_hz``, zero phase);
extrema are refined to sub-frame time by a parabola through the three samples around them.
The offline detector uses these only to locate each stance."""
from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks

from ..gait_event import GaitEvent
from ..io.lab_data import MarkerData
from .config import SIDE_PREFIX, DetectionConfig
from .signals import lowpass, refine_peak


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
            out.append(GaitEvent(refine_peak(markers.t, yy, i), side, kind, 'markers', conf,
                                 p + (cfg.heel if kind == 'heel_strike' else cfg.toe)))
    return out
