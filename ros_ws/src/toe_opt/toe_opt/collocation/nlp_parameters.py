"""The step NLP's parameters: the subject (height, mass), the gait bounds (COM travel, step
time), the matched speed and the toe spring. Each is an NLP *parameter*, so changing it never
builds a new solver. A mixin of :class:`~toe_opt.collocation.transcription.StepProblem`.
Units: m, kg, s, m/s, N m/rad."""
from __future__ import annotations

import math

import numpy as np

from ..model.anthropometry import G, Anthropometry
from ..model.toe_models import SpringSetting, ToeJoint
from ..model.walker import Walker


class ParameterMixin:
    """Needs ``opt`` (SolveOptions) and ``_template`` (the Anthropometry built with)."""

    # ------------------------------------------------------------------ subject
    def overrides(self, params: Anthropometry) -> tuple:
        table = Anthropometry.from_subject(params.height_m, params.mass_kg, params.model)
        return tuple((k, v) for k, v in params.to_dict().items()
                     if k not in ('height_m', 'mass_kg') and getattr(table, k) != v)

    def set_subject(self, params: Anthropometry) -> None:
        """Switch to another subject of the same model (same overridden fields)."""
        if params.model != self._template.model or \
                self.overrides(params) != self.overrides(self._template):
            raise ValueError('set_subject: a different model or different overridden '
                             'parameters need a new StepProblem')
        self.p = params
        self.walker = Walker(params)
        mg = params.total_mass * G
        self.f_scale, self.u_scale = mg, 0.1 * mg      # numeric, for guesses

    @property
    def subject_values(self) -> np.ndarray:
        return np.array([self.p.height_m, self.p.mass_kg])

    @property
    def parameter_values(self) -> np.ndarray:
        """NLP parameters: [height m, mass kg, travel lo, travel hi m, step time lo, hi s,
        matched speed v m/s (NaN: not matched), then the toe model's (toe_models.ToeJoint)]."""
        if self.opt.speed_matched and not math.isfinite(self._speed[0]):
            raise ValueError('speed_matched: call match_speed(v) before solving')
        return self._parameters()

    def _parameters(self) -> np.ndarray:
        return np.concatenate([self.subject_values, self._gait,
                               np.nan_to_num(self._speed, nan=0.0), self._toe])

    def fix_stiffness(self, k_nm_per_rad: float | None = None) -> None:
        """Spring toe models: hold k at a value [N m/rad], or None for k free in [0, K_MAX].
        An NLP parameter: no new solver is built."""
        self.spring = SpringSetting.at(k_nm_per_rad)
        self._toe = ToeJoint.parameter_values(self.spring)

    def fix_gait(self, travel_m: float | None = None, step_time_s: float | None = None):
        """Hold the COM travel and / or the step time at a value (a cost-landscape point);
        None restores the options' bounds (travel >= min_travel_m, time <= max_step_time_s).
        Gait bounds are NLP parameters: no new solver is built."""
        L_lo, L_hi = (self.opt.min_travel_m, 10.0) if travel_m is None else (travel_m,) * 2
        T_lo, T_hi = (0.0, self.opt.max_step_time_s) if step_time_s is None \
            else (step_time_s,) * 2
        self._gait = np.array([L_lo, L_hi, T_lo, T_hi], float)
        self._speed = np.array([math.nan])

    def match_speed(self, speed_m_s: float, step_time_s: tuple = (0.3, 1.5),
                    travel_m: tuple = (0.2, 2.0)) -> None:
        """Hold the mean forward speed (COM travel / step time) at ``speed_m_s`` [m/s], with
        step time and travel free in wide bounds (s, m). Needs ``SolveOptions(speed_matched=
        True)``; the speed is an NLP parameter (no new solver per speed)."""
        if not self.opt.speed_matched:
            raise ValueError('match_speed needs SolveOptions(speed_matched=True)')
        if not (math.isfinite(speed_m_s) and 0.1 <= speed_m_s <= 3.0):
            raise ValueError(f'speed {speed_m_s!r} m/s: expected 0.1 to 3.0')
        self._gait = np.array([travel_m[0], travel_m[1], step_time_s[0], step_time_s[1]], float)
        self._speed = np.array([float(speed_m_s)])

    def gait_bounds(self) -> dict:
        """The travel [m] and step-time [s] bounds of the next solve."""
        L_lo, L_hi, T_lo, T_hi = (float(v) for v in self._gait)
        return {'travel_min_m': L_lo, 'travel_max_m': L_hi, 'step_time_min_s': T_lo,
                'step_time_max_s': T_hi}

    @property
    def speed_target(self) -> float | None:
        """The matched speed [m/s], None when the speed is free."""
        v = float(self._speed[0])
        return v if self.opt.speed_matched and math.isfinite(v) else None
