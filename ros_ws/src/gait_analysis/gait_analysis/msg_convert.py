"""Conversions between toe_msgs messages and the ROS-free core types."""
from __future__ import annotations

from toe_msgs.msg import GaitEvent as GaitEventMsg
from toe_msgs.msg import StrideTiming
from toe_opt.stamps import set_stamp, stamp_to_s

from .gait_event import GaitEvent
from .study.spatiotemporal import Stride

_SIDE = {GaitEventMsg.SIDE_LEFT: 'left', GaitEventMsg.SIDE_RIGHT: 'right'}
_TYPE = {GaitEventMsg.HEEL_STRIKE: 'heel_strike', GaitEventMsg.FOOT_FLAT: 'foot_flat',
         GaitEventMsg.HEEL_OFF: 'heel_off', GaitEventMsg.TOE_OFF: 'toe_off',
         GaitEventMsg.TOE_STRIKE: 'toe_strike', GaitEventMsg.TOE_JOINT_OFF: 'toe_joint_off'}
_SOURCE = {GaitEventMsg.SOURCE_FORCE_PLATE: 'force_plate', GaitEventMsg.SOURCE_MARKERS: 'markers',
           GaitEventMsg.SOURCE_SIMULATION: 'simulation'}
SIDE_CODE = {v: k for k, v in _SIDE.items()}
TYPE_CODE = {v: k for k, v in _TYPE.items()}
SOURCE_CODE = {v: k for k, v in _SOURCE.items()}


def event_from_msg(msg: GaitEventMsg) -> GaitEvent:
    """Raises ``ValueError`` for codes outside the message's constants."""
    try:
        side, kind, source = _SIDE[msg.side], _TYPE[msg.type], _SOURCE[msg.source]
    except KeyError as exc:
        raise ValueError(f'gait event with unknown code {exc} '
                         f'(side={msg.side}, type={msg.type}, source={msg.source})') from None
    return GaitEvent(time_s=stamp_to_s(msg.header.stamp), side=side, type=kind, source=source,
                     confidence=float(msg.confidence), source_id=msg.source_id)


def event_to_msg(ev: GaitEvent, frame_id: str = '') -> GaitEventMsg:
    msg = GaitEventMsg(side=SIDE_CODE[ev.side], type=TYPE_CODE[ev.type],
                       source=SOURCE_CODE[ev.source], confidence=float(ev.confidence),
                       source_id=ev.source_id)
    set_stamp(msg.header, ev.time_s)
    msg.header.frame_id = frame_id
    return msg


def stride_to_msg(s: Stride, subject: str, condition: str) -> StrideTiming:
    msg = StrideTiming(subject=subject, condition=condition, side=SIDE_CODE[s.side],
                       stride_time_s=s.stride_time_s, stance_time_s=s.stance_time_s,
                       swing_time_s=s.swing_time_s, stance_percent=s.stance_percent,
                       heel_off_percent=s.heel_off_percent, stride_length_m=s.stride_length_m,
                       step_length_m=s.step_length_m,
                       speed_m_s=s.speed_m_s)
    set_stamp(msg.header, s.t_end_s)
    return msg
