"""A second-order-section IIR filter run one sample at a time on a few channels. ROS-free.

The live detector filters three heights per frame; ``scipy.signal.sosfilt`` costs about
0.1 ms a call in argument handling, the arithmetic of a 4th-order filter a few
microseconds. :class:`SosStream` runs the same transposed direct form II as ``sosfilt``
(``sos`` rows ``b0 b1 b2 a0 a1 a2``, a0 = 1) from the same initial state as ``sosfilt_zi``
(the steady state of a constant input), in plain floats. Units are the input's.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.signal import sosfilt_zi


class SosStream:
    """Filter state of ``len(first)`` channels, started at rest at the values ``first``."""

    def __init__(self, sos: np.ndarray, first: Sequence[float]):
        sos = np.asarray(sos, float)
        if sos.ndim != 2 or sos.shape[1] != 6 or not np.allclose(sos[:, 3], 1.0):
            raise ValueError('sos: rows b0 b1 b2 1 a1 a2 expected')
        self._sections = [tuple(float(v) for v in row) for row in sos]
        zi = sosfilt_zi(sos)
        self._z = [[[float(zi[s, 0]) * x, float(zi[s, 1]) * x] for s in range(len(sos))]
                   for x in (float(v) for v in first)]

    def step(self, xs: Sequence[float]) -> list[float]:
        """One sample of every channel in; the filtered sample of every channel out."""
        out = []
        for x, state in zip(xs, self._z):
            for (b0, b1, b2, _, a1, a2), z in zip(self._sections, state):
                y = b0 * x + z[0]
                z[0] = b1 * x - a1 * y + z[1]
                z[1] = b2 * x - a2 * y
                x = y
            out.append(x)
        return out
