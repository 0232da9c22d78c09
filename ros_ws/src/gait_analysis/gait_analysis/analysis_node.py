"""Analysis node ``gait_analysis``: stance timing from live gait events, preference records.

Subscribes to ``events_topic`` (toe_msgs/GaitEvent). Events are filed under the current
context, the parameters ``subject`` and ``condition`` (changeable at run time). Each
completed stride is published on ``~/stride_timing`` (toe_msgs/StrideTiming).
Services: ``~/record_preference`` (toe_msgs/RecordPreference; stored durably in SQLite at
``db_path`` before the answer is sent) and ``~/get_statistics`` (toe_msgs/GetStatistics, JSON).

Strides are built incrementally (:class:`stride_tracker.StrideTracker`, constant work per
event; a stride is published once the stream is ``settle_s`` past its closing heel strike, or
when events pause for that long). Only ``subject`` and ``condition`` change at run time; the
other parameters are read at start-up and a change is refused. A bad start-up value (unknown
condition, a database that is not ours or cannot be opened) ends the node: exit 2, one line.
"""
from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from collections import defaultdict

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from toe_msgs.msg import GaitEvent as GaitEventMsg
from toe_msgs.msg import StrideTiming
from toe_msgs.srv import GetStatistics, RecordPreference
from toe_opt.node_main import run_node

from .study import statistics as st
from toe_study.conditions import CONDITIONS, canonical
from .json_safe import json_safe
from .msg_convert import event_from_msg, stride_to_msg
from .study.preferences import PreferenceError, PreferenceStore, complete_subjects
from .study.spatiotemporal import summarize
from .study.stride_tracker import StrideTracker

SETTLE_S = 0.5
PAUSE_S = 2.0      # no events for this long [s, wall]: the stream has ended or paused


def _default_db() -> str:
    home = os.environ.get('ROS_HOME', os.path.join(os.path.expanduser('~'), '.ros'))
    return os.path.join(home, 'toetune', 'preferences.sqlite')


