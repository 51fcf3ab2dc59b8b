"""A bilateral run as bag messages, and back: the bridge between ``simulate``, the graph and the analysis.

:func:`run_messages` gives the messages the nodes publish for a run (same topics, types and fields; see
:mod:`.topics`), so an offline run writes a bag like the graph's. :func:`run_from_bag` reads any bag of the
bilateral graph into a :class:`BilateralRun`, keyed by header stamp (step), never by arrival order or
bag time; a step recorded twice (a re-sent state) must carry the same data, else it is an error.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.bag.metadata import make_qos
from hadamard_contact_ros.bag.reader import open_bag
from hadamard_contact_ros.bag.typestore import serialize
from hadamard_contact_ros.bag.writer import BagWriter
from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.bilateral.simulate import BilateralRun
from hadamard_contact_ros.lockstep.coverage import coverage
from hadamard_contact_ros.lockstep.grid import period_ns

LOOP_QOS = make_qos(depth=1000, durability='transient_local')
CLOCK_QOS = make_qos(depth=100)


def _stamp(ns: int) -> dict[str, int]:
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


def _joint_state(ns: int, names: Iterable[str], position: Iterable[float] = (), velocity: Iterable[float] = (),
                 effort: Iterable[float] = (), frame_id: str = '') -> dict[str, Any]:
    return {'header': {'stamp': _stamp(ns), 'frame_id': frame_id}, 'name': list(names),
            'position': [float(v) for v in position], 'velocity': [float(v) for v in velocity],
            'effort': [float(v) for v in effort]}


def _wrench(ns: int, frame_id: str, fx: float) -> dict[str, Any]:
    z = {'x': 0.0, 'y': 0.0, 'z': 0.0}
    return {'header': {'stamp': _stamp(ns), 'frame_id': frame_id},
            'wrench': {'force': {'x': float(fx), 'y': 0.0, 'z': 0.0}, 'torque': dict(z)}}


def run_messages(run: BilateralRun) -> Iterator[tuple[int, str, dict[str, Any]]]:
    """``(t_ns, topic, message dict)`` per step, in the graph's causal order."""
    ts_ns = period_ns(run.ts)
    n = run.steps
    for k in range(n + 1):
        ns = k * ts_ns
        yield ns, T.MASTER_STATE, _joint_state(ns, (T.MASTER_JOINT,), (run.x_m[k],), (run.v_m[k],),
                                               (run.applied_m[k],))
        yield ns, T.SLAVE_STATE, _joint_state(ns, (T.SLAVE_JOINT,), (run.x_s[k],), (run.v_s[k],),
                                              (run.applied_s[k],))
        yield ns, T.CLOCK_TOPIC, {'clock': _stamp(ns)}
        if k == n:
            break
        yield ns, T.MASTER_FORCE, _wrench(ns, T.MASTER_FRAME, run.f_h[k])
        yield ns, T.SLAVE_FORCE, _wrench(ns, T.SLAVE_FRAME, run.f_e[k])
        yield ns, T.MASTER_COMMAND, _joint_state(ns, (T.MASTER_JOINT,), effort=(run.cmd_m[k],))
        yield ns, T.SLAVE_COMMAND, _joint_state(ns, (T.SLAVE_JOINT,), effort=(run.cmd_s[k],))
        yield ns, T.MODES, _joint_state(ns, T.MODE_NAMES, (run.x_sum[k], run.x_diff[k]),
                                        (run.v_sum[k], run.v_diff[k]), (run.f_sum[k], run.f_diff[k]))
        yield ns, T.DISTURBANCE, _joint_state(ns, T.MODE_NAMES, effort=(run.dis_sum[k], run.dis_diff[k]))
        yield ns, T.EXTERNAL_ESTIMATE, _joint_state(ns, T.MODE_NAMES, effort=(run.ext_sum[k], run.ext_diff[k]))
        yield ns, T.SATURATION, _joint_state(ns, T.MODE_NAMES, effort=(run.ref_sum[k], run.ref_diff[k]))


def write_run_bag(run: BilateralRun, path: str | Path, storage: str = 'mcap') -> Path:
    """Write ``run`` as the graph would record it (bag time = simulated time)."""
    path = Path(path)
    with BagWriter(path, storage=storage) as bag:
        conns = {topic: bag.add_connection(topic, msgtype, qos=[CLOCK_QOS if topic == T.CLOCK_TOPIC else LOOP_QOS])
                 for topic, msgtype in T.TYPES.items()}
        for ns, topic, msg in run_messages(run):
            bag.write(conns[topic], ns, serialize(msg, T.TYPES[topic]))
    return path


