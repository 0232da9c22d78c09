"""Shipped reference solutions (1.83 m / 80 kg, 11 points per domain) used as built-in guesses.

They are produced by ``scripts/make_reference.py`` from the generic interpolation guess only
(several step-length / step-time guesses, the lowest converged cost kept), so the built-in
guess is a cached result of the generic path, never hand-made. :func:`builtin_guess` warm-starts
a problem from the reference of its model: exactly when the mesh matches, resampled and scaled
to the subject otherwise; without a reference it falls back to the interpolation guess.
"""
from __future__ import annotations

import os

from .solution import StepSolution
from ..collocation.transcription import StepProblem

REFERENCE_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'data',
                             'reference')


def reference_path(model: str, toe: str = 'actuated') -> str:
    """``<model>.json`` for the actuated toe (the paper's formulation), ``<model>-<toe>.json``
    for the spring toe models."""
    name = model if toe == 'actuated' else f'{model}-{toe}'
    return os.path.join(REFERENCE_DIR, f'{name}.json')


def load_reference(model: str, toe: str = 'actuated') -> StepSolution | None:
    path = reference_path(model, toe)
    return StepSolution.load(path) if os.path.exists(path) else None


def builtin_guess(pb: StepProblem) -> str:
    """Set the built-in initial guess on ``pb``: the reference of its toe model, else the
    actuated-toe reference (resampled), else the interpolation guess; returns which."""
    ref = load_reference(pb.p.model, pb.opt.toe) or load_reference(pb.p.model)
    if ref is None or ref.coord_names != list(pb.walker.coord_names):
        pb.interpolation_guess()
        return 'interpolation'
    pb.warm_start(ref.traj, ref.params)
    return 'reference'
