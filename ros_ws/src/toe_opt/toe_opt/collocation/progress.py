"""IPOPT iteration callback: progress lines and cancellation of a running solve."""
from __future__ import annotations

import casadi as ca
import numpy as np


class IterationCallback(ca.Callback):
    """IPOPT iteration callback: forwards (iteration, cost, primal infeasibility) to a Python
    function that may return True to stop the solve (cancellation)."""

    def __init__(self, nx: int, ng: int, np_: int):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_ = nx, ng, np_
        self.target = None
        self.bounds = (np.zeros(ng), np.zeros(ng))
        self.iteration = -1
        self.construct('toe_step_progress', {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return 'ret'

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        size = {'f': 1, 'x': self.nx, 'lam_x': self.nx, 'g': self.ng, 'lam_g': self.ng,
                'lam_p': self.np_}.get(n, 0)
        return ca.Sparsity.dense(size, 1) if size else ca.Sparsity(0, 0)

    def eval(self, arg):
        self.iteration += 1
        stop = False
        if self.target is not None:
            names = ca.nlpsol_out()
            g = np.array(arg[names.index('g')]).ravel()
            lbg, ubg = self.bounds
            inf = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg])))
            stop = bool(self.target(self.iteration, float(arg[names.index('f')]), inf))
        return [1 if stop else 0]
