#!/usr/bin/env python3
"""Marker-only gait events against the force plates: ToeTune and gaitkit's methods.

Usage: python scripts/bench_events_accuracy.py [--json OUT] [--plot PNG] [--markdown]
       [--rates 60 100 120 200] [--steps 8] [--seeds N] [--methods zeni oconnor ...]
(after `source scripts/env.sh`).

Trials: the shared real walking trial (60 Hz markers, 600 Hz plates; the repository's copy if
../shared is absent) and synthetic trials of the 9-link optimal gait at each rate (8 steps,
0.5 mm marker noise). Reference: the force-plate heel strikes and toe-offs (20 N / 15 N, the
project's plate detector) inside the marker recording. Each method sees the markers only.
ToeTune runs `detect_events(markers, [])`. gaitkit (PyPI `gaitkit`, pinned in
requirements/python.txt) reads a C3D written from the same markers with Plug-in Gait labels
(heel HEE, toe TOE, ASIS ASI, sacrum SACR, knee KNE and ankle ANK where the trial has them:
the synthetic walker's joint centres; the real trial has no knee or ankle markers, so its
shank-cluster markers stand in, the upper for the knee and the lowest for the ankle). The
deep-learning methods (intellevent, deepevent) need network downloads and are not run.

Printed per trial, method and event type: events matched, the share within one marker frame,
the bias (mean signed error, marker minus plate), the median absolute error and every
per-event error [ms]. --json writes all of it; --markdown prints the README tables.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # noqa: E402 (beside it)
from gaitkit_methods import GAITKIT_METHODS, gaitkit_events, write_c3d  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EVENT_TYPES = ('heel_strike', 'toe_off')


def _real_trial():
    from gait_analysis.io.lab_data import read_mot, read_trc
    shared = os.path.join(ROOT, '..', 'shared', 'data', 'opensim_walk')
    base = shared if os.path.isdir(shared) else os.path.join(ROOT, 'tests', 'fixtures',
                                                             'opensim_walk')
    return (read_trc(os.path.join(base, 'subject01_walk1.trc')),
            read_mot(os.path.join(base, 'subject01_walk1_grf.mot')))


def _synthetic_trial(rate: float, steps: int, seed: int):
    from gait_analysis.events.synthetic import synthesize
    from toe_opt.model.gait_domains import domains_for
    from toe_opt.solutions.reference import load_reference
    from toe_opt.model.walker import Walker
    sol = load_reference('9link')
    rec = synthesize(sol, Walker(sol.params), [d.contacts for d in domains_for('9link')],
                     steps=steps, marker_rate_hz=rate, seed=seed, leg_markers=True)
    return rec.markers, rec.plates


def _plate_reference(markers, plates):
    from gait_analysis.events.offline import detect_events
    events, _ = detect_events(markers, plates)        # markers only assign plates to feet
    return [e for e in events if e.source == 'force_plate' and e.type in EVENT_TYPES
            and markers.t[0] < e.time_s < markers.t[-1]]


def _toetune_events(markers):
    from gait_analysis.events.offline import detect_events
    events, _ = detect_events(markers, [])
    return [e for e in events if e.source == 'markers']


def score(reference, events, frame_s: float) -> dict:
    """Per event type: matched, within one frame, bias, median |error|, every error [ms]."""
    from gait_analysis.events.offline import match_events
    out = {}
    for kind in EVENT_TYPES:
        ref = [e for e in reference if e.type == kind]
        n, hits, err = match_events(ref, events, frame_s)
        e_ms = [round(1e3 * v, 1) for v in err]
        out[kind] = {'n': n, 'matched': len(err), 'within_frame': hits,
                     'share_within_frame': hits / n if n else float('nan'),
                     'bias_ms': float(np.mean(e_ms)) if e_ms else float('nan'),
                     'median_abs_ms': float(np.median(np.abs(e_ms))) if e_ms else float('nan'),
                     'errors_ms': e_ms}
    return out


def seeds_for(rate: float, n: int) -> list[int]:
    """Noise seeds of the synthetic trials at one rate (the first is the tests' seed)."""
    return [int(rate) + 1000 * k for k in range(n)]


def run(rates, steps: int, methods, n_seeds: int = 1) -> dict:
    trials = [('real (shared trial)', *_real_trial())]
    trials += [(f'synthetic {r:g} Hz' + (f', seed {sd}' if n_seeds > 1 else ''),
                *_synthetic_trial(r, steps, sd)) for r in rates for sd in seeds_for(r, n_seeds)]
    result = {'trials': []}
    with tempfile.TemporaryDirectory() as tmp:
        for name, markers, plates in trials:
            ref = _plate_reference(markers, plates)
            frame = 1.0 / markers.rate_hz
            entry = {'trial': name, 'marker_rate_hz': round(markers.rate_hz, 2),
                     'frame_ms': round(1e3 * frame, 2), 'plate_events': len(ref),
                     'methods': {}}
            t0 = time.perf_counter()
            entry['methods']['toetune'] = score(ref, _toetune_events(markers), frame)
            entry['methods']['toetune']['seconds'] = round(time.perf_counter() - t0, 3)
            path = os.path.join(tmp, 'trial.c3d')
            write_c3d(path, markers)
            for m in methods:
                t0 = time.perf_counter()
                try:
                    ev = gaitkit_events(markers, m, path)
                except Exception as exc:                       # noqa: BLE001 - reported
                    entry['methods'][f'gaitkit:{m}'] = {'error': f'{type(exc).__name__}: '
                                                                 f'{str(exc)[:120]}'}
                    continue
                entry['methods'][f'gaitkit:{m}'] = score(ref, ev, frame)
                entry['methods'][f'gaitkit:{m}']['seconds'] = round(time.perf_counter() - t0, 3)
            result['trials'].append(entry)
            print(f'{name}: {len(ref)} plate events', file=sys.stderr, flush=True)
    return result


def _cell(s: dict) -> str:
    if s['n'] == 0:
        return '-'
    if not s['matched']:
        return f"0/{s['n']}, none found"
    miss = s['n'] - s['matched']
    return (f"{s['within_frame']}/{s['n']}, {s['bias_ms']:+.1f} ms"
            + (f", {miss} not found" if miss else ''))


def pooled(result: dict) -> list[dict]:
    """Trials with the same name before ', seed' pooled: counts summed, errors joined."""
    out: dict[str, dict] = {}
    for t in result['trials']:
        name = t['trial'].split(', seed')[0]
        p = out.setdefault(name, {'trial': name, 'frame_ms': t['frame_ms'], 'methods': {},
                                  'trials': 0})
        p['trials'] += 1
        for m, sc in t['methods'].items():
            if 'error' in sc:
                p['methods'][m] = sc
                continue
            pm = p['methods'].setdefault(m, {k: {'n': 0, 'matched': 0, 'within_frame': 0,
                                                 'errors_ms': []} for k in EVENT_TYPES})
            if 'error' in pm:
                continue
            for k in EVENT_TYPES:
                for f in ('n', 'matched', 'within_frame'):
                    pm[k][f] += sc[k][f]
                pm[k]['errors_ms'] += sc[k]['errors_ms']
    for p in out.values():
        for sc in p['methods'].values():
            for k in EVENT_TYPES:
                if k not in sc:
                    continue
                s = sc[k]
                e = s['errors_ms']
                s['share_within_frame'] = s['within_frame'] / s['n'] if s['n'] else float('nan')
                s['bias_ms'] = float(np.mean(e)) if e else float('nan')
                s['median_abs_ms'] = float(np.median(np.abs(e))) if e else float('nan')
    return list(out.values())


def markdown(result: dict) -> str:
    """README table: per trial (seeds pooled) and event, ToeTune and gaitkit's best method."""
    lines = ['| trial (frame) | event | ToeTune: in frame, bias | '
             'gaitkit, best method: in frame, bias |', '|---|---|---|---|']
    for t in pooled(result):
        for k, label in (('heel_strike', 'heel strike'), ('toe_off', 'toe-off')):
            s = t['methods']['toetune'][k]
            g = [(m, v[k]) for m, v in t['methods'].items()
                 if m != 'toetune' and 'error' not in v]
            cells = [_cell(s)]
            if g:
                m, b = max(g, key=lambda x: (x[1]['within_frame'], -abs(x[1]['bias_ms'])))
                cells.append(f"{m.split(':')[1]}: {_cell(b)}")
            else:
                cells.append('-')
            seeds = f", {t['trials']} trials" if t['trials'] > 1 else ''
            lines.append(f"| {t['trial']} ({t['frame_ms']:.3g} ms{seeds}) | {label} | "
                         + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def per_event_text(result: dict) -> str:
    """ToeTune's per-event errors [ms], every trial (README text)."""
    out = []
    for t in result['trials']:
        s = t['methods']['toetune']
        fmt = lambda v: ', '.join(f'{x:g}' for x in v) or 'none'   # noqa: E731
        out.append(f"{t['trial']}: heel strike {fmt(s['heel_strike']['errors_ms'])}; "
                   f"toe-off {fmt(s['toe_off']['errors_ms'])}")
    return '. '.join(out) + '.'


def plot(result: dict, path: str) -> None:
    """Error distributions (marker - plate) per pooled trial and event: ToeTune and gaitkit's
    best method for that row, the one-frame band shaded."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rows = pooled(result)
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.6 + 0.55 * len(rows)), sharey=True)
    for ax, (k, label) in zip(axes, (('heel_strike', 'heel strike'), ('toe_off', 'toe-off'))):
        for i, t in enumerate(rows):
            y = len(rows) - 1 - i
            f = t['frame_ms']
            ax.fill_betweenx([y - 0.4, y + 0.4], -f, f, color='0.9', lw=0)
            e = t['methods']['toetune'][k]['errors_ms']
            ax.plot(e, np.full(len(e), y + 0.12), '|', color='C0', ms=9, mew=1.5,
                    label='ToeTune' if i == 0 else None)
            g = [(m, v[k]) for m, v in t['methods'].items()
                 if m != 'toetune' and 'error' not in v]
            if g:
                m, b = max(g, key=lambda x: (x[1]['within_frame'], -abs(x[1]['bias_ms'])))
                ax.plot(b['errors_ms'], np.full(len(b['errors_ms']), y - 0.12), '|',
                        color='C3', ms=9, mew=1.5,
                        label="gaitkit's best method per row" if i == 0 else None)
        ax.axvline(0, color='k', lw=0.6)
        ax.set_xlim(-60, 60)
        ax.set_xlabel(f'{label}: marker - plate [ms] (grey: one marker frame)')
    axes[0].set_yticks(range(len(rows)))
    axes[0].set_yticklabels([t['trial'] for t in reversed(rows)])
    axes[0].legend(loc='lower left', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rates', type=float, nargs='+', default=[60.0, 100.0, 120.0, 200.0])
    ap.add_argument('--steps', type=int, default=8)
    ap.add_argument('--seeds', type=int, default=1,
                    help='synthetic trials per rate (noise seeds), pooled in --markdown')
    ap.add_argument('--methods', nargs='*', default=GAITKIT_METHODS)
    ap.add_argument('--json', help='write the full result here')
    ap.add_argument('--markdown', action='store_true', help='print the README tables')
    ap.add_argument('--plot', help='write the error-distribution figure (PNG) here')
    a = ap.parse_args(argv)
    import importlib.util
    if importlib.util.find_spec('gaitkit') is None:
        print('warning: gaitkit not installed (pip install gaitkit==1.5.0): ToeTune only',
              file=sys.stderr)
        a.methods = []
    res = run(a.rates, a.steps, a.methods, a.seeds)
    for t in res['trials']:
        print(f"\n{t['trial']}  ({t['plate_events']} plate events, frame {t['frame_ms']} ms)")
        print(f"  {'method':22s} {'event':12s} {'matched':>8s} {'in frame':>9s} "
              f"{'bias ms':>8s} {'med|e| ms':>9s}  errors ms")
        for m, sc in t['methods'].items():
            if 'error' in sc:
                print(f'  {m:22s} {sc["error"]}')
                continue
            for kind in EVENT_TYPES:
                s = sc[kind]
                print(f"  {m:22s} {kind:12s} {s['matched']:>3d}/{s['n']:<4d} "
                      f"{100 * s['share_within_frame']:>8.0f}% {s['bias_ms']:>8.1f} "
                      f"{s['median_abs_ms']:>9.1f}  {s['errors_ms']}")
    if a.markdown:
        print('\n' + markdown(res) + '\n\n' + per_event_text(res))
    if a.plot:
        plot(res, a.plot)
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
