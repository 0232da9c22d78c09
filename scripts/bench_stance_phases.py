#!/usr/bin/env python3
"""Heel-off, foot-flat and toe-joint-off from markers: accuracy offline and live.

Usage: python scripts/bench_stance_phases.py [--rates 60 100 120 200] [--seeds 5]
       [--gaits paper coincident ts-after-to] [--json OUT] [--plot PNG]
       (after `source scripts/env.sh`)

Synthetic trials: a shipped 9-link optimum per ``--gaits`` (``GAITS``: the paper's contact
sequence, default, and the passive-toe optima of two other sequences, whose heels rise
differently: in ``paper`` the heel creeps 1.2 mm in the 20 ms before the other heel strikes
and is then thrown up; in ``coincident`` it leaves the ground at that strike), 8 steps,
0.5 mm marker noise, each heel marker 3 cm behind and 3 cm above the heel contact point on
the foot (so it sits lower at heel strike than in flat foot and rises as the foot rotates
flat, as on real recordings), every marker off its point by a constant N(0, 5 mm) offset. Truth: heel-off when the heel leaves
the ground, foot-flat and toe-joint-off at the model's domain boundaries. Live events are
scored after each foot's first stance (its levels are learnt there) and up to
``LIVE_DECISION_S`` before the recording ends (a stream that stops cannot decide later), both
against the truth and against the offline events (``live-offline``: the live = offline check).

Real trial (the shared one, 60 Hz): per full stance between plate heel strike and toe-off,
the marker heel-off, its share of the stance, and the centre of pressure then, as a fraction
of the distance from the heel marker to the metatarsal-head markers along the foot
(horizontal). ``COP_FOREFOOT`` = 0.8 turns that into a second heel-off estimate; the value
was chosen on this same trial, the only one with plates here, so the agreement on it is a
consistency check, not a validation.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from gait_analysis.events.live import LEARN_S   # the live detectors' learning second

KINDS = ('heel_strike', 'foot_flat', 'heel_off', 'toe_joint_off', 'toe_off')
# a live event is scored only if the stream goes on this long after it [s]: foot-flat is
# decided at the end of its plateau window (stance_phases.PLATEAU_S = 0.1 s), and the
# causal filter lags by its group delay
LIVE_DECISION_S = 0.15
COP_FOREFOOT = 0.8
# gait name -> (toe model, contact sequence) of a shipped reference (toe_opt solutions.reference)
GAITS = {'paper': ('actuated', 'paper'), 'coincident': ('passive', 'coincident'),
         'ts-after-to': ('passive', 'ts-after-to')}


def _live(markers, delays: dict | None = None):
    """The live events of ``markers``; ``delays``: event type -> list, gets each event's
    decision delay [s] (the stamp of the frame that decided it minus the event's time),
    for events after the learning second (those inside it are decided where it ends)."""
    from gait_analysis.events.live import stream_markers
    out = stream_markers(markers, learn_s=LEARN_S)
    if delays is not None:
        for e, i in out:
            if e.time_s >= markers.t[0] + LEARN_S:
                delays.setdefault(e.type, []).append(float(markers.t[i]) - e.time_s)
    return [e for e, _ in out]


def _error(ref, events) -> float:
    """Signed error [s] of the event nearest ``ref`` of its side and type; NaN if there is
    none within 0.5 s (a different event)."""
    c = [e.time_s - ref.time_s for e in events if e.side == ref.side and e.type == ref.type]
    e = min(c, key=abs) if c else np.nan
    return e if abs(e) < 0.5 else np.nan


def synthetic(rates, n_seeds: int, gait: str = 'paper') -> list[dict]:
    from gait_analysis.events.offline import detect_events
    from gait_analysis.events.synthetic import synthesize
    from toe_opt.model.gait_domains import domains_for
    from toe_opt.model.walker import Walker
    from toe_opt.solutions.reference import load_reference
    toe, sequence = GAITS[gait]
    sol = load_reference('9link', toe, sequence)
    walker = Walker(sol.params)
    contacts = [d.contacts for d in domains_for('9link', sequence)]
    rows = []
    for rate in rates:
        errs = {(k, s): [] for k in KINDS for s in ('offline', 'live', 'live-offline')}
        delays = {}
        for k in range(n_seeds):
            rec = synthesize(sol, walker, contacts, steps=8, marker_rate_hz=rate,
                             seed=int(rate) + 1000 * k, heel_marker_m=(0.03, 0.03),
                             placement_m=0.005)
            found = {'offline': [e for e in detect_events(rec.markers, [])[0]
                                 if e.source == 'markers'], 'live': _live(rec.markers, delays)}
            second_hs = {s: sorted(e.time_s for e in rec.truth if e.side == s and
                                   e.type == 'heel_strike')[1] for s in ('left', 'right')}
            t_end = float(rec.markers.t[-1])

            def scored_live(e):
                return second_hs[e.side] <= e.time_s <= t_end - LIVE_DECISION_S

            for tr in rec.truth:
                if tr.type == 'heel_off' and tr.source_id != 'heel_lift':
                    continue                       # the lift, not the unloading
                for src, ev in found.items():
                    if src == 'live' and not scored_live(tr):
                        continue
                    errs[(tr.type, src)].append(_error(tr, ev))
            # live against offline: each offline event the live detector could decide
            for o in found['offline']:
                if scored_live(o):
                    errs[(o.type, 'live-offline')].append(_error(o, found['live']))
        frame = 1.0 / rate
        for (kind, src), v in errs.items():
            v = np.asarray(v, float)
            ok = np.isfinite(v)
            rows.append({'gait': gait, 'rate_hz': rate, 'event': kind, 'detector': src, 'n': len(v),
                         'found': int(ok.sum()),
                         'within_frame': float(np.mean(np.abs(v) <= frame)) if len(v) else 0,
                         'bias_ms': round(1e3 * float(np.mean(v[ok])), 2) if ok.any() else None,
                         'max_abs_ms': round(1e3 * float(np.max(np.abs(v[ok]))), 2)
                         if ok.any() else None})
            if src == 'live' and delays.get(kind):
                d = 1e3 * np.asarray(delays[kind])
                rows[-1]['decision_delay_ms'] = {'median': round(float(np.median(d)), 1),
                                                 'p95': round(float(np.percentile(d, 95)), 1)}
        print(f'synthetic {gait} {rate:g} Hz done', file=sys.stderr, flush=True)
    return rows


def real_trial():
    from gait_analysis.events.offline import detect_events
    from bench_events_accuracy import _real_trial
    markers, plates = _real_trial()
    events, _ = detect_events(markers, plates)
    live = _live(markers)
    out = []
    for plate in plates:
        fp = sorted((e for e in events if e.source == 'force_plate' and e.source_id ==
                     plate.name), key=lambda e: e.time_s)
        for a, b in zip(fp, fp[1:]):
            if a.type != 'heel_strike' or b.type != 'toe_off':
                continue
            side, S = a.side, a.side[0].upper()
            ho = [e for e in events if e.source == 'markers' and e.side == side and
                  e.type == 'heel_off' and a.time_s < e.time_s < b.time_s]
            lho = [e for e in live if e.side == side and e.type == 'heel_off' and
                   a.time_s < e.time_s < b.time_s]
            heel = markers.marker(f'{S}.Heel')
            mtp = 0.5 * (markers.marker(f'{S}.Toe.Lat') + markers.marker(f'{S}.Toe.Med'))
            tt = markers.t[(markers.t > a.time_s) & (markers.t < b.time_s)]
            frac = []
            for t in tt:
                i = int(np.searchsorted(markers.t, t))
                k = int(np.searchsorted(plate.t, t))
                u = mtp[i, :2] - heel[i, :2]
                frac.append(float((plate.cop[k, :2] - heel[i, :2]) @ u / (u @ u)))
            frac = np.asarray(frac)
            cross = np.flatnonzero(np.nan_to_num(frac, nan=-1) >= COP_FOREFOOT)
            t_cop = float(tt[cross[0]]) if len(cross) else None
            row = {'side': side, 'stance_s': [round(a.time_s, 3), round(b.time_s, 3)],
                   'heel_off_s': [round(e.time_s, 3) for e in ho],
                   'live_heel_off_s': [round(e.time_s, 3) for e in lho],
                   'cop_estimate_s': round(t_cop, 3) if t_cop else None}
            if ho:
                i = int(np.argmin(np.abs(tt - ho[0].time_s)))
                row['stance_percent'] = round(100 * (ho[0].time_s - a.time_s) /
                                              (b.time_s - a.time_s), 1)
                row['cop_fraction_at_heel_off'] = round(float(frac[i]), 2)
                if t_cop:
                    row['frames_from_cop_estimate'] = round((ho[0].time_s - t_cop) *
                                                            markers.rate_hz, 1)
            out.append(row)
    return markers, events, out


def plot(markers, events, path: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    style = {'heel_strike': ('k', 'HS'), 'foot_flat': ('g', 'FF'), 'heel_off': ('r', 'HO'),
             'toe_joint_off': ('m', 'TJO'), 'toe_off': ('b', 'TO')}
    fig, axs = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for ax, side in zip(axs, ('right', 'left')):
        S = side[0].upper()
        for name, lab in ((f'{S}.Heel', 'heel'), (f'{S}.Toe.Lat', 'MTP (Toe.Lat)'),
                          (f'{S}.Toe.Tip', 'toe tip')):
            ax.plot(markers.t, 1e3 * markers.marker(name)[:, 2], '.-', ms=3, label=lab)
        for e in events:
            if e.side == side and e.source == 'markers':
                c, lab = style[e.type]
                ax.axvline(e.time_s, color=c, lw=1)
                ax.text(e.time_s, 195, lab, color=c, fontsize=7, ha='center')
            elif e.side == side:
                ax.axvline(e.time_s, color=style[e.type][0], lw=1, ls=':')
        ax.set_ylim(0, 200)
        ax.set_ylabel(f'{side} height [mm]')
        ax.legend(loc='upper right', fontsize=8)
    axs[-1].set_xlabel('time [s]  (solid: markers; dotted: force plates)')
    fig.suptitle('Shared real trial: marker heights and every event')
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rates', type=float, nargs='+', default=[60, 100, 120, 200])
    ap.add_argument('--seeds', type=int, default=5)
    ap.add_argument('--gaits', nargs='+', choices=sorted(GAITS), default=['paper'],
                    help='shipped optima the synthetic trials are made from')
    ap.add_argument('--json')
    ap.add_argument('--plot')
    args = ap.parse_args(argv)
    rows = [r for g in args.gaits for r in synthetic(args.rates, args.seeds, g)]
    print('synthetic (markers only; truth from the model), within one frame / bias / max:')
    for r in rows:
        print(f"  {r['gait']:11s} {r['rate_hz']:5g} Hz {r['detector']:8s} {r['event']:14s} "
              f"{r['found']:3d}/{r['n']:<3d} found  {100 * r['within_frame']:5.1f} % "
              f"within a frame  bias {r['bias_ms']} ms  max {r['max_abs_ms']} ms"
              + (f"  decided after {r['decision_delay_ms']['median']} ms (p95 "
                 f"{r['decision_delay_ms']['p95']} ms)" if 'decision_delay_ms' in r else ''))
    markers, events, real = real_trial()
    print('real trial, per full stance (plates):')
    for r in real:
        print(f"  {r['side']:5s} stance {r['stance_s'][0]:.3f}-{r['stance_s'][1]:.3f} s: "
              f"heel-off {r['heel_off_s']} (live {r['live_heel_off_s']}) at "
              f"{r.get('stance_percent')} % of stance; CoP at "
              f"{r.get('cop_fraction_at_heel_off')} of heel->MTP; CoP estimate "
              f"{r['cop_estimate_s']} s ({r.get('frames_from_cop_estimate')} frames)")
    if args.json:
        with open(args.json, 'w') as f:
            json.dump({'synthetic': rows, 'real': real}, f, indent=1)
    if args.plot:
        plot(markers, events, args.plot)
        print(f'wrote {args.plot}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
