"""gaitkit's marker-only event methods on ToeTune's recordings, for
:mod:`bench_events_accuracy`: the markers written as a C3D file with Plug-in Gait labels
(heel HEE, toe TOE, ASIS ASI, sacrum SACR, knee KNE and ankle ANK where the trial has them;
shank-cluster markers stand in for a missing knee or ankle), and gaitkit's events read back
as ToeTune :class:`GaitEvent` records. Positions [m] in, [mm] in the C3D; times [s]."""
from __future__ import annotations

import numpy as np

GAITKIT_METHODS = ['bike', 'zeni', 'oconnor', 'hreljac', 'mickelborough', 'ghoussayni',
                   'vancanneyt', 'dgei']


def pig_markers(markers) -> dict[str, np.ndarray]:
    """Plug-in Gait label -> (n, 3) positions [m] for gaitkit, from the recognised set."""
    from gait_analysis.io.marker_sets import ASIS, find_marker, recognise
    choice = recognise(markers.names)
    pelvis = np.nanmean(np.stack([markers.marker(n) for n in choice.pelvis]), axis=0)
    out = {}
    for side, s in (('left', 'L'), ('right', 'R')):
        out[f'{s}HEE'] = markers.marker(choice.heel[side])
        out[f'{s}TOE'] = markers.marker(choice.toe[side])
        asis = find_marker(markers.names, ASIS, side)
        out[f'{s}ASI'] = markers.marker(asis) if asis else pelvis
        pre = choice.heel[side][:len(choice.heel[side]) - len(choice.heel[side].lstrip('RL.'))]
        names = [n for n in markers.names if n.startswith(pre)]
        knee = [n for n in names if 'KNE' in n.upper()] or \
            [n for n in names if 'SHANK.UPPER' in n.upper()]
        ankle = [n for n in names if 'ANK' in n.upper()] or sorted(
            (n for n in names if 'SHANK' in n.upper()),
            key=lambda n: float(np.nanmean(markers.marker(n)[:, 2])))[:1]
        if knee:
            out[f'{s}KNE'] = markers.marker(knee[0])
        if ankle:
            out[f'{s}ANK'] = markers.marker(ankle[0])
    out['SACR'] = pelvis
    return out


def write_c3d(path: str, markers) -> None:
    import ezc3d
    pig = pig_markers(markers)
    c3d = ezc3d.c3d()
    c3d['parameters']['POINT']['RATE']['value'] = [float(markers.rate_hz)]
    c3d['parameters']['POINT']['LABELS']['value'] = list(pig)
    c3d['parameters']['POINT']['UNITS']['value'] = ['mm']
    xyz = np.stack([pig[k] for k in pig], axis=1) * 1000.0          # (n, m, 3) mm
    pts = np.ones((4, xyz.shape[1], xyz.shape[0]))
    pts[:3] = np.transpose(xyz, (2, 1, 0))
    pts[:3][~np.isfinite(pts[:3])] = np.nan
    c3d['data']['points'] = pts
    c3d.write(path)


def gaitkit_events(markers, method: str, c3d_path: str):
    import gaitkit
    from gait_analysis.gait_event import GaitEvent
    res = gaitkit.detect(c3d_path, method=method, auto_install_deps=False)
    out = []
    for side in ('left', 'right'):
        for kind, evs in (('heel_strike', getattr(res, f'{side}_hs')),
                          ('toe_off', getattr(res, f'{side}_to'))):
            out += [GaitEvent(float(markers.t[0] + e['time']), side, kind, 'markers', 1.0,
                              method) for e in evs]
    return out
