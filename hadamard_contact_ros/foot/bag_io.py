"""A paddle-foot run as bag messages, and back: the bridge between ``simulate``, the graph and the analysis.

:func:`result_messages` gives the messages the nodes publish for a run (same topics, types and fields; see
:mod:`.topics`), so an offline run writes a bag like the graph's. :func:`result_from_bag` reads any bag of
the paddle-foot graph into a :class:`~hadamard_contact_ros.foot.simulate.FootResult`, keyed by header stamp
(step), never by arrival order or bag time; a step recorded twice (a re-sent state) must carry the same
data, else it is an error. The walk, terrain and controller come from the ``/foot/parameters`` messages in
the bag (or, for a bag without them, from a ``params.yaml`` beside it).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from hadamard_contact_ros.bag.errors import BagError, MessageDecodeError
from hadamard_contact_ros.bag.metadata import make_qos
from hadamard_contact_ros.bag.reader import open_bag
from hadamard_contact_ros.bag.typestore import serialize
from hadamard_contact_ros.bag.writer import BagWriter
from hadamard_contact_ros.foot import topics as T
from hadamard_contact_ros.foot.config import (
    ANALYSIS,
    CONTROLLER,
    NODE_GROUPS,
    PLANT,
    config_of,
    flat_parameters,
    load_sections,
)
from hadamard_contact_ros.foot.params import FootSimConfig
from hadamard_contact_ros.foot.simulate import FootResult, result_from_measurements
from hadamard_contact_ros.lockstep.coverage import coverage, run_timing
from hadamard_contact_ros.lockstep.grid import period_ns
from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.ros import cdr
from hadamard_contact_ros.ros.messages import Rejected, read_joint_state

LOOP_QOS = make_qos(depth=1000, durability='transient_local')
LATCHED_QOS = make_qos(depth=10, durability='transient_local')
CLOCK_QOS = make_qos(depth=100)


def _stamp(ns: int) -> dict[str, int]:
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


def _joint_state(ns: int, names: Iterable[str], position: Iterable[float] = (), velocity: Iterable[float] = (),
                 effort: Iterable[float] = ()) -> dict[str, Any]:
    return {'header': {'stamp': _stamp(ns), 'frame_id': T.FRAME}, 'name': list(names),
            'position': [float(v) for v in position], 'velocity': [float(v) for v in velocity],
            'effort': [float(v) for v in effort]}


def node_parameters(cfg: FootSimConfig) -> dict[str, dict[str, Any]]:
    """What each node publishes on ``/foot/parameters`` for ``cfg``."""
    flat = flat_parameters(cfg)
    return {node: {k: v for k, v in flat.items() if k.split('.', 1)[0] in NODE_GROUPS[node]}
            for node in (PLANT, CONTROLLER)}


def applied_effort(r: FootResult) -> np.ndarray:
    """The effort ``paddle_foot_plant`` reports at each step: the previous command after its limits."""
    p = r.config.plant
    lim = np.array([p.heave_force_limit, p.roll_torque_limit, p.pitch_torque_limit])
    out = np.zeros_like(r.command)
    out[1:] = np.clip(r.command[:-1], -lim, lim)
    return out


def result_messages(r: FootResult) -> Iterator[tuple[int, str, dict[str, Any]]]:
    """``(t_ns, topic, message dict)`` per step, in the graph's causal order."""
    ts_ns = period_ns(r.config.plant.control_period)
    for node, values in node_parameters(r.config).items():
        yield 0, T.PARAMETERS, {'data': T.parameters_text(node, values)}
    applied = applied_effort(r)
    contact = r.force_modes[..., 0] > r.config.controller.contact_force
    n = len(r.t) - 1
    for k in range(n + 1):
        ns = k * ts_ns
        yield ns, T.JOINT_STATES, _joint_state(ns, T.JOINTS, r.q[k].ravel(), r.qd[k].ravel(), applied[k].ravel())
        yield ns, T.CORNER_GAPS, _joint_state(ns, T.CORNERS, position=r.gaps_measured[k].ravel())
        yield ns, T.CORNER_FORCES, _joint_state(ns, T.CORNERS, effort=r.forces_measured[k].ravel())
        yield ns, T.CLOCK_TOPIC, {'clock': _stamp(ns)}
        if k == n:
            break
        yield ns, T.COMMAND, _joint_state(ns, T.JOINTS, effort=r.command[k].ravel())
        yield ns, T.MODES, _joint_state(ns, T.MODE_NAMES, r.gap_modes[k].ravel(), r.control[k].ravel(),
                                        r.force_modes[k].ravel())
        yield ns, T.CONTROLLER_STATE, _joint_state(ns, T.FEET, r.situation[k], contact[k].astype(float),
                                                   r.load_ref[k])
        yield ns, T.SATURATION, _joint_state(ns, T.JOINTS, effort=r.command_reference[k].ravel())


