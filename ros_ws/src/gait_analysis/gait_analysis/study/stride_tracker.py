"""Strides from a live event stream, incrementally: constant work per event.

:func:`spatiotemporal.strides` re-reads a whole event history; a live session grows without
end, so :class:`StrideTracker` keeps per side only the events since the last heel strike.
An event is final once every source still reporting has moved ``settle_s`` past it (sources
report the same event with different latencies, and a busy detector node may serve its
marker stream seconds ahead of its plate stream; within ``window_s`` the most direct source
wins, as in :func:`spatiotemporal.merge_sources`). A source that has fallen more than
``max_lag_s`` behind the newest no longer holds events back. Each completed stride is built by
:func:`spatiotemporal.strides` on its own few events, so both give the same strides.
"""
from __future__ import annotations

import math

from ..gait_event import GaitEvent
from .spatiotemporal import SOURCE_PRIORITY, Stride, strides

SIDES = ('left', 'right')


def _rank(e: GaitEvent) -> tuple:
    return SOURCE_PRIORITY.get(e.source, 9), e.time_s


class StrideTracker:
    """Push events (any order within ``settle_s``), get the strides they complete."""

    def __init__(self, settle_s: float = 0.5, window_s: float = 0.06,
                 max_stride_s: float = 3.0, max_lag_s: float = 10.0):
        self.settle_s, self.window_s, self.max_stride_s = settle_s, window_s, max_stride_s
        self.max_lag_s = max_lag_s
        self.now = -math.inf                            # newest event time, any source [s]
        self._latest: dict[str, float] = {}             # newest event time per source [s]
        self._pending: dict[str, list[GaitEvent]] = {s: [] for s in SIDES}
        self._settled: dict[str, list[GaitEvent]] = {s: [] for s in SIDES}

    def push(self, ev: GaitEvent) -> list[Stride]:
        if ev.side not in SIDES:
            return []
        if ev.time_s < self._latest.get(ev.source, -math.inf) - self.max_stride_s:
            # this source went back in time: a new recording, start afresh
            self.__init__(self.settle_s, self.window_s, self.max_stride_s, self.max_lag_s)
        self.now = max(self.now, ev.time_s)
        self._latest[ev.source] = max(self._latest.get(ev.source, -math.inf), ev.time_s)
        self._pending[ev.side].append(ev)
        return self._settle(self._slowest() - self.settle_s)

    def _slowest(self) -> float:
        """Stream time every source still reporting has passed [s]."""
        return max(min(self._latest.values()), self.now - self.max_lag_s)

    def flush(self) -> list[Stride]:
        """Settle everything (the stream has ended or paused)."""
        return self._settle(math.inf)

    def _settle(self, limit: float) -> list[Stride]:
        out = []
        for side in SIDES:
            ready = sorted((e for e in self._pending[side] if e.time_s < limit),
                           key=lambda e: e.time_s)
            for e in ready:
                if not any(x is e for x in self._pending[side]):
                    continue                       # dropped by a more direct report
                self._pending[side] = [x for x in self._pending[side] if x is not e]
                if self._beaten(e, side):
                    continue
                self._settled[side].append(e)
                if e.type == 'heel_strike':
                    out += self._close(side)
        return sorted(out, key=lambda s: s.t_end_s)

    def _beaten(self, e: GaitEvent, side: str) -> bool:
        """True if a more direct report of the same event exists (kept instead); else the
        weaker reports still waiting are dropped."""
        def same(x):
            return x.type == e.type and abs(x.time_s - e.time_s) < self.window_s
        if any(same(x) and _rank(x) < _rank(e)
               for x in self._pending[side] + self._settled[side][-8:]):
            return True
        self._pending[side] = [x for x in self._pending[side] if not same(x)]
        return False

    def _close(self, side: str) -> list[Stride]:
        """The side's newest settled event is a heel strike: the stride it closes, if any,
        and only the events from that heel strike on are kept."""
        ev = self._settled[side]
        hs = [i for i, e in enumerate(ev) if e.type == 'heel_strike']
        done = strides(ev[hs[-2]:], max_stride_s=self.max_stride_s) if len(hs) >= 2 else []
        self._settled[side] = ev[hs[-1]:]
        return done
