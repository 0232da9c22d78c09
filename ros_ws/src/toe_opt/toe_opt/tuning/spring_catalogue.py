"""The catalogue of buildable toe springs (``config/springs.yaml``) and the nearest one to a
stiffness. Stiffness in N m/rad inside, Nm/deg in the file (as the study labels its springs).
ROS-free (the installed share/ path is looked up with ament_index when it is there)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import yaml

from ..errors import SpringCatalogueError
from ..model.stiffness import DEG


@dataclass(frozen=True)
class Spring:
    name: str
    thickness_m: float
    stiffness_nm_per_rad: float


def default_springs_path() -> str:
    """The package's spring catalogue (installed share/, else the source tree)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory('toe_opt'), 'config', 'springs.yaml')
        if os.path.exists(path):
            return path
    except Exception:                                       # noqa: BLE001 - fall back
        pass
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'config',
                        'springs.yaml')


def load_springs(path: str) -> list[Spring]:
    """Spring catalogue YAML: ``springs: [{name, thickness_m, stiffness_nm_per_deg}]``.
    SpringCatalogueError (one line: the file and what is wrong) for anything else."""
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SpringCatalogueError(f'spring catalogue {path}: {reason}') from exc
    items = doc.get('springs') if isinstance(doc, dict) else None
    if not isinstance(items, list) or not items:
        raise SpringCatalogueError(f'spring catalogue {path}: expected a non-empty list '
                                   f'"springs:" of {{name, stiffness_nm_per_deg}}')
    out = []
    for i, item in enumerate(items):
        where = f'spring catalogue {path}: entry {i + 1}'
        if not isinstance(item, dict) or 'name' not in item or \
                'stiffness_nm_per_deg' not in item:
            raise SpringCatalogueError(f'{where}: needs name and stiffness_nm_per_deg')
        try:
            k = float(item['stiffness_nm_per_deg']) / DEG
            thickness = float(item.get('thickness_m', 0.0))
        except (TypeError, ValueError) as exc:
            raise SpringCatalogueError(f'{where}: {exc}') from exc
        if not (math.isfinite(k) and k > 0):
            raise SpringCatalogueError(f'{where} ({item["name"]!r}): stiffness must be > 0')
        out.append(Spring(str(item['name']), thickness, k))
    return out


def recommend_spring(springs: list[Spring], k_nm_per_rad: float) -> Spring | None:
    """Nearest buildable spring to a stiffness [N m/rad] (None if it is undefined)."""
    if not springs or not math.isfinite(k_nm_per_rad):
        return None
    return min(springs, key=lambda s: abs(s.stiffness_nm_per_rad - k_nm_per_rad))
