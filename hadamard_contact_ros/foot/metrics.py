"""Landing and run metrics of a walk, from a :class:`~hadamard_contact_ros.foot.simulate.FootResult`.

All metrics use the true gaps and ground forces of the plant (not the sensor readings). Per landing ``j``
(foot ``f``, planned touchdown ``t_td``), with touchdown the first sample from the second half of the swing on
whose total corner force exceeds ``touch_force``, and the stance window running from touchdown to the planned
touchdown of the next landing (when this foot starts to unload):

* ``peak_force_bw``: largest total vertical ground force in the window over body weight ``M g`` (it includes
  the static load, about 1.05 with the foot's weight); ``impact_force_bw``: the same over the first
  ``impact_window`` after touchdown only (the touchdown transient itself);
* ``max_corner_force``: largest single corner force [N];
* ``liftoffs``: corner contact -> no-contact transitions in the window (contact: force above
  ``corner_contact_force``) that last ``liftoff_time`` or more; shorter ones are ``contact_chatter``;
* ``cop_excursion``: largest ``max(|cop_x|/a, |cop_y|/b)`` while the total force is above ``cop_min_load``
  body weights (1.0 = at the sole's edge);
* ``tipped``: the pressure centre sat at the edge (excursion >= ``tip_excursion``) for ``tip_time`` or more;
* ``alignment_error``: sole-to-ground angle ``hypot(g_lr / b, g_id / a)`` [rad] ``align_delay`` after
  touchdown (from the gap modes; for a twisted ground this is the best-fit plane);
* ``settling_roll``, ``settling_pitch``: time after touchdown until the roll / pitch force mode stays
  within ``settle_band`` body weights of its final value (mean over the last 50 ms of the window) [s];
* ``support_error``: RMS of ``(F_total - load_plan - m g) / M g`` over the single-support part of the window;
* ``diverged``: a non-finite state, an angle beyond 1 rad or a force above ``diverge_force`` body weights.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hadamard_contact_ros.foot.geometry import cop_excursion
from hadamard_contact_ros.foot.params import FootMetricsParams
from hadamard_contact_ros.foot.walking import WalkingPattern


def _settling_time(x: np.ndarray, band: float, ts: float, n_final: int) -> float:
    final = float(np.mean(x[-n_final:]))
    outside = np.nonzero(np.abs(x - final) > band)[0]
    return 0.0 if outside.size == 0 else float((outside[-1] + 1) * ts)


def _liftoffs(contact: np.ndarray, min_samples: int) -> tuple[int, int]:
    """Corner contact -> no-contact transitions (per corner, axis 1) in a window: ``(liftoffs, chatter)``.

    A lift-off is a loss of contact that lasts ``min_samples`` or more (or until the window ends); shorter
    ones are contact chatter (a touchdown settling within a few ms, micrometres), counted separately."""
    lift, chat = 0, 0
    n = contact.shape[0]
    for i in range(contact.shape[1]):
        c = contact[:, i]
        starts = np.nonzero(c[:-1] & ~c[1:])[0] + 1
        for s in starts:
            back = np.nonzero(c[s:])[0]
            length = n - s if back.size == 0 else int(back[0])
            if length >= min_samples or back.size == 0:
                lift += 1
            else:
                chat += 1
    return lift, chat


def _diverged(r: Any, mp: FootMetricsParams, sl: slice | None = None) -> bool:
    sl = sl or slice(None)
    q, f = r.q[sl], r.forces[sl]
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(f)) and np.all(np.isfinite(r.qd[sl]))):
        return True
    return bool(np.any(np.abs(q[..., 1:]) > 1.0) or np.any(f.sum(axis=-1) > mp.diverge_force * r.body_weight))


def landing_metrics(r: Any, params: FootMetricsParams | None = None) -> list[dict[str, Any]]:
    mp = params or r.config.metrics
    cfg = r.config
    ts = cfg.plant.control_period
    pattern = WalkingPattern(cfg.walking)
    bw = r.body_weight
    a, b = cfg.plant.half_length, cfg.plant.half_width
    foot_weight = cfg.plant.foot_mass * cfg.plant.gravity
    n_ds = int(round(cfg.walking.double_support / ts))
    fm_all, gm_all = r.true_force_modes, r.true_gap_modes     # metrics judge the truth, not the sensors
    out = []
    for j, f, t_td in r.landings:
        k_search = int(round((pattern.t_liftoff(j - 2) + 0.5 * cfg.walking.single_support) / ts))
        k_end = min(int(round(pattern.t_touchdown(j + 1) / ts)), len(r.t) - 1)
        total = fm_all[:, f, 0]
        hits = np.nonzero(total[k_search:k_end] > mp.touch_force)[0]
        rec: dict[str, Any] = {'landing': j, 'foot': f, 'patch': r.patches[j].kind if j < len(r.patches)
                               else 'flat', 't_planned': t_td}
        if hits.size == 0:
            rec.update(touched=False, diverged=_diverged(r, mp, slice(k_search, k_end)))
            out.append(rec)
            continue
        k0 = k_search + int(hits[0])
        sl = slice(k0, k_end)
        forces = r.forces[sl, f]
        tot = total[sl]
        contact = forces > mp.corner_contact_force
        liftoffs, chatter = _liftoffs(contact, int(round(mp.liftoff_time / ts)))
        loaded = tot > mp.cop_min_load * bw
        exc = cop_excursion(forces[loaded]) if np.any(loaded) else np.array([math.nan])
        at_edge = float(np.sum(exc >= mp.tip_excursion) * ts)
        k_al = min(k0 + int(round(mp.align_delay / ts)), len(r.t) - 1)
        gm = gm_all[k_al, f]
        n_final = max(1, int(round(0.05 / ts)))
        band = mp.settle_band * bw
        ss = slice(min(k0 + n_ds, k_end - 1), k_end)
        support = (total[ss] - r.plan_load[ss, f] - foot_weight) / bw
        rec.update(
            touched=True,
            t_touch=float(r.t[k0]),
            touch_delay=float(r.t[k0] - t_td),
            peak_force_bw=float(np.max(tot) / bw),
            impact_force_bw=float(np.max(tot[:max(1, int(round(mp.impact_window / ts)))]) / bw),
            max_corner_force=float(np.max(forces)),
            liftoffs=liftoffs,
            contact_chatter=chatter,
            cop_excursion=float(np.nanmax(exc)),
            edge_time=at_edge,
            tipped=bool(at_edge >= mp.tip_time),
            alignment_error=float(math.hypot(gm[1] / b, gm[2] / a)),
            settling_roll=_settling_time(fm_all[sl, f, 1], band, ts, n_final),
            settling_pitch=_settling_time(fm_all[sl, f, 2], band, ts, n_final),
            support_error=float(np.sqrt(np.mean(support**2))),
            twist_gap=float(np.mean(gm_all[ss, f, 3])),
            twist_force=float(np.mean(fm_all[ss, f, 3])),
            diverged=_diverged(r, mp, sl),
        )
        out.append(rec)
    return out


def run_metrics(r: Any, params: FootMetricsParams | None = None) -> dict[str, Any]:
    """Per-landing records plus the run summary (worst case over landings)."""
    mp = params or r.config.metrics
    lands = landing_metrics(r, mp)
    touched = [x for x in lands if x['touched']]

    def worst(key: str) -> float:
        vals = [x[key] for x in touched if not math.isnan(x[key])]
        return float(max(vals)) if vals else math.nan

    summary = {
        'icem': r.config.controller.icem,
        'terrain': r.config.terrain.terrain,
        'seed': r.config.terrain.seed,
        'landings': len(lands),
        'missed_landings': len(lands) - len(touched),
        'peak_force_bw': worst('peak_force_bw'),
        'impact_force_bw': worst('impact_force_bw'),
        'mean_peak_force_bw': float(np.mean([x['peak_force_bw'] for x in touched])) if touched else math.nan,
        'max_corner_force': worst('max_corner_force'),
        'liftoffs': int(sum(x['liftoffs'] for x in touched)),
        'contact_chatter': int(sum(x['contact_chatter'] for x in touched)),
        'cop_excursion': worst('cop_excursion'),
        'tipped': int(sum(x['tipped'] for x in touched)),
        'alignment_error': worst('alignment_error'),
        'settling_roll': worst('settling_roll'),
        'settling_pitch': worst('settling_pitch'),
        'support_error': worst('support_error'),
        'diverged': bool(_diverged(r, mp)),
    }
    return {'summary': summary, 'per_landing': lands}


def jsonable(obj: Any) -> Any:
    """NaN and infinities to None, numpy scalars to Python: strict JSON."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
