"""The lockstep protocol core (docs/design.md, "The lockstep protocol"): StepBarrier on the plant side, Responder on the
controller/environment side. Everything is keyed by step index, never by arrival order."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.lockstep import Offer, Responder, StepBarrier

# --- StepBarrier -----------------------------------------------------------------------------------------


def test_barrier_verdicts_and_completion():
    b = StepBarrier(['command', 'external'], step=3)
    assert not b.complete and b.missing() == ['command', 'external']
    assert b.offer('command', 3, 1.5) is Offer.ACCEPTED
    assert not b.complete and b.missing() == ['external']
    assert b.offer('command', 3, 9.9) is Offer.DUPLICATE  # a re-publish: the first value stays
    assert b.offer('command', 2, 0.0) is Offer.STALE
    assert b.offer('external', 4, 0.0) is Offer.FUTURE
    assert b.offer('clock', 3, 0.0) is Offer.UNKNOWN
    assert not b.complete  # none of the refused offers counts
    assert b.offer('external', 3, -2.0) is Offer.ACCEPTED
    assert b.complete and b.missing() == []
    assert b.values() == {'command': 1.5, 'external': -2.0}
    assert b.counts == {Offer.ACCEPTED: 2, Offer.DUPLICATE: 1, Offer.STALE: 1, Offer.FUTURE: 1, Offer.UNKNOWN: 1,
                        Offer.EARLY: 0}
    b.advance()
    assert b.step == 4 and not b.complete and b.missing() == ['command', 'external'] and b.values() == {}
    assert b.offer('command', 3, 1.5) is Offer.STALE  # the step just passed is stale now
    assert b.offer('external', 4, 0.0) is Offer.EARLY  # refused as future before: never this step's input
    assert b.offer('command', 4, 0.0) is Offer.ACCEPTED


def test_barrier_values_is_a_copy():
    b = StepBarrier(['a'])
    b.offer('a', 0, 1)
    b.values()['a'] = 2
    assert b.values() == {'a': 1}


def test_barrier_with_no_inputs_is_complete():
    assert StepBarrier([]).complete


# --- Responder -------------------------------------------------------------------------------------------


class Recorder:
    """A compute function that records its calls and answers with the sum of its inputs and the step."""

    def __init__(self):
        self.calls = []

    def __call__(self, k, inputs):
        self.calls.append((k, dict(inputs)))
        return ('answer', k, tuple(sorted(inputs.items())))


def test_responder_answers_once_all_inputs_are_in():
    rec = Recorder()
    r = Responder(['master', 'slave'], rec, stateful=True)
    assert r.offer('master', 0, 'm0') == (Offer.ACCEPTED, [])
    assert r.waiting_for() == {0: ['slave']}
    verdict, answers = r.offer('slave', 0, 's0')
    assert verdict is Offer.ACCEPTED
    assert answers == [(0, ('answer', 0, (('master', 'm0'), ('slave', 's0'))))]
    assert rec.calls == [(0, {'master': 'm0', 'slave': 's0'})]
    assert r.answered == 1 and r.next_step == 1 and r.waiting_for() == {}


def test_responder_republishes_cached_answer_for_a_resent_input():
    rec = Recorder()
    r = Responder(['master', 'slave'], rec, stateful=True)
    r.offer('master', 0, 'm0')
    _, first = r.offer('slave', 0, 's0')
    for name in ('master', 'slave'):
        verdict, again = r.offer(name, 0, 'resent')
        assert verdict is Offer.DUPLICATE and again == first
    assert len(rec.calls) == 1 and r.answered == 1
    assert r.offer('unknown', 0, 1) == (Offer.UNKNOWN, [])


def test_responder_duplicate_input_of_a_pending_step():
    rec = Recorder()
    r = Responder(['master', 'slave'], rec, stateful=False)
    r.offer('master', 5, 'first')
    assert r.offer('master', 5, 'second') == (Offer.DUPLICATE, [])
    _, answers = r.offer('slave', 5, 's')
    assert rec.calls == [(5, {'master': 'first', 'slave': 's'})] and answers[0][0] == 5


def test_stateful_responder_refuses_a_skipped_step():
    rec = Recorder()
    r = Responder(['master'], rec, stateful=True)
    assert r.offer('master', 1, 'm1') == (Offer.FUTURE, [])  # step 0 was never answered
    assert r.offer('master', 0, 'm0')[0] is Offer.ACCEPTED
    assert r.offer('master', 2, 'm2') == (Offer.FUTURE, [])  # skips step 1
    assert r.offer('master', 1, 'm1')[0] is Offer.ACCEPTED
    assert [k for k, _ in rec.calls] == [0, 1]
    assert r.counts[Offer.FUTURE] == 2


def test_stateful_responder_first_step_and_stale_after_cache():
    rec = Recorder()
    r = Responder(['x'], rec, stateful=True, cache=2, first_step=10)
    assert r.offer('x', 9, 0) == (Offer.STALE, [])
    for k in range(10, 14):
        assert r.offer('x', k, k)[0] is Offer.ACCEPTED
    assert r.offer('x', 13, 0)[0] is Offer.DUPLICATE  # still cached
    assert r.offer('x', 10, 0) == (Offer.STALE, [])  # evicted from the cache of 2: never recomputed
    assert [k for k, _ in rec.calls] == [10, 11, 12, 13]


def test_stateless_responder_answers_any_step():
    rec = Recorder()
    r = Responder(['master'], rec, stateful=False)
    for k in (7, 3, 100, 0):
        verdict, answers = r.offer('master', k, k)
        assert verdict is Offer.ACCEPTED and [a[0] for a in answers] == [k]
    assert [k for k, _ in rec.calls] == [7, 3, 100, 0]


@pytest.mark.parametrize('stateful', [True, False])
def test_last_step_is_respected(stateful):
    rec = Recorder()
    r = Responder(['x'], rec, stateful=stateful, last_step=3)
    for k in range(3):
        assert r.offer('x', k, k)[0] is Offer.ACCEPTED
    assert r.offer('x', 3, 3) == (Offer.FUTURE, [])
    assert r.offer('x', 4, 4) == (Offer.FUTURE, [])
    assert r.offer('x', 2, 2)[0] is Offer.DUPLICATE  # an answered step is still re-published
    assert [k for k, _ in rec.calls] == [0, 1, 2]


# --- Property: lossy, duplicating, reordering network in lockstep ----------------------------------------

SOURCES = ('master', 'slave')


def lockstep_network(data, stateful, steps):
    """Two plants in lockstep with one responder over a network that delivers in any order, duplicates and
    loses messages; plants re-send their state for their current step when they time out.

    A plant at step k publishes its state for k and moves to k+1 when the responder's answer for k reaches
    it, so the inputs of consecutive steps interleave (one plant already at k+1, the other still at k).
    """
    rec = Recorder()
    r = Responder(SOURCES, rec, stateful=stateful)
    at = {s: 0 for s in SOURCES}
    to_responder = [(s, 0) for s in SOURCES]  # (source, step) in flight
    to_plants = []  # (plant, step, answer) in flight
    received = {s: [] for s in SOURCES}

    def deliver_answers(answers):
        for k, a in answers:
            for s in SOURCES:
                to_plants.append((s, k, a))

    for _ in range(25 * steps):
        if all(k >= steps for k in at.values()):
            break
        action = data.draw(st.sampled_from(['to_responder', 'to_plant', 'resend', 'lose']))
        if action == 'to_responder' and to_responder:
            i = data.draw(st.integers(0, len(to_responder) - 1))
            msg = to_responder[i] if data.draw(st.booleans()) else to_responder.pop(i)  # maybe duplicated
            _, answers = r.offer(msg[0], msg[1], ('state', msg[0], msg[1]))
            deliver_answers(answers)
        elif action == 'to_plant' and to_plants:
            plant, k, a = to_plants.pop(data.draw(st.integers(0, len(to_plants) - 1)))
            if k == at[plant]:  # the plant's own barrier: only the step it waits for
                received[plant].append((k, a))
                at[plant] += 1
                if at[plant] < steps:
                    to_responder.append((plant, at[plant]))
        elif action == 'resend':
            s = data.draw(st.sampled_from(SOURCES))
            if at[s] < steps:
                to_responder.append((s, at[s]))
        elif action == 'lose':
            queue = data.draw(st.sampled_from([to_responder, to_plants]))
            if queue:
                queue.pop(data.draw(st.integers(0, len(queue) - 1)))
    # Then the network heals: deliver everything in order, re-sending on timeout, until the run ends.
    for _ in range(10 * steps):
        if all(k >= steps for k in at.values()):
            break
        for s in SOURCES:
            if at[s] < steps:
                to_responder.append((s, at[s]))
        while to_responder:
            msg = to_responder.pop(0)
            deliver_answers(r.offer(msg[0], msg[1], ('state', msg[0], msg[1]))[1])
        while to_plants:
            plant, k, a = to_plants.pop(0)
            if k == at[plant]:
                received[plant].append((k, a))
                at[plant] += 1
                if at[plant] < steps:
                    to_responder.append((plant, at[plant]))
    return rec, received, r


@settings(deadline=None, max_examples=60)
@given(data=st.data(), stateful=st.booleans(), steps=st.integers(1, 8))
def test_random_network_gives_one_answer_per_step_in_order(data, stateful, steps):
    rec, received, r = lockstep_network(data, stateful, steps)
    # Exactly one computation per step, in step order, each from that step's own inputs.
    assert [k for k, _ in rec.calls] == list(range(steps))
    for k, inputs in rec.calls:
        assert inputs == {s: ('state', s, k) for s in SOURCES}
    assert r.answered == steps
    # Each plant advanced through every step with the answer computed for it.
    for s in SOURCES:
        assert [k for k, _ in received[s]] == list(range(steps))
        for k, a in received[s]:
            assert a == ('answer', k, tuple(sorted({n: ('state', n, k) for n in SOURCES}.items())))


@settings(deadline=None, max_examples=150)
@given(data=st.data(), steps=st.integers(1, 10))
def test_stateless_any_order_with_duplicates_computes_each_step_once(data, steps):
    msgs = [(s, k) for k in range(steps) for s in SOURCES]
    extra = data.draw(st.lists(st.sampled_from(msgs), max_size=3 * steps))
    order = data.draw(st.permutations(msgs + extra))
    rec = Recorder()
    r = Responder(SOURCES, rec, stateful=False)
    published = {}
    for s, k in order:
        for step, a in r.offer(s, k, ('state', s, k))[1]:
            published.setdefault(step, set()).add(a)
    assert sorted(k for k, _ in rec.calls) == list(range(steps))
    assert all(len(v) == 1 for v in published.values()) and sorted(published) == list(range(steps))


def test_an_input_refused_as_future_is_not_taken_when_its_step_comes():
    """A message stamped one step ahead is refused early; sent again once the plant is at its step, it is
    refused again (never the step's input), while the other inputs of the step are taken."""
    b = StepBarrier(['command', 'external'], step=3)
    assert b.offer('external', 4, 99.0) is Offer.FUTURE
    assert b.offer('command', 3, 1.0) is Offer.ACCEPTED and b.offer('external', 3, 2.0) is Offer.ACCEPTED
    b.advance()
    assert b.offer('external', 4, 99.0) is Offer.EARLY
    assert b.offer('command', 4, 0.5) is Offer.ACCEPTED
    assert not b.complete and b.missing() == ['external']
    b.advance()  # the memory of step 4 goes with it
    assert b.offer('external', 5, 1.0) is Offer.ACCEPTED