# Which array of the run each recorded field goes to: topic -> [(field path, run attribute), ...].
_FIELDS: dict[str, list[tuple[str, int, str]]] = {
    T.MASTER_STATE: [('position', 0, 'x_m'), ('velocity', 0, 'v_m'), ('effort', 0, 'applied_m')],
    T.SLAVE_STATE: [('position', 0, 'x_s'), ('velocity', 0, 'v_s'), ('effort', 0, 'applied_s')],
    T.MASTER_FORCE: [('force_x', 0, 'f_h')],
    T.SLAVE_FORCE: [('force_x', 0, 'f_e')],
    T.MASTER_COMMAND: [('effort', 0, 'cmd_m')],
    T.SLAVE_COMMAND: [('effort', 0, 'cmd_s')],
    T.MODES: [('position', 0, 'x_sum'), ('position', 1, 'x_diff'), ('velocity', 0, 'v_sum'),
              ('velocity', 1, 'v_diff'), ('effort', 0, 'f_sum'), ('effort', 1, 'f_diff')],
    T.DISTURBANCE: [('effort', 0, 'dis_sum'), ('effort', 1, 'dis_diff')],
    T.EXTERNAL_ESTIMATE: [('effort', 0, 'ext_sum'), ('effort', 1, 'ext_diff')],
    T.SATURATION: [('effort', 0, 'ref_sum'), ('effort', 1, 'ref_diff')],
}


_PLAUSIBLE = 1e6  # the nodes' input check (hadamard_contact_ros.ros.messages.PLAUSIBLE)
_NAMES = {T.MASTER_STATE: [T.MASTER_JOINT], T.SLAVE_STATE: [T.SLAVE_JOINT], T.MASTER_COMMAND: [T.MASTER_JOINT],
          T.SLAVE_COMMAND: [T.SLAVE_JOINT]}


def _well_formed(topic: str, msg: Any) -> bool:
    """The checks every node applies to its inputs: names, lengths, finite and plausible values."""
    if topic in (T.MASTER_FORCE, T.SLAVE_FORCE):
        f, t = msg.wrench.force, msg.wrench.torque
        return all(-_PLAUSIBLE <= v <= _PLAUSIBLE for v in (f.x, f.y, f.z, t.x, t.y, t.z))
    names = list(_NAMES.get(topic, T.MODE_NAMES))
    if list(msg.name) != names:
        return False
    for field in {name for name, _, _ in _FIELDS[topic]}:
        arr = getattr(msg, field)
        if len(arr) != len(names) or not all(-_PLAUSIBLE <= v <= _PLAUSIBLE for v in arr):
            return False
    return True


def _values(msg: Any, fields: list[tuple[str, int, str]]) -> list[float]:
    out = []
    for name, i, _ in fields:
        out.append(float(msg.wrench.force.x) if name == 'force_x' else float(getattr(msg, name)[i]))
    return out


def _period(stamps: list[int], path: str | Path) -> float:
    """The sampling period of sorted state stamps [s]: the most common spacing of consecutive ones (a
    foreign message stamped off the grid or out of the run shifts a difference or two, never the mode)."""
    gaps = [b - a for a, b in zip(stamps, stamps[1:]) if b > a]
    if not gaps:
        raise BagError(f'{path}: fewer than two master states; nothing to analyse')
    return Counter(gaps).most_common(1)[0][0] / 1e9


