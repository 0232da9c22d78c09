"""Lab recordings as arrays, in the ROS lab frame (REP-103: x forward, y left, z up; metres,
newtons, seconds), and readers for OpenSim ``.trc`` markers and ``.mot`` ground reactions.

OpenSim files use x forward, y up, z to the subject's right; the conversion is the rotation
``(x, y, z)_ros = (X, -Z, Y)_opensim`` (right-handed both ways), applied to positions, forces
and moments alike. ``.trc`` units are read from its header (mm or m).
"""
from __future__ import annotations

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


def read_trc(path: str) -> MarkerData:
    """OpenSim/Vicon ``.trc`` -> MarkerData in the ROS frame, metres."""
    with open(path) as f:
        lines = f.read().splitlines()
    if len(lines) < 6 or not lines[0].startswith('PathFileType'):
        raise LabDataError(f'{path}: not a .trc file')
    keys, vals = lines[1].split('\t'), lines[2].split('\t')
    meta = {k.strip(): v.strip() for k, v in zip(keys, vals)}
    scale = {'mm': 1e-3, 'cm': 1e-2, 'm': 1.0}.get(meta.get('Units', 'mm'))
    if scale is None:
        raise LabDataError(f'{path}: unknown units {meta.get("Units")!r}')
    names = [n.strip() for n in lines[3].split('\t')[2:] if n.strip()]
    rows = []
    for ln in lines[5:]:
        if not ln.strip():
            continue
        parts = ln.split('\t')
        vals = [float(p) if p.strip() else np.nan for p in parts]
        vals += [np.nan] * (2 + 3 * len(names) - len(vals))       # trailing gaps
        rows.append(vals[:2 + 3 * len(names)])
    if not rows:
        raise LabDataError(f'{path}: no frames')
    a = np.array(rows, float)
    pos = a[:, 2:].reshape(len(a), len(names), 3) * scale
    return MarkerData(a[:, 1], a[:, 0].astype(int), names, pos @ OPENSIM_TO_ROS.T)


def read_mot(path: str) -> list[PlateData]:
    """OpenSim ground-reaction ``.mot`` -> one PlateData per force set.

    Sets are recognised by their column prefix: ``ground_force_v{x,y,z}``,
    ``ground_force_p{x,y,z}``, ``ground_torque_{x,y,z}`` and the same with ``1_``, ``2_``...
    Plate names: ``plate_0`` for the unprefixed set, ``plate_1`` for ``1_`` and so on.
    """
    with open(path) as f:
        lines = f.read().splitlines()
    try:
        end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == 'endheader')
    except StopIteration:
        raise LabDataError(f'{path}: no endheader line') from None
    cols = lines[end + 1].split()
    data = np.array([[float(v) for v in ln.split()] for ln in lines[end + 2:] if ln.strip()])
    if data.ndim != 2 or data.shape[1] != len(cols):
        raise LabDataError(f'{path}: rows do not match the {len(cols)} columns')
    t = data[:, cols.index('time')]
    plates = []
    prefixes = sorted({c[:c.index('ground_force_vx')] for c in cols if c.endswith('ground_force_vx')})
    for pre in prefixes:
        def vec(stem):
            idx = [cols.index(f'{pre}{stem}{a}') for a in 'xyz']
            return data[:, idx] @ OPENSIM_TO_ROS.T
        force, cop = vec('ground_force_v'), vec('ground_force_p')
        torque = vec('ground_torque_') if f'{pre}ground_torque_x' in cols else np.zeros_like(force)
        n = 0 if pre == '' else int(pre.rstrip('_'))
        cop = np.where((force[:, 2] > 1e-6)[:, None], cop, np.nan)
        plates.append(PlateData(f'plate_{n}', t.copy(), force, cop, torque, torque[:, 2].copy()))
    if not plates:
        raise LabDataError(f'{path}: no ground_force_v* columns')
    return plates
