"""The swinging foot's clearance rules (collocation.swing_clearance): which domains make the
swing, where each rule holds the foot up, and that the envelope's times are the gait's."""
import casadi as ca
import numpy as np
import pytest

from toe_opt.collocation.swing_clearance import (envelope_rows, points_heights,
                                                 swing_domains)
from toe_opt.collocation.transcription import SolveOptions, StepProblem
from toe_opt.model.anthropometry import Anthropometry
from toe_opt.model.gait_domains import domains_for


class _Heights:
    """A stand-in walker whose every contact point's height is q[0] (m): the rows are then
    numbers we can compute by hand."""

    def contact(self, side, point):
        q, dq, s = ca.MX.sym('q', 2), ca.MX.sym('dq', 2), ca.MX.sym('s', 2)
        return ca.Function('c', [q, dq, s], [ca.vertcat(0, q[0]), ca.MX(), ca.MX()])


def _vars(heights: list[np.ndarray], durations: list[float]) -> list[dict]:
    return [{'q': ca.DM(np.vstack([h, np.zeros_like(h)])),
             'dq': ca.DM(np.zeros((2, len(h)))), 'T': ca.DM(T)}
            for h, T in zip(heights, durations)]


def _values(rows) -> np.ndarray:
    return np.array([float(ca.evalf(r)) for r in rows])


@pytest.mark.parametrize('sequence, domains', [('paper', [0, 1]), ('coincident', [0]),
                                               ('ts-after-to', [0, 1, 2])])
def test_the_swing_runs_until_the_foot_has_a_contact_again(sequence, domains):
    swing, ds = swing_domains(domains_for('9link', sequence, False))
    assert swing == ['l'] and ds == domains


def test_the_envelope_follows_the_swing_time_across_domains():
    doms = domains_for('9link', 'paper', False)          # the left foot swings in d0, d1
    h = [np.full(5, 0.02), np.full(3, 0.02)]             # 2 cm everywhere
    T = [0.2, 0.2]                                       # a 0.4 s swing
    rows = _values(envelope_rows(_Heights(), doms, _vars(h, T), ca.DM([1.8, 80]), 0.01,
                                 [5, 3]))
    # d0: points 1..4 (point 0 is toe-off); d1: point 1 (its point 0 is d0's last, point 2
    # the strike); three contact points each
    t = np.r_[0.2 * np.arange(1, 5) / 4, 0.2 + 0.2 * 0.5]
    s = t / 0.4
    want = np.repeat(0.02 - 0.04 * s * (1 - s), 3)
    assert rows == pytest.approx(want, abs=1e-15)
    assert min(rows) == pytest.approx(0.02 - 0.01, abs=1e-12)     # 1 cm at mid-swing (d0's end)


def test_the_envelope_is_the_same_curve_on_a_finer_mesh_but_the_points_rule_is_not():
    """On twice the points the envelope asks the same height at the same time; the points
    rule asks for 1 cm half as long after toe-off and before the strike."""
    doms = domains_for('9link', 'coincident', False)     # the swing is d0, ending on LHS
    S, c, T = ca.DM([1.8, 80]), 0.01, 0.4

    def required(M):
        zero = _vars([np.zeros(M)], [T])
        env = -_values(envelope_rows(_Heights(), doms, zero, S, c, [M]))[::3]
        t_env = T * np.arange(1, M - 1) / (M - 1)
        pts = points_heights(_Heights(), doms[0], zero[0], S, M)
        t_pts = T * np.arange(2, M - 1) / (M - 1)
        return t_env, env, t_pts[:len(pts) // 3]

    t11, e11, p11 = required(11)
    t21, e21, p21 = required(21)
    # every 11-point time is a 21-point time, with the same envelope height there
    assert np.interp(t11, t21, e21) == pytest.approx(e11, abs=1e-15)
    assert e11 == pytest.approx(4 * c * (t11 / T) * (1 - t11 / T), abs=1e-15)
    # the points rule: 1 cm from T/K after toe-off until T/(M-1) before the strike
    assert (p11[0], T - p11[-1]) == pytest.approx((T / 5, T / 10))
    assert (p21[0], T - p21[-1]) == pytest.approx((T / 10, T / 20))


def test_an_unknown_rule_is_refused():
    with pytest.raises(ValueError, match='swing_clearance_rule'):
        StepProblem(Anthropometry.from_subject(1.7, 65, '9link'),
                    SolveOptions(toe='passive', sequence='coincident', nodes_per_domain=5,
                                 swing_clearance_rule='nowhere'))