def run_from_bag(path: str | Path, ts: float | None = None, accept: Callable[[str, Any], bool] | None = None,
                 hold: bool = False, conflicts: str = 'raise', report: dict[str, Any] | None = None,
                 steps: int | None = None) -> BilateralRun:
    """The run recorded in a bilateral bag (raises :class:`BagError` saying what is missing).

    ``accept(topic, msg) -> bool``, if given, selects the messages to use (e.g. to leave out what a test's
    fault injector published). Messages the nodes themselves would refuse (wrong names or lengths,
    non-finite or implausible values) are left out and counted in ``report['malformed']``. Two different
    messages with the same stamp on a topic raise :class:`BagError` (two runs in one bag?), or with
    ``conflicts='first'`` the first recorded is kept and the others counted in ``report['conflicts']``
    (a foreign publisher on the graph's topics: only DDS security keeps it out). ``hold`` is for
    free-running bags, where a step may have no answer (the plants held the previous one): every step with
    both states counts, and an answer missing at a step is the previous one (0 before the first).

    ``ts`` defaults to the most common spacing of the master's state stamps. A run that ended early (a node
    died) gives shorter arrays: states up to the last step recorded on both plants, the rest up to one step
    less.

    Whether that is the whole run goes to ``report['coverage']`` (:meth:`~..bag.coverage.Coverage.as_dict`:
    ``complete``, the steps covered, the steps missing per topic) for a run of ``steps`` steps (default: up
    to the last state recorded), lockstep or (``hold``) free-running. Messages that do not decode (garbage
    bytes on a topic) are skipped and counted per topic in ``report['undecodable']``.
    """
    per_topic: dict[str, dict[int, list[float]]] = {t: {} for t in _FIELDS}
    counts = report if report is not None else {}
    counts.update(malformed=0, conflicts=0, undecodable={})
    with open_bag(path) as bag:
        present = {c.topic for c in bag.connections}
        missing = [t for t in (T.MASTER_STATE, T.SLAVE_STATE) if t not in present]
        if missing:
            raise BagError(f'{path}: not a bilateral bag, no {", ".join(missing)}; record the bilateral graph '
                           f'(experiments/bilateral.sh) or pass another bag')
        for m, msg in bag.decoded(list(_FIELDS)):
            if accept is not None and not accept(m.topic, msg):
                continue
            if not _well_formed(m.topic, msg):
                counts['malformed'] += 1
                continue
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            vals = _values(msg, _FIELDS[m.topic])
            seen = per_topic[m.topic].setdefault(ns, vals)
            if seen != vals and conflicts == 'first':
                counts['conflicts'] += 1
            elif seen != vals:
                raise BagError(f'{path}: {m.topic} has two different messages stamped {ns} ns '
                               f'({seen} vs {vals}): two runs in one bag?')
        counts['undecodable'] = dict(bag.undecodable)
    if ts is None:
        ts = _period(sorted(ns for ns in per_topic[T.MASTER_STATE] if ns >= 0), path)
    ts_ns = period_ns(ts)

    def series(topic: str, count: int) -> np.ndarray:
        data = per_topic[topic]
        width = len(_FIELDS[topic])
        arr = np.full((count, width), np.nan)
        for ns, vals in data.items():
            k, rem = divmod(ns, ts_ns)
            if rem == 0 and 0 <= k < count:
                arr[k] = vals
        return arr

    def contiguous(topic: str) -> int:
        k = 0
        while k * ts_ns in per_topic[topic]:
            k += 1
        return k

    n_states = min(contiguous(T.MASTER_STATE), contiguous(T.SLAVE_STATE))
    on_grid = {t: {ns // ts_ns for ns in per_topic[t] if ns % ts_ns == 0} for t in _FIELDS if t in present}
    plants = [T.MASTER_STATE, T.SLAVE_STATE]
    answers = [t for t in on_grid if t not in plants]
    counts['coverage'] = coverage(on_grid, plants, answers, 0, steps, hold).as_dict()  # if nothing reads
    if n_states < 2:
        raise BagError(f'{path}: the plants\' states do not start at t = 0 with period {ts} s')
    answered = [contiguous(t) for t in (T.MASTER_FORCE, T.SLAVE_FORCE, T.MASTER_COMMAND, T.SLAVE_COMMAND)]
    n = n_states - 1 if hold else min([n_states - 1] + answered)
    counts['coverage'] = coverage(on_grid, plants, answers, n, steps, hold).as_dict()
    if n < 1 or (hold and not all(per_topic[t] for t in (T.MASTER_COMMAND, T.SLAVE_COMMAND))):
        raise BagError(f'{path}: no step was answered (no forces or commands recorded)')
    cols: dict[str, np.ndarray] = {}
    for topic, fields in _FIELDS.items():
        count = n + 1 if topic in (T.MASTER_STATE, T.SLAVE_STATE) else n
        arr = series(topic, count)
        if hold and topic not in (T.MASTER_STATE, T.SLAVE_STATE):
            last = np.zeros(arr.shape[1])
            for k in range(count):
                if np.isnan(arr[k]).all():
                    arr[k] = last
                else:
                    last = arr[k]
        for j, (_, _, attr) in enumerate(fields):
            cols[attr] = arr[:, j]
    return BilateralRun(ts=ts, t=np.arange(n + 1) * ts, **cols)
