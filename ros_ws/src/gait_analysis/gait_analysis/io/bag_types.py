"""The toe_msgs lab messages for ``rosbags``: their type names, the default topics, the
Jazzy typestore with them registered, and the error every bag reader and writer raises."""
from __future__ import annotations

import os

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

MARKER_TYPE = 'toe_msgs/msg/MarkerFrame'
PLATE_TYPE = 'toe_msgs/msg/ForcePlate'
EVENT_TYPE = 'toe_msgs/msg/GaitEvent'
DEFAULT_MOCAP_TOPIC = '/mocap/markers'
DEFAULT_PLATE_PREFIX = '/force_plates/'


class BagError(ValueError):
    pass


def _msg_dir() -> str:
    try:
        from ament_index_python.packages import get_package_share_directory
        d = os.path.join(get_package_share_directory('toe_msgs'), 'msg')
        if os.path.isdir(d):
            return d
    except Exception:                                     # noqa: BLE001 - source tree
        pass
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.join(here, '..', '..', '..', 'toe_msgs', 'msg')      # src/toe_msgs/msg


_STORE = None


def typestore():
    """Jazzy typestore with the toe_msgs lab messages registered."""
    global _STORE
    if _STORE is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        types = {}
        for name in ('MarkerFrame', 'ForcePlate', 'GaitEvent'):
            with open(os.path.join(_msg_dir(), f'{name}.msg')) as f:
                types.update(get_types_from_msg(f.read(), f'toe_msgs/msg/{name}'))
        store.register(types)
        _STORE = store
    return _STORE