class AnalysisNode(Node):

    def __init__(self):
        super().__init__('gait_analysis')
        # `condition:=0.98` arrives as a double, `condition:=inf` too: accept any scalar.
        anytype = ParameterDescriptor(dynamic_typing=True)
        self.declare_parameter('subject', 'subject', anytype)
        self.declare_parameter('condition', '0.98', anytype)
        self.declare_parameter('events_topic', '/gait_events/events')
        self.declare_parameter('db_path', _default_db())
        self.declare_parameter('import_survey', '')
        self._lock = threading.Lock()
        self._trackers: dict[tuple[str, str], StrideTracker] = {}
        self._strides: dict[tuple[str, str], list] = defaultdict(list)
        self._last_event_wall = math.inf
        self._subject = str(self.get_parameter('subject').value).strip()
        if not self._subject:
            raise ValueError('subject must not be empty')
        self._condition = canonical(str(self.get_parameter('condition').value))  # ValueError
        self.add_on_set_parameters_callback(self._on_params)

        db = self.get_parameter('db_path').value
        self._store = PreferenceStore(db)
        survey = self.get_parameter('import_survey').value
        if survey:
            self._import_survey(survey)

        self._pub = self.create_publisher(StrideTiming, '~/stride_timing', 10)
        self.create_subscription(GaitEventMsg, self.get_parameter('events_topic').value,
                                 self._on_event, 100)
        self.create_service(RecordPreference, '~/record_preference', self._on_record)
        self.create_service(GetStatistics, '~/get_statistics', self._on_stats)
        self.create_timer(PAUSE_S / 4, self._flush_if_paused)
        self.get_logger().info(f'preferences in {db}; context {self._subject}/{self._condition}')

    # ------------------------------------------------------------------ parameters
    def destroy_node(self) -> None:
        """Close the preference database with the node (every record is committed)."""
        self._store.close()
        super().destroy_node()

    def _on_params(self, params) -> SetParametersResult:
        for p in params:
            if p.name not in ('subject', 'condition'):
                return SetParametersResult(successful=False,
                                           reason=f'{p.name} is read at start-up')
            if p.name == 'condition':
                try:
                    canonical(str(p.value))
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            if p.name == 'subject' and not str(p.value).strip():
                return SetParametersResult(successful=False, reason='subject must not be empty')
        for p in params:
            if p.name == 'condition':
                self._condition = canonical(str(p.value))
            elif p.name == 'subject':
                self._subject = str(p.value).strip()
        return SetParametersResult(successful=True)

    def _import_survey(self, path: str) -> None:
        from toe_study.study_data import StudyDataError, load_preferences
        try:
            _, prefs = load_preferences(path)
            n = self._store.import_table(prefs.assign(subject=prefs.subject.map(lambda s: f'S{s}')))
            self.get_logger().info(f'imported {n} survey scores from {path}')
        except (StudyDataError, PreferenceError) as exc:
            self.get_logger().error(f'survey import from {path} failed: {exc}')

    # ------------------------------------------------------------------ events
    def _on_event(self, msg: GaitEventMsg) -> None:
        try:
            ev = event_from_msg(msg)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring gait event: {exc}')
            return
        key = (self._subject, self._condition)
        with self._lock:
            tracker = self._trackers.get(key)
            if tracker is None:
                tracker = self._trackers[key] = StrideTracker(settle_s=SETTLE_S)
            new = tracker.push(ev)
            self._strides[key] += new
            self._last_event_wall = time.monotonic()
        for s in new:
            self._pub.publish(stride_to_msg(s, *key))

    def _flush_if_paused(self) -> None:
        """No events for PAUSE_S of wall time: the last strides are final (shorter would
        settle a busy detector's marker events before its lagging plate events come)."""
        if time.monotonic() - self._last_event_wall < PAUSE_S:
            return
        out = []
        with self._lock:
            self._last_event_wall = math.inf
            for key, tracker in self._trackers.items():
                new = tracker.flush()
                self._strides[key] += new
                out += [(s, key) for s in new]
        for s, key in out:
            self._pub.publish(stride_to_msg(s, *key))

    # ------------------------------------------------------------------ services
    def _on_record(self, req, resp):
        try:
            out = self._store.record(req.subject, req.condition, req.score, update=req.update)
        except PreferenceError as exc:
            resp.success, resp.message = False, str(exc)
            return resp
        resp.success, resp.replaced = True, out.replaced
        resp.message = (f'replaced score {out.previous}' if out.replaced else 'recorded')
        return resp

    def _on_stats(self, req, resp):
        try:
            resp.json = json.dumps(json_safe(self._statistics(req.subject, req.condition)))
            resp.success = True
        except Exception as exc:  # a statistics failure must not take the node down
            resp.success, resp.message = False, f'{type(exc).__name__}: {exc}'
        return resp

    def _statistics(self, subject: str, condition: str) -> dict:
        cond = canonical(condition) if condition else ''
        with self._lock:
            keys = [k for k in self._strides
                    if (not subject or k[0] == subject) and (not cond or k[1] == cond)]
            timing = {f'{k[0]}/{k[1]}': summarize(self._strides[k]) for k in keys}
        table = self._store.table()
        if subject:
            table = table[table.subject == subject]
        prefs = complete_subjects(table)
        pref_out: dict = {'n_records': int(len(table)),
                          'n_complete_subjects': int(prefs.subject.nunique())}
        if prefs.subject.nunique() >= 3:
            pref_out['describe'] = st.describe(prefs, 'score')
            pref_out[st.PAPER_NONPARAMETRIC] = st.friedman_wilcoxon(prefs, 'score').to_dict()
        else:
            pref_out['note'] = 'tests need at least 3 subjects who rated all ' \
                               f'{len(CONDITIONS)} conditions'
        return {'stride_timing': timing, 'preference': pref_out}


def main(args=None):
    # PreferenceError is a ValueError
    return run_node('gait_analysis', AnalysisNode, (ValueError, ParameterException), args)


if __name__ == '__main__':
    sys.exit(main())
