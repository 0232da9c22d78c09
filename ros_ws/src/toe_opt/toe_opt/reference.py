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
from .transcription import StepProblem

REFERENCE_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'data', 'reference')


def reference_path(model: str) -> str:
    return os.path.join(REFERENCE_DIR, f'{model}.json')


def load_reference(model: str) -> StepSolution | None:
    path = reference_path(model)
    return StepSolution.load(path) if os.path.exists(path) else None


def builtin_guess(pb: StepProblem) -> str:
    """Set the built-in initial guess on ``pb``; returns which one was used."""
    ref = load_reference(pb.p.model)
    if ref is None or ref.coord_names != list(pb.walker.coord_names):
        pb.interpolation_guess()
        return 'interpolation'
    pb.warm_start(ref.traj, ref.params)
    return 'reference'
