"""The verdict on a run's bag: a bag that misses loop messages makes the run fail (``FAILED:``, the topic,
the steps, the recorder's loss count), metrics say ``complete`` and the steps covered; messages that do not
decode are skipped and counted, never a traceback."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hadamard_contact_ros.bag import BagWriter, open_bag
from hadamard_contact_ros.bag.reader import read_messages
from hadamard_contact_ros.bilateral import topics as T
from hadamard_contact_ros.bilateral.bag_io import run_from_bag, write_run_bag
from hadamard_contact_ros.bilateral.config import load_config, parse_overrides
from hadamard_contact_ros.bilateral.simulate import simulate
from hadamard_contact_ros.experiment import verdict
from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.lockstep.coverage import coverage, format_ranges, recorder_loss, step_ranges, warnings

GARBAGE = b'\x07\x07garbage, not CDR at all'
REPO = Path(__file__).resolve().parents[2]
TS_NS = 1_000_000


def test_step_ranges_and_their_text():
    assert step_ranges([9, 3, 4, 5, 5]) == [(3, 5), (9, 9)]
    assert format_ranges([(64, 66), (70, 70)]) == '64-66, 70'
    assert format_ranges([(k, k) for k in range(0, 20, 2)], limit=3) == '0, 2, 4, ... (7 more ranges)'


def test_coverage_lockstep_and_free_running():
    full = set(range(11))
    steps = {'/s': full - {4, 5, 6}, '/c': set(range(10)) - {2}}
    lock = coverage(steps, ['/s'], ['/c'], covered=2, expected=10)
    assert not lock.complete
    assert lock.missing == {'/s': [(4, 6)], '/c': [(2, 2)]}
    assert lock.as_dict()['missing_steps']['/s'] == {'count': 3, 'steps': '4-6'}
    # free-running: an answer missing is a step the plant held, not a loss; a state missing is a loss
    free = coverage({'/s': full, '/c': set(range(10)) - {2}}, ['/s'], ['/c'], covered=10, expected=10,
                    free_running=True)
    assert free.complete and free.held == {'/c': 1}
    assert not coverage(steps, ['/s'], ['/c'], covered=4, expected=10, free_running=True).complete
    # the expected length defaults to the last state recorded; a run recorded whole is complete
    assert coverage({'/s': full, '/c': set(range(10))}, ['/s'], ['/c'], covered=10).as_dict() == {
        'complete': True, 'steps_expected': 10, 'steps_covered': 10, 'timing': 'lockstep'}


def _stamp_step(bag, m) -> int | None:
    """The step of a stamped message; None for the others (/clock, /foot/parameters)."""
    header = getattr(bag.deserialize(m), 'header', None)
    return None if header is None else (header.stamp.sec * 1_000_000_000 + header.stamp.nanosec) // TS_NS


def copy_bag(src: Path, dst: Path, drop=lambda topic, step: False, garbage: dict[str, int] | None = None) -> Path:
    """``src`` rewritten to ``dst`` without the messages ``drop(topic, step)`` selects, with ``garbage[topic]``
    undecodable messages added on a topic (as a foreign publisher's bytes would be recorded)."""
    with open_bag(src) as bag, BagWriter(dst) as out:
        conns = {c.topic: out.add_connection(c.topic, c.msgtype, qos=bag.info.topics[c.topic].offered_qos_profiles)
                 for c in bag.connections}
        extra = dict(garbage or {})
        for m in bag.messages():
            if not drop(m.topic, _stamp_step(bag, m)):
                out.write(conns[m.topic], m.timestamp_ns, m.data)
            if extra.get(m.topic):
                out.write(conns[m.topic], m.timestamp_ns, GARBAGE)
                extra[m.topic] -= 1
    return dst


@pytest.fixture(scope='module')
def offline_bag(tmp_path_factory):
    cfg = load_config(None, parse_overrides(['**.duration=0.2']))
    run = simulate(cfg)
    return write_run_bag(run, tmp_path_factory.mktemp('offline') / 'bag'), run


def test_a_bag_with_gaps_is_incomplete_and_says_where(offline_bag, tmp_path):
    src, run = offline_bag
    n = run.steps
    bag = copy_bag(src, tmp_path / 'bag', lambda topic, k: (topic == T.MASTER_STATE and 64 <= k <= 66)
                   or (topic == T.SLAVE_COMMAND and k in (100, 150)))
    report: dict = {}
    got = run_from_bag(bag, report=report, steps=n)
    cov = report['coverage']
    assert cov['complete'] is False and cov['steps_expected'] == n and cov['steps_covered'] == 63 == got.steps
    assert cov['missing_steps'] == {T.MASTER_STATE: {'count': 3, 'steps': '64-66'},
                                    T.SLAVE_COMMAND: {'count': 2, 'steps': '100, 150'}}
    # the verdict: FAILED naming topics, steps and the recorder's loss (no recorder log here: said so)
    with pytest.raises(ExperimentError) as e:
        verdict.check(tmp_path, {**report, 'recorder_lost': 7})
    text = str(e.value)
    assert f'{T.MASTER_STATE} misses 3 steps (64-66)' in text and f'{T.SLAVE_COMMAND} misses 2 steps (100, 150)' in text
    assert 'reports 7 message(s) lost' in text and 'first 63 steps only, marked complete: false' in text
    # the whole bag is complete, and a run expected longer than recorded is not
    whole: dict = {}
    run_from_bag(src, report=whole, steps=n)
    assert whole['coverage']['complete'] is True and whole['coverage']['steps_covered'] == n
    verdict.check(tmp_path, whole)
    longer: dict = {}
    run_from_bag(src, report=longer, steps=n + 10)
    assert longer['coverage']['missing_steps'][T.MASTER_STATE] == {'count': 10, 'steps': f'{n + 1}-{n + 10}'}


def test_free_running_holds_missing_answers_but_not_missing_states(offline_bag, tmp_path):
    src, run = offline_bag
    held = copy_bag(src, tmp_path / 'held', lambda topic, k: topic == T.MASTER_COMMAND and 20 <= k < 30)
    report: dict = {}
    got = run_from_bag(held, hold=True, report=report, steps=run.steps)
    assert report['coverage']['complete'] is True and report['coverage']['held_steps'] == {T.MASTER_COMMAND: 10}
    assert got.steps == run.steps and np.all(got.cmd_m[20:30] == run.cmd_m[19])
    lost = copy_bag(src, tmp_path / 'lost', lambda topic, k: topic == T.SLAVE_STATE and k == 50)
    report = {}
    run_from_bag(lost, hold=True, report=report, steps=run.steps)
    assert report['coverage']['missing_steps'] == {T.SLAVE_STATE: {'count': 1, 'steps': '50'}}


def test_undecodable_messages_are_skipped_and_counted(offline_bag, tmp_path):
    src, run = offline_bag
    bag = copy_bag(src, tmp_path / 'bag', garbage={T.MASTER_COMMAND: 5, T.SLAVE_STATE: 2})
    report: dict = {}
    got = run_from_bag(bag, report=report, steps=run.steps)
    assert report['undecodable'] == {T.MASTER_COMMAND: 5, T.SLAVE_STATE: 2}
    assert report['coverage']['complete'] is True and got.steps == run.steps
    assert np.array_equal(got.cmd_m, run.cmd_m) and np.array_equal(got.x_s, run.x_s)
    lines = warnings(verdict.metrics_fields(report))
    assert lines == [f'7 message(s) in the bag do not decode (5 on {T.MASTER_COMMAND}, 2 on {T.SLAVE_STATE}): '
                     f'left out; something else published on the graph\'s topics']
    fields = verdict.metrics_fields(report)
    assert fields['undecodable'] == {T.MASTER_COMMAND: 5, T.SLAVE_STATE: 2} and fields['complete'] is True
    # read_messages keeps going past them too, and counts them
    skipped: dict[str, int] = {}
    n_all = sum(1 for _ in read_messages(src))
    assert sum(1 for _ in read_messages(bag, undecodable=skipped)) == n_all
    assert skipped == {T.MASTER_COMMAND: 5, T.SLAVE_STATE: 2}


def test_recorder_loss_is_read_from_its_last_line(tmp_path):
    log = tmp_path / 'bag_recorder.log'
    assert recorder_loss(log) is None
    log.write_text('[INFO] recording\nrecorded 5 messages on 2 topics to /x/bag (lost 1)\n'
                   'recorded 11003 messages on 11 topics to /x/bag (lost 3423)\n')
    assert recorder_loss(log) == 3423


def test_an_unreadable_bag_is_one_failed_line(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(ExperimentError, match='no metadata.yaml.*did not report closing the bag'):
        verdict.read_run('bilateral', tmp_path, lambda rep: run_from_bag(tmp_path / 'bag', report=rep))


@pytest.fixture(scope='module')
def foot_offline(tmp_path_factory):
    out = tmp_path_factory.mktemp('foot') / 'run'
    r = subprocess.run([sys.executable, '-m', 'hadamard_contact_ros.experiment.paddle_foot', '--offline', '--steps',
                        '1', '--no-figures', '--out', str(out)], cwd=REPO, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    return out


def test_foot_bag_with_a_gap_is_incomplete_and_analyze_says_so(foot_offline, tmp_path):
    from hadamard_contact_ros.foot import topics as F
    from hadamard_contact_ros.foot.bag_io import result_from_bag
    whole: dict = {}
    result_from_bag(foot_offline / 'bag', report=whole)
    n = whole['coverage']['steps_expected']
    assert whole['coverage']['complete'] is True and whole['coverage']['steps_covered'] == n > 1000
    run = tmp_path / 'run'
    run.mkdir()
    shutil.copy(foot_offline / 'params.yaml', run / 'params.yaml')   # says lockstep (the default)
    copy_bag(foot_offline / 'bag', run / 'bag', lambda topic, k: topic == F.COMMAND and k == 500,
             garbage={F.CORNER_GAPS: 3})
    report: dict = {}
    result_from_bag(run / 'bag', report=report, steps=n)
    assert report['coverage']['missing_steps'] == {F.COMMAND: {'count': 1, 'steps': '500'}}
    assert report['coverage']['steps_covered'] == 500 and report['undecodable'] == {F.CORNER_GAPS: 3}
    r = subprocess.run([sys.executable, '-m', 'hadamard_contact_ros.cli.analyze', str(run / 'bag')], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    warned = [line for line in r.stderr.splitlines() if line.startswith('analyze: warning: ')]
    assert len(warned) == 2, r.stderr
    assert f'3 message(s) in the bag do not decode (3 on {F.CORNER_GAPS})' in warned[0]
    assert f'incomplete run: {F.COMMAND} misses 1 steps (500); the metrics cover the first 500 of {n}' in warned[1]
    m = json.loads((run / 'metrics.json').read_text())
    assert m['complete'] is False and m['steps_covered'] == 500 and m['undecodable'] == {F.CORNER_GAPS: 3}


def test_the_period_is_not_taken_from_a_foreign_stamp(offline_bag, tmp_path):
    """A foreign state stamped before the run (negative) or off the grid leaves the period and the run alone."""
    src, run = offline_bag
    bag = tmp_path / 'bag'
    with open_bag(src) as old, BagWriter(bag) as out:
        conns = {c.topic: out.add_connection(c.topic, c.msgtype) for c in old.connections}
        for m in old.messages():
            out.write(conns[m.topic], m.timestamp_ns, m.data)
        from hadamard_contact_ros.bag import serialize
        for ns in (-4_408_000_000, -4_272_000_000, 592_333_333):
            out.write(conns[T.MASTER_STATE], 0, serialize(
                {'header': {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}}, 'name': [T.MASTER_JOINT],
                 'position': [1.0], 'velocity': [0.0], 'effort': [0.0]}, T.TYPES[T.MASTER_STATE]))
    report: dict = {}
    got = run_from_bag(bag, report=report, steps=run.steps)
    assert got.ts == run.ts and report['coverage']['complete'] and np.array_equal(got.x_m, run.x_m)


def test_a_bag_without_step_0_still_names_what_is_missing(offline_bag, tmp_path):
    src, run = offline_bag
    (tmp_path / 'logs').mkdir()
    copy_bag(src, tmp_path / 'bag', lambda topic, k: topic == T.SLAVE_STATE and k is not None and k < 40)
    with pytest.raises(ExperimentError) as e:
        verdict.read_run('bilateral', tmp_path, lambda rep: run_from_bag(tmp_path / 'bag', report=rep,
                                                                         steps=run.steps))
    text = str(e.value)
    assert 'states do not start at t = 0' in text and f'{T.SLAVE_STATE} misses 40 steps (0-39)' in text
    assert text.endswith('; no metrics written')