def write_result_bag(r: FootResult, path: str | Path, storage: str = 'mcap') -> Path:
    """Write ``r`` as the graph would record it (bag time = simulated time)."""
    path = Path(path)
    qos = {T.CLOCK_TOPIC: CLOCK_QOS, T.PARAMETERS: LATCHED_QOS}
    with BagWriter(path, storage=storage) as bag:
        conns = {topic: bag.add_connection(topic, msgtype, qos=[qos.get(topic, LOOP_QOS)])
                 for topic, msgtype in T.TYPES.items()}
        for ns, topic, msg in result_messages(r):
            bag.write(conns[topic], ns, serialize(msg, T.TYPES[topic]))
    return path


# What the analysis reads from each stamped topic: the arrays it needs, as the nodes check them.
_READ = {topic: T.ARRAYS[topic] for topic in T.STAMPED}


def _values(topic: str, data: bytes) -> tuple[int, tuple[float, ...]]:
    """Stamp (ns) and the flat values of one recorded message; raises :class:`MessageDecodeError` for bytes
    that are no JointState, :class:`Rejected` for one the nodes refuse."""
    try:
        msg = cdr.decode_joint_state(data)
    except ValueError as e:
        raise MessageDecodeError(f'a {topic} message does not decode ({e})') from None
    pos, vel, eff = read_joint_state(msg, T.NAMES[topic], _READ[topic])
    vals = tuple(pos) if 'p' in _READ[topic] else ()
    vals += tuple(vel) if 'v' in _READ[topic] else ()
    vals += tuple(eff) if 'e' in _READ[topic] else ()
    s = msg.header.stamp
    return s.sec * 1_000_000_000 + s.nanosec, vals


def config_from_bag(path: str | Path, parameters: dict[str, dict[str, Any]]) -> FootSimConfig:
    """The run's configuration: the nodes' ``/foot/parameters``, else ``params.yaml`` beside the bag; the
    analysis thresholds (``metrics.*``) from that ``params.yaml`` where there is one."""
    side = Path(path).resolve().parent / 'params.yaml'
    sections = load_sections(side) if side.exists() else {}
    if parameters:
        missing = [n for n in (PLANT, CONTROLLER) if n not in parameters]
        if missing and not side.exists():
            raise BagError(f'{path}: no /foot/parameters from {", ".join(missing)} and no {side}')
        for node, values in parameters.items():
            sections[node] = {**sections.get(node, {}), **values}
    elif not side.exists():
        raise BagError(f'{path}: no /foot/parameters in the bag and no {side}: cannot tell which walk and terrain '
                       f'it holds')
    sections.setdefault(ANALYSIS, {})
    try:
        return config_of(sections)
    except ParameterError as e:
        raise BagError(f'{path}: the recorded parameters do not make a run: {e}') from None


