"""Marker events of one foot inside its stances: heel strike, foot-flat, heel-off,
toe-joint-off and toe-off from the heel, toe and metatarsal-head heights (offline,
zero-phase). ROS-free; times [s] in the recording's clock, heights [m], z up."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gait_event import GaitEvent
from ..io.lab_data import MarkerData
from .batched_phases import foot_flats, heel_strikes, rise_windows
from .config import SIDE_PREFIX, DetectionConfig
from .height_fits import touch_down
from .hinge import hinge_onsets
from .signals import lowpass
from .stance_phases import plateau_width, rise_time, window_ranges
from .thresholds import learn_thresholds
from .transitions import lift_offs


@dataclass(frozen=True)
class _Stance:
    """One stance's window and heel strike; sample indices into the whole recording."""
    a: float             # coarse start and end [s] (NaN: cut by the recording)
    b: float
    w0: int              # the samples its searches can reach: [w0, w1)
    w1: int
    i_hs: int            # heel strike (or the coarse start)
    i_b: int             # coarse end
    i_end: int           # the searches for its lift-offs end here
    struck: bool         # its heel strike was found
    base_h: float        # the heel marker's stance level [m]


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
    # plateau window ranges of each height signal, once per foot (the stances slice them)
    width = plateau_width(fs)
    rh_all, rt_all = window_ranges(zh_all, width), window_ranges(zt_all, width)
    rm_all = window_ranges(zm_all, width) if zm_all is not None else None
    out: list[GaitEvent] = []
    win = int(round(0.2 * fs))
    found: list[_Stance] = []
    ab = np.array(stances, float).reshape(-1, 2)
    open_start = ~np.isfinite(ab[:, 0])          # a stance under way when recording began
    n = len(t_all)
    i_a = np.where(open_start, 0, np.searchsorted(t_all, np.nan_to_num(ab[:, 0], nan=0.0)))
    i_b = np.where(np.isfinite(ab[:, 1]),
                   np.searchsorted(t_all, np.nan_to_num(ab[:, 1], nan=0.0)), n - 1)
    keep = np.flatnonzero(i_b - i_a >= 3)
    i_a, i_b, struck = i_a[keep], i_b[keep], ~open_start[keep]
    # the samples each stance's searches can reach: [w0, w1)
    w0 = np.maximum(i_a - win - 5, 0)
    w1 = np.minimum(np.maximum(i_b, i_a + win) + 2 * win + 5, n)
    # touch-down onto the heel marker's lowest height around the strike when that lies
    # clearly (more than the touch-down level) below its stance level: a marker on the
    # back of the calcaneus sits lower while the foot is still pitched toes-up than in
    # flat foot, and rises as the foot rotates flat
    base, strikes = heel_strikes(t_all, zh_all, vz_all, i_a, i_b, w0, w1, struck, win, lo,
                                 impact)
    for r, hs in enumerate(strikes):
        a, b = (float(v) for v in ab[keep[r]])
        if hs is not None:
            out.append(GaitEvent(hs[0], side, 'heel_strike', 'markers', hs[1], p + cfg.heel))
        s0, s1 = int(w0[r]), int(w1[r])
        i_hs = s0 + int(np.searchsorted(t_all[s0:s1], hs[0])) if hs is not None \
            else int(i_a[r])
        found.append(_Stance(a, b, s0, s1, i_hs, int(i_b[r]),
                             min(int(i_b[r]) + win, s1), hs is not None, float(base[r])))
    # the later phases of every stance at once, one batch per marker: foot-flat (the whole
    # forefoot, metatarsal head and toe, down on its plateau; a stance under way when the
    # recording began is searched from its first sample, and its foot-flat said only if the
    # forefoot is seen arriving), then heel rise from the heel's own plateau after
    # foot-flat (not the loading-response rebound, nor the heel marker rising as the foot
    # rolls flat over the heel), then the lift-offs from heel-off on
    w0s, w1s = [s.w0 for s in found], [s.w1 for s in found]
    dts = [t_all[s.w0 + 1] - t_all[s.w0] for s in found]
    forefoot = ([(zm_all, rm_all, p + cfg.mtp)] if zm_all is not None else []) + \
        [(zt_all, rt_all, p + cfg.toe)]
    flats = [(foot_flats(t_all, z, [s.i_hs for s in found], [s.i_b for s in found], fs, lo,
                         hi, rz, w0s, w1s, dts), name)
             for z, rz, name in forefoot if found]
    rise_from = []
    for k, s in enumerate(found):
        ffs = [(got[k], name) for got, name in flats if got[k] is not None]
        ff, f_name = max(ffs, key=lambda x: x[0][0]) if ffs else (None, None)
        if ff is not None and (s.struck or ff[0] > t_all[s.i_hs]):
            out.append(GaitEvent(ff[0], side, 'foot_flat', 'markers', ff[1], f_name))
        i_ff = s.w0 + int(np.searchsorted(t_all[s.w0:s.w1], ff[0])) if ff is not None \
            else s.i_hs
        rise_from.append(max(s.i_hs + 2, i_ff))
    rws = rise_windows(zh_all, rise_from, [s.i_end for s in found], fs, rh_all, w0s, w1s) \
        if found else []
    fits = iter(hinge_onsets([(t_all[w.plateau.start:w.decided + 1],
                               zh_all[w.plateau.start:w.decided + 1])
                              for w in rws if w is not None]))
    hos = [rise_time(w, next(fits)) if w is not None else None for w in rws]
    lift_from = [s.w0 + int(np.searchsorted(t_all[s.w0:s.w1], ho[0])) if ho is not None
                 else s.i_hs for s, ho in zip(found, hos)]
    ends = [s.i_end for s in found]
    tos = lift_offs(t_all, zt_all, lift_from, ends, lo, hi, dts, w0s, w1s)
    tjs = lift_offs(t_all, zm_all, lift_from, ends, lo, hi, dts, w0s, w1s) \
        if zm_all is not None else [None] * len(found)
    for s, ho, tj, to in zip(found, hos, tjs, tos):
        if ho is not None:
            out.append(GaitEvent(ho[0], side, 'heel_off', 'markers', ho[1], p + cfg.heel))
        else:
            warnings.append(f'{side}: heel-off not found in stance {_span(s.a, s.b)}')
        if zm_all is not None and ho is not None:
            if tj is not None:
                out.append(GaitEvent(tj[0], side, 'toe_joint_off', 'markers', tj[1],
                                     p + cfg.mtp))
            else:
                warnings.append(f'{side}: toe-joint-off not found in stance '
                                f'{_span(s.a, s.b)}')
        if to is not None:
            out.append(GaitEvent(to[0], side, 'toe_off', 'markers', to[1], p + cfg.toe))
        else:
            warnings.append(f'{side}: toe-off not found in stance {_span(s.a, s.b)}')
    last_base = found[-1].base_h if found else None
    # a landing after the last toe-off, too close to the recording's end for Zeni to see:
    # the heel coming down to the last stance's contact level
    if stances and np.isfinite(stances[-1][1]) and last_base is not None:
        i0 = int(np.searchsorted(t_all, stances[-1][1] + cfg.min_contact_s))
        if len(t_all) - i0 >= 3:
            # this stance's own level is not seen; the heel may settle lower than in the
            # last stance (the heights of one marker differ from stance to stance)
            level = min(last_base, float(np.nanmin(zh_all[i0:])))
            hs = touch_down(t_all, zh_all - level, i0, len(t_all), lo,
                             impact, vz_all)
            if hs is not None and hs[0] > stances[-1][1] + cfg.min_contact_s:
                out.append(GaitEvent(hs[0], side, 'heel_strike', 'markers', 0.8 * hs[1],
                                     p + cfg.heel))
    return out


def _span(a: float, b: float) -> str:
    """'1.200-1.850 s', with the recording's start or end for an open stance."""
    return (f'{a:.3f}' if np.isfinite(a) else 'start') + '-' + \
        (f'{b:.3f} s' if np.isfinite(b) else 'end of recording')
