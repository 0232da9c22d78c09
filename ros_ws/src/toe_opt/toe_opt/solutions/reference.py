"""Shipped reference solutions (1.83 m / 80 kg, 11 points per domain) used as built-in guesses.

They are produced by ``scripts/make_reference.py`` from the generic interpolation guess only
(several step-length / step-time guesses, the lowest converged cost kept), so the built-in
guess is a cached result of the generic path, never hand-made. :func:`builtin_guess` warm-starts
a problem from the reference of its model: exactly when the mesh matches, resampled and scaled
to the subject otherwise; without a reference it falls back to the interpolation guess.
"""
from __future__ import annotations

import os
from dataclasses import replace

from .solution import StepSolution
from ..collocation.transcription import StepProblem
from ..model.toe_models import toe_locked

REFERENCE_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'data',
                             'reference')


def reference_path(model: str, toe: str = 'actuated', sequence: str = 'paper') -> str:
    """``<model>.json`` for the actuated toe (the paper's formulation), ``<model>-<toe>.json``
    for the spring toe models; ``-<sequence>`` added for a contact sequence other than the
    paper's."""
    name = model if toe == 'actuated' else f'{model}-{toe}'
    name += '' if sequence == 'paper' else f'-{sequence}'
    return os.path.join(REFERENCE_DIR, f'{name}.json')


def load_reference(model: str, toe: str = 'actuated',
                   sequence: str = 'paper') -> StepSolution | None:
    path = reference_path(model, toe, sequence)
    return StepSolution.load(path) if os.path.exists(path) else None


def sequence_reference(model: str, toe: str, sequence: str) -> StepSolution | None:
    """The reference of ``toe`` in ``sequence``, else that toe model's in the paper's
    sequence (a resequenced start), else None."""
    return load_reference(model, toe, sequence) or load_reference(model, toe)


def builtin_guess(pb: StepProblem) -> str:
    """Set the built-in initial guess on ``pb``: the reference of its toe model and contact
    sequence, else another toe model's in that sequence (passive, then actuated), else its
    toe model's in the paper's sequence (resequenced), else the actuated-toe reference
    (resampled), else the interpolation guess; returns which."""
    seq = pb.opt.sequence if pb.p.model == '9link' else 'paper'
    order = [(pb.opt.toe, seq), ('passive', seq), ('actuated', seq), (pb.opt.toe, 'paper'),
             ('actuated', 'paper')]
    ref = next((r for r in (load_reference(pb.p.model, toe, sq)
                            for toe, sq in dict.fromkeys(order)) if r is not None), None)
    if ref is None or ref.coord_names != list(pb.walker.coord_names):
        pb.interpolation_guess()
        return 'interpolation'
    start_from(pb, ref)
    return 'reference'


def start_from(pb: StepProblem, sol: StepSolution, dual: bool = True,
               nearby: bool = False) -> None:
    """Initial guess on ``pb`` from a solution of the same walker: a warm start when it has
    the same domains, else the resequenced guess (another contact sequence or a locked toe:
    its motion kept, forces mapped by contact point; always the 'primal' solver).
    ``dual``, ``nearby``: as :meth:`StepProblem.warm_start`."""
    if list(sol.domain_names) == [d.name for d in pb.domains] and \
            toe_locked(sol.options or {}) == pb.locked:
        pb.warm_start(sol.traj, sol.params, dual=dual, nearby=nearby)
    else:
        src = toes_flat(sol) if pb.locked and not toe_locked(sol.options or {}) else sol
        pb.resequenced_guess(src.traj, src.domain_names, src.params)


def toes_flat(sol: StepSolution) -> StepSolution:
    """A copy of ``sol`` with both toe joints at 0 (angle, rate, acceleration): the locked
    toe's start from a spring solution (the toe tip then sits where the locked toe puts it)."""
    rows = [i for i, n in enumerate(sol.coord_names) if n.endswith('_mtp')]
    tr = sol.traj
    arr = {}
    for key in ('q', 'dq', 'ddq'):
        arr[key] = [a.copy() for a in getattr(tr, key)]
        for a in arr[key]:
            a[rows] = 0.0
    traj = replace(tr, **arr, x=None, lam_g=None)
    return replace(sol, traj=traj)