def result_from_bag(path: str | Path, conflicts: str = 'raise', report: dict[str, Any] | None = None,
                    config: FootSimConfig | None = None, steps: int | None = None,
                    free_running: bool | None = None) -> FootResult:
    """The run recorded in a paddle-foot bag (raises :class:`BagError` saying what is missing).

    Messages the nodes themselves would refuse (wrong names or lengths, non-finite or implausible values)
    are left out and counted in ``report['malformed']``. Two different messages with the same stamp on a
    topic raise :class:`BagError`, or with ``conflicts='first'`` the first is kept and the others counted
    in ``report['conflicts']``. A run that ended early gives shorter arrays (states up to the last step
    recorded, answers up to one step less). The result has ``K+1`` states; the controller answers steps
    ``0..K-1``, so the last row of ``command`` (never sent) is NaN. A free-running run (answers that do
    not start at step 0, or with steps left out, e.g. while the controller was stopped) keeps every state;
    steps without an answer have NaN commands and the controller's codes of the step before.
    ``free_running`` says which the run was (None: the ``params.yaml`` of the run beside the bag says, else
    it is judged from the answers as above).

    Whether that is the whole run goes to ``report['coverage']`` (:meth:`~..bag.coverage.Coverage.as_dict`:
    ``complete``, the steps covered, the steps missing per topic) for a run of ``steps`` steps (default: up
    to the last state recorded). Messages that do not decode (garbage bytes on a topic) are skipped and
    counted per topic in ``report['undecodable']``.
    """
    counts = report if report is not None else {}
    counts.update(malformed=0, conflicts=0, parameter_changes=0, undecodable={})
    undecodable: dict[str, int] = counts['undecodable']
    per_topic: dict[str, dict[int, tuple[float, ...]]] = {t: {} for t in T.STAMPED}
    parameters: dict[str, dict[str, Any]] = {}
    with open_bag(path) as bag:
        present = {c.topic for c in bag.connections}
        if T.JOINT_STATES not in present:
            raise BagError(f'{path}: not a paddle-foot bag, no {T.JOINT_STATES}; record the paddle-foot graph '
                           f'(experiments/paddle_foot.sh) or pass another bag')
        for m in bag.messages([*T.STAMPED, T.PARAMETERS]):
            if m.topic == T.PARAMETERS:
                try:
                    text = bag.deserialize(m).data
                except MessageDecodeError:
                    undecodable[m.topic] = undecodable.get(m.topic, 0) + 1
                    continue
                try:
                    doc = json.loads(text)
                    node, values, from_step = doc['node'], doc['parameters'], doc.get('from_step', 0)
                except (ValueError, KeyError, TypeError, AttributeError):
                    counts['malformed'] += 1
                    continue
                if node in parameters or from_step:
                    counts['parameter_changes'] += 1
                else:
                    parameters[node] = values
                continue
            try:
                ns, vals = _values(m.topic, bytes(m.data))
            except MessageDecodeError:
                undecodable[m.topic] = undecodable.get(m.topic, 0) + 1
                continue
            except Rejected:
                counts['malformed'] += 1
                continue
            seen = per_topic[m.topic].setdefault(ns, vals)
            if seen != vals and conflicts == 'first':
                counts['conflicts'] += 1
            elif seen != vals:
                raise BagError(f'{path}: {m.topic} has two different messages stamped {ns} ns: two runs in one bag?')
    cfg = config or config_from_bag(path, parameters)
    ts_ns = period_ns(cfg.plant.control_period)

    def contiguous(topic: str) -> int:
        k = 0
        while k * ts_ns in per_topic[topic]:
            k += 1
        return k

    n_states = min(contiguous(t) for t in T.PLANT_TOPICS)
    # /foot/saturation came later than the other answers: a bag without it still reads (no reference then)
    with_reference = T.SATURATION in present
    answers = [t for t in T.CONTROLLER_TOPICS if with_reference or t != T.SATURATION]
    n_answers = min(contiguous(t) for t in answers)
    # Lockstep, the answers are those of steps 0..m-1. Free-running, the controller answers the states it
    # gets from its first one on (not necessarily step 0) and none while it is stopped: then every state
    # counts, and a step without an answer has NaN commands, the controller's codes held from before.
    if free_running is None and run_timing(path, PLANT) is not None:
        free_running = run_timing(path, PLANT) == 'free_running'
    free = any(ns > n_answers * ts_ns for t in answers for ns in per_topic[t]) if free_running is None \
        else free_running
    n = n_states - 1 if free else min(n_states - 1, n_answers)
    on_grid = {t: {ns // ts_ns for ns in per_topic[t] if ns % ts_ns == 0} for t in (*T.PLANT_TOPICS, *answers)}
    counts['coverage'] = coverage(on_grid, T.PLANT_TOPICS, answers, max(n, 0), steps, free).as_dict()
    if n_states < 2:
        raise BagError(f'{path}: the plant\'s states do not start at t = 0 with period {cfg.plant.control_period} s')
    if n < 1 or not any(per_topic[T.COMMAND]):
        raise BagError(f'{path}: no step was answered (no commands recorded)')

    def table(topic: str, count: int) -> np.ndarray:
        data = per_topic[topic]
        missing = (math.nan,) * (len(T.NAMES[topic]) * len(_READ[topic]))
        return np.array([data.get(k * ts_ns, missing) for k in range(count)], dtype=float)

    js = table(T.JOINT_STATES, n + 1)          # position 6, velocity 6, effort 6
    q, qd = js[:, 0:6].reshape(-1, 2, 3), js[:, 6:12].reshape(-1, 2, 3)
    gaps = table(T.CORNER_GAPS, n + 1).reshape(-1, 2, 4)
    forces = table(T.CORNER_FORCES, n + 1).reshape(-1, 2, 4)
    command = table(T.COMMAND, n + 1).reshape(-1, 2, 3)
    command[n] = np.nan                        # the last state is never answered
    modes = _held(table(T.MODES, n + 1))       # gap modes 8, control 8, force modes 8
    control = modes[:, 8:16].reshape(-1, 2, 4).astype(np.int8)
    cs = _held(table(T.CONTROLLER_STATE, n + 1))   # situation 2, contact 2, load 2
    situation = cs[:, 0:2].astype(np.int8)
    load_ref = cs[:, 4:6]
    reference = None
    if with_reference:
        reference = table(T.SATURATION, n + 1).reshape(-1, 2, 3)
        reference[n] = np.nan
    return result_from_measurements(cfg, q, qd, gaps, forces, command, control, situation, load_ref, reference)


def _held(rows: np.ndarray) -> np.ndarray:
    """Rows that are NaN (no message for that step) take the row before (zeros before the first)."""
    out = np.empty_like(rows)
    last = np.zeros(rows.shape[1])
    for k, row in enumerate(rows):
        if not np.isnan(row).all():
            last = row
        out[k] = last
    return out


def recorded_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """Every recorded sample by topic and field, ``{'/foot/joint_states.position': (K+1, 6), ...}``, for
    comparisons sample by sample (a step recorded twice counts once; it must be identical)."""
    per_topic: dict[str, dict[int, tuple[float, ...]]] = {t: {} for t in T.STAMPED}
    with open_bag(path) as bag:
        for m in bag.messages(list(T.STAMPED)):
            ns, vals = _values(m.topic, bytes(m.data))
            if per_topic[m.topic].setdefault(ns, vals) != vals:
                raise BagError(f'{path}: {m.topic} has two different messages stamped {ns} ns')
    out = {}
    for topic, data in per_topic.items():
        arr = np.array([data[ns] for ns in sorted(data)], dtype=float)
        width = len(T.NAMES[topic])
        for i, field in enumerate(f for key, f in (('p', 'position'), ('v', 'velocity'), ('e', 'effort'))
                                  if key in _READ[topic]):
            out[f'{topic}.{field}'] = arr[:, i * width:(i + 1) * width]
    return out
