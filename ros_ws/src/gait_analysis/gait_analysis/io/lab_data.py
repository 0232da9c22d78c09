"""Lab recordings as arrays, in the ROS lab frame (REP-103: x forward, y left, z up; metres,
newtons, seconds), and readers for OpenSim ``.trc`` markers and ``.mot`` ground reactions.

OpenSim files use x forward, y up, z to the subject's right; the conversion is the rotation
``(x, y, z)_ros = (X, -Z, Y)_opensim`` (right-handed both ways), applied to positions, forces
and moments alike. ``.trc`` units are read from its header (mm, cm or m).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

# OpenSim (X fwd, Y up, Z right) -> ROS lab frame (x fwd, y left, z up)
OPENSIM_TO_ROS = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


class LabDataError(ValueError):
    """A recording that cannot be read or is inconsistent."""


@dataclass
class MarkerData:
    """Marker trajectories: ``positions[frame, marker, xyz]`` [m], NaN where not seen."""

    t: np.ndarray                   # [s], strictly increasing
    frame: np.ndarray               # frame numbers (int)
    names: list[str]
    positions: np.ndarray

    @property
    def rate_hz(self) -> float:
        return float(1.0 / np.median(np.diff(self.t))) if len(self.t) > 1 else float('nan')

    def marker(self, name: str) -> np.ndarray:
        try:
            return self.positions[:, self.names.index(name), :]
        except ValueError:
            raise LabDataError(f'marker {name!r} not in the recording '
                               f'(have: {", ".join(self.names[:12])}...)') from None


@dataclass
class PlateData:
    """One force plate: force applied by the subject [N], CoP [m], free moment [N m]."""

    name: str
    t: np.ndarray
    force: np.ndarray               # (n, 3)
    cop: np.ndarray                 # (n, 3), NaN when unloaded
    moment: np.ndarray = field(default=None)      # (n, 3) about the plate origin
    free_moment: np.ndarray = field(default=None)

    @property
    def rate_hz(self) -> float:
        return float(1.0 / np.median(np.diff(self.t))) if len(self.t) > 1 else float('nan')


UNITS = {'mm': 1e-3, 'millimeters': 1e-3, 'cm': 1e-2, 'centimeters': 1e-2, 'm': 1.0,
         'meters': 1.0}


def _lines(path: str) -> list[str]:
    try:
        with open(path, encoding='utf-8', errors='strict', newline=None) as f:
            return f.read().splitlines()                 # LF, CRLF and CR alike
    except UnicodeDecodeError as exc:
        raise LabDataError(f'{path}: not a text file ({exc.reason} at byte {exc.start})') \
            from None
    except OSError as exc:
        raise LabDataError(f'{path}: {exc.strerror or exc}') from None


def _number(cell: str, path: str, line: int, what: str) -> float:
    try:
        v = float(cell)
    except ValueError:
        raise LabDataError(f'{path}: line {line}: {what} {cell.strip()!r} is not a number') \
            from None
    return v


def read_trc(path: str) -> MarkerData:
    """A ``.trc`` marker file (OpenSim, Vicon, Motive, Cortex exports) -> MarkerData in the ROS
    frame, metres.

    Header fields may be separated by single or repeated tabs or spaces; lines may end in
    CRLF. Data cells are tab-separated (an empty cell is an occluded coordinate, NaN);
    trailing empty cells may be missing. Units mm, cm or m. Without a time column, times come
    from the frame numbers and the header's DataRate. Anything that cannot be read as
    intended raises LabDataError naming the line: a row whose cells do not line up with the
    markers (a missing middle cell would shift every later marker), a blank or non-numeric
    frame number or time, times that do not increase.
    """
    lines = _lines(path)
    if len(lines) < 5 or not lines[0].startswith('PathFileType'):
        raise LabDataError(f'{path}: not a .trc file (no PathFileType header)')
    keys, vals = lines[1].split(), lines[2].split()
    if len(vals) < len(keys) - 3 or not keys or keys[0] != 'DataRate':
        raise LabDataError(f'{path}: line 2-3: expected the DataRate ... Units header, got '
                           f'{lines[1].strip()!r}')
    meta = dict(zip(keys, vals))
    units = meta.get('Units', 'mm')
    scale = UNITS.get(units.lower())
    if scale is None:
        raise LabDataError(f'{path}: line 3: unknown units {units!r} (mm, cm or m)')
    rate = _number(meta.get('DataRate', 'nan'), path, 3, 'DataRate')
    head = lines[3].split('\t')
    if len(head) < 3 or head[0].strip().lower() not in ('frame#', 'frame'):
        raise LabDataError(f'{path}: line 4: expected "Frame#<tab>Time<tab>markers..."')
    names = [n.strip() for n in head[2:] if n.strip()]
    if 'NumMarkers' in meta and int(_number(meta['NumMarkers'], path, 3, 'NumMarkers')) \
            != len(names):
        raise LabDataError(f'{path}: line 4 names {len(names)} markers, the header says '
                           f'{meta["NumMarkers"]}')
    if len(set(names)) != len(names):
        raise LabDataError(f'{path}: line 4: duplicate marker names')
    width = 2 + 3 * len(names)
    frames, times, rows = [], [], []
    start = 5 if len(lines) > 4 and not lines[4].split('\t')[0].strip() else 4
    for no, ln in enumerate(lines[start:], start=start + 1):
        if not ln.strip():
            continue
        parts = ln.split('\t') if '\t' in ln else ln.split()
        while len(parts) > width and not parts[-1].strip():
            parts.pop()                                   # trailing separators
        if len(parts) > width:
            raise LabDataError(f'{path}: line {no}: {len(parts)} cells for {len(names)} '
                               f'markers ({width} expected)')
        if len(parts) < width and (len(parts) - 2) % 3 and parts[-1].strip():
            raise LabDataError(f'{path}: line {no}: {len(parts)} cells do not line up with '
                               f'the {len(names)} markers (a missing cell would shift every '
                               'later marker)')
        parts += [''] * (width - len(parts))
        if not parts[0].strip():
            raise LabDataError(f'{path}: line {no}: blank frame number')
        frames.append(_number(parts[0], path, no, 'frame number'))
        times.append(_number(parts[1], path, no, 'time') if parts[1].strip() else np.nan)
        rows.append([_number(c, path, no, 'coordinate') if c.strip() else np.nan
                     for c in parts[2:]])
    if not rows:
        raise LabDataError(f'{path}: no frames')
    frame = np.array(frames)
    if not np.all(np.isfinite(frame)) or np.any(frame != np.round(frame)):
        bad = int(np.argmax(~np.isfinite(frame) | (frame != np.round(frame))))
        raise LabDataError(f'{path}: frame {frames[bad]!r} is not a whole number')
    t = np.array(times)
    if np.all(np.isnan(t)):                              # rate only in the header
        if not (np.isfinite(rate) and rate > 0):
            raise LabDataError(f'{path}: no times and no usable DataRate')
        t = (frame - frame[0]) / rate
    elif np.any(~np.isfinite(t)):
        raise LabDataError(f'{path}: frame {int(frame[np.argmax(~np.isfinite(t))])}: blank or '
                           'non-finite time')
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0)) + 1
        raise LabDataError(f'{path}: frame {int(frame[i])}: time {t[i]:g} s does not increase')
    pos = np.array(rows, float).reshape(len(rows), len(names), 3) * scale
    return MarkerData(t, frame.astype(int), names, pos @ OPENSIM_TO_ROS.T)


_GRF = re.compile(r'^(?P<pre>.*?)ground_force_(?P<mid>(?:[a-z0-9]+_)?)v(?P<ax>[xyz])$',
                  re.IGNORECASE)
SIDE_WORDS = {'r': 'right', 'l': 'left', 'right': 'right', 'left': 'left'}


def _force_sets(cols: list[str]) -> list[tuple[str, str]]:
    """(prefix, infix) of every set with vx, vy, vz columns: ``ground_force_vx``,
    ``1_ground_force_vx``, ``ground_force_r_vx``, ``R_ground_force_vx``, ..."""
    found = {}
    for c in cols:
        m = _GRF.match(c)
        if m:
            found.setdefault((m['pre'], m['mid']), set()).add(m['ax'].lower())
    return sorted(k for k, axes in found.items() if axes == {'x', 'y', 'z'})


def plate_name(pre: str, mid: str) -> str:
    """``plate_0`` (no label), ``plate_<n>`` (numbered), ``plate_right`` / ``plate_left``."""
    label = (pre.rstrip('_') or mid.rstrip('_')).lower()
    if not label:
        return 'plate_0'
    if label in SIDE_WORDS:
        return f'plate_{SIDE_WORDS[label]}'
    return f'plate_{label}'


def plate_side(name: str) -> str | None:
    """The foot a plate name says it carries (``plate_right``), else None."""
    tail = name.rsplit('_', 1)[-1]
    return tail if tail in ('left', 'right') else None


def read_mot(path: str) -> list[PlateData]:
    """OpenSim ground-reaction ``.mot`` / ``.sto`` -> one PlateData per force set.

    Force sets are recognised by any common column naming: ``ground_force_v{x,y,z}``,
    ``1_ground_force_vx`` (numbered), ``ground_force_r_vx`` or ``R_ground_force_vx`` (per
    foot); with their ``..._p{x,y,z}`` centre of pressure and ``ground_torque_...``.
    Plate names: ``plate_0`` (unlabelled), ``plate_<n>``, ``plate_right`` / ``plate_left``.
    A row with a missing or non-numeric cell raises LabDataError naming the line.
    """
    lines = _lines(path)
    try:
        end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == 'endheader')
    except StopIteration:
        raise LabDataError(f'{path}: no endheader line') from None
    if end + 1 >= len(lines):
        raise LabDataError(f'{path}: no column line after endheader')
    cols = lines[end + 1].split()
    if 'time' not in cols:
        raise LabDataError(f'{path}: line {end + 2}: no time column')
    rows = []
    for no, ln in enumerate(lines[end + 2:], start=end + 3):
        if not ln.strip():
            continue
        cells = ln.split()
        if len(cells) != len(cols):
            raise LabDataError(f'{path}: line {no}: {len(cells)} values for {len(cols)} columns')
        rows.append([_number(c, path, no, 'value') for c in cells])
    if not rows:
        raise LabDataError(f'{path}: no data rows')
    data = np.array(rows)
    t = data[:, cols.index('time')]
    if np.any(~np.isfinite(t)) or (len(t) > 1 and np.any(np.diff(t) <= 0)):
        raise LabDataError(f'{path}: times are not finite and increasing')
    plates = []
    for pre, mid in _force_sets(cols):
        def vec(stem, _pre=pre, _mid=mid):
            idx = []
            for a in 'xyz':
                name = f'{_pre}{stem.format(mid=_mid)}{a}'
                hit = [i for i, c in enumerate(cols) if c.lower() == name.lower()]
                if not hit:
                    return None
                idx.append(hit[0])
            return data[:, idx] @ OPENSIM_TO_ROS.T
        force = vec('ground_force_{mid}v')
        cop = vec('ground_force_{mid}p')
        if cop is None:
            raise LabDataError(f'{path}: force set {pre}ground_force_{mid}v* has no '
                               f'{pre}ground_force_{mid}p* (centre of pressure) columns')
        torque = vec('ground_torque_{mid}')
        torque = np.zeros_like(force) if torque is None else torque
        cop = np.where((force[:, 2] > 1e-6)[:, None], cop, np.nan)
        plates.append(PlateData(plate_name(pre, mid), t.copy(), force, cop, torque,
                                torque[:, 2].copy()))
    if not plates:
        raise LabDataError(f'{path}: no ground_force_v* columns')
    names = [p.name for p in plates]
    if len(set(names)) != len(names):
        raise LabDataError(f'{path}: force sets with the same name {names}')
    return plates
