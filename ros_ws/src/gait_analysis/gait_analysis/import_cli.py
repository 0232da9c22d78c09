"""Importers that write lab bags (rosbag2): ``import_trc`` (OpenSim .trc markers, optional
.mot ground reactions) and ``import_c3d`` (C3D markers + analog force plates, via ezc3d).

Units and axes are converted explicitly: mm -> m from the file header, OpenSim Y-up -> ROS
Z-up (``lab_data.OPENSIM_TO_ROS``); C3D is already Z-up in its own lab frame (checked)."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from .io.bag_types import DEFAULT_MOCAP_TOPIC, DEFAULT_PLATE_PREFIX, BagError
from .io.bag_write import write_lab_bag
from .io.lab_data import LabDataError, MarkerData, PlateData, read_mot, read_trc


def _progress(k, n):
    print(f'\r  writing {k}/{n} messages', end='', file=sys.stderr, flush=True)


def _common(ap):
    ap.add_argument('--out', required=True, help='output bag directory (must not exist)')
    ap.add_argument('--storage', choices=('sqlite3', 'mcap'), default='sqlite3')
    ap.add_argument('--mocap-topic', default=DEFAULT_MOCAP_TOPIC)
    ap.add_argument('--plate-prefix', default=DEFAULT_PLATE_PREFIX)


def _write(args, markers, plates) -> int:
    try:
        counts = write_lab_bag(args.out, markers, plates, args.mocap_topic, args.plate_prefix,
                               args.storage, progress=_progress)
    except (FileExistsError, BagError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print('', file=sys.stderr)
    for topic, n in counts.items():
        print(f'{topic}: {n} messages')
    print(f'wrote {args.out}')
    return 0


def main_trc(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='import_trc', description=__doc__.splitlines()[0])
    ap.add_argument('trc')
    ap.add_argument('--grf', help='OpenSim ground-reaction .mot (plates); markers only without')
    _common(ap)
    args = ap.parse_args(argv)
    try:
        markers = read_trc(args.trc)
        plates = read_mot(args.grf) if args.grf else []
    except (OSError, LabDataError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'{args.trc}: {len(markers.names)} markers, {len(markers.t)} frames at '
          f'{markers.rate_hz:.1f} Hz' + (f'; {len(plates)} plates' if plates else ''))
    return _write(args, markers, plates)


def read_c3d(path: str) -> tuple[MarkerData, list[PlateData]]:
    """Markers (m) and force plates (N, m) of a C3D file, lab frame as stored (Z up)."""
    import ezc3d
    c = ezc3d.c3d(path, extract_forceplat_data=True)
    par = c['parameters']
    names = list(par['POINT']['LABELS']['value'])
    units = par['POINT'].get('UNITS', {}).get('value', ['mm'])[0].strip()
    scale = {'mm': 1e-3, 'cm': 1e-2, 'm': 1.0}.get(units, 1e-3)
    pts = c['data']['points'][:3] * scale                    # (3, n_markers, n_frames)
    rate = float(par['POINT']['RATE']['value'][0])
    n = pts.shape[2]
    first = int(c['header']['points']['first_frame'])
    t = (np.arange(n)) / rate
    pos = np.transpose(pts, (2, 1, 0)).copy()
    # ezc3d gives NaN for points with a negative residual (not seen); a point with any
    # coordinate missing is missing as a whole
    pos[np.isnan(pos).any(axis=2)] = np.nan
    markers = MarkerData(t, np.arange(first, first + n), names, pos)
    plates = []
    for k, fp in enumerate(c['data'].get('platform', [])):
        f = np.asarray(fp['force']).T                           # N
        cop_scale = 1e-3 if str(fp.get('unit_position', 'mm')).strip() == 'mm' else 1.0
        cop = np.asarray(fp['center_of_pressure']).T * cop_scale
        m_scale = 1e-3 if str(fp.get('unit_moment', 'Nmm')).strip() == 'Nmm' else 1.0
        m = np.asarray(fp['moment']).T * m_scale
        tz = np.asarray(fp['Tz']).T[:, 2] * m_scale
        arate = float(par['ANALOG']['RATE']['value'][0])
        ta = np.arange(len(f)) / arate
        # lab bags carry the vertical load as +z (as the .mot ground reactions do); C3D files
        # differ in sign convention, so the sign comes from the sample of largest vertical
        # load, and force, moment and free moment change sign together
        peak = np.nanargmax(np.abs(f[:, 2])) if np.isfinite(f[:, 2]).any() else 0
        sign = -1.0 if f[peak, 2] < 0 else 1.0
        force, m, tz = sign * f, sign * m, sign * tz
        cop = np.where((force[:, 2] > 10.0)[:, None], cop, np.nan)
        plates.append(PlateData(f'plate_{k}', ta, force, cop, m, tz))
    return markers, plates


def main_c3d(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='import_c3d', description='C3D -> lab bag (rosbag2)')
    ap.add_argument('c3d')
    _common(ap)
    args = ap.parse_args(argv)
    try:
        markers, plates = read_c3d(args.c3d)
    except ImportError:
        print('error: ezc3d is not installed (pip install ezc3d)', file=sys.stderr)
        return 2
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        print(f'error: cannot read {args.c3d}: {exc}', file=sys.stderr)
        return 2
    print(f'{args.c3d}: {len(markers.names)} markers, {len(markers.t)} frames; '
          f'{len(plates)} plates')
    return _write(args, markers, plates)
