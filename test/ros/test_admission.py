"""The acceptance decisions of the loop nodes, free of ROS: the free-running stamp window, the publisher
pin of each input topic, the lockstep barrier's memory of early inputs and the replay's gap accounting."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.lockstep.admission import (
    Endpoint,
    FreeWindow,
    Gaps,
    Pin,
    PublisherPin,
    Stamp,
    expected_of,
    timeout_steps,
)
from hadamard_contact_ros.lockstep.barrier import Offer, Responder
from hadamard_contact_ros.ros.stamps import step_of_stamp

TS_NS = 1_000_000


# --- stamps -------------------------------------------------------------------------------------------------

def test_a_stamp_with_nanosec_beyond_a_second_is_not_a_stamp():
    from builtin_interfaces.msg import Time
    assert step_of_stamp(Time(sec=0, nanosec=4_000_000), TS_NS) == 4
    assert step_of_stamp(Time(sec=0, nanosec=4_000_000_000), TS_NS) is None
    assert step_of_stamp(Time(sec=1, nanosec=999_500_000), TS_NS) is None   # off the grid
    assert step_of_stamp(Time(sec=1, nanosec=999_000_000), TS_NS) == 1999
    from sensor_msgs.msg import JointState

    from hadamard_contact_ros.ros.messages import Rejected, step_of
    msg = JointState()
    msg.header.stamp.nanosec = 3_999_999_999  # the field is uint32: representable, but not a time
    try:
        step_of(msg, TS_NS)
    except Rejected as e:
        assert 'nanosec is not below 1e9' in str(e)
    else:
        raise AssertionError('accepted')


# --- free-running window ------------------------------------------------------------------------------------

def test_free_window_takes_its_step_and_a_few_ahead_only():
    w = FreeWindow(lead=2, max_age=20)
    assert w.offer(100, 100) is Stamp.ACCEPTED
    assert w.offer(100, 100) is Stamp.DUPLICATE
    assert w.offer(100, 103) is Stamp.FUTURE and w.held == 100
    assert w.offer(100, 1000) is Stamp.FUTURE and w.held == 100
    assert w.offer(100, 102) is Stamp.ACCEPTED and w.age_steps(100) == 0
    assert w.offer(101, 99) is Stamp.STALE             # older than the one held
    assert w.age_steps(130) == 28
    fresh = FreeWindow(lead=2, max_age=20)
    assert fresh.offer(130, 109) is Stamp.STALE          # older than command_timeout
    assert fresh.offer(130, 110) is Stamp.ACCEPTED
    assert fresh.age_steps(130) == 20


def test_timeout_in_steps():
    assert timeout_steps(0.05, 0.001) == 50 and timeout_steps(0.0, 0.001) is None
    assert timeout_steps(0.02, 0.001) == 20


@settings(max_examples=300, deadline=None)
@given(lead=st.integers(0, 5), max_age=st.one_of(st.none(), st.integers(0, 50)),
       offers=st.lists(st.tuples(st.integers(0, 3), st.integers(-60, 2000)), max_size=60))
def test_free_window_never_holds_a_stamp_beyond_the_lead_or_goes_back(lead, max_age, offers):
    w = FreeWindow(lead=lead, max_age=max_age)
    now = 0
    held = []
    for dn, dk in offers:
        now += dn
        k = max(0, now + dk if dk < 100 else now + dk)
        verdict = w.offer(now, k)
        if verdict is Stamp.ACCEPTED:
            assert k <= now + lead
            assert max_age is None or now - k <= max_age
            assert not held or k > held[-1]
            held.append(k)
        else:
            assert w.held == (held[-1] if held else None)
        assert w.age_steps(now) >= 0


# --- publisher pin ------------------------------------------------------------------------------------------

CTRL = Endpoint('/bilateral_controller', b'\x01' * 16)
CTRL_RESTARTED = Endpoint('/bilateral_controller', b'\x03' * 16)
ROGUE = Endpoint('/rogue', b'\x02' * 16)
UNKNOWN = Endpoint('_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_', b'\x04' * 16)


def test_named_publisher_is_pinned_and_any_other_is_foreign():
    pin = PublisherPin('/master/effort_command', expected='/bilateral_controller')
    assert pin.update([]) is Pin.WAITING
    assert pin.update([UNKNOWN]) is Pin.WAITING    # its node's name not known yet: neither taken nor foreign
    assert pin.update([CTRL]) is Pin.ACCEPTED
    assert pin.update([CTRL, UNKNOWN]) is Pin.WAITING
    assert pin.update([CTRL, ROGUE]) is Pin.FOREIGN and pin.foreign_names() == '/rogue (gid 0202020202020202)'
    assert pin.update([CTRL]) is Pin.ACCEPTED
    assert pin.update([CTRL_RESTARTED]) is Pin.ACCEPTED and pin.pinned == CTRL_RESTARTED
    assert pin.update([ROGUE]) is Pin.FOREIGN


def test_without_a_name_the_first_publisher_is_pinned_and_others_refused():
    pin = PublisherPin('/master/joint_states')
    assert pin.update([]) is Pin.WAITING
    assert pin.update([CTRL, ROGUE]) is Pin.WAITING   # two at once: no first one to take
    assert pin.update([ROGUE]) is Pin.ACCEPTED and pin.pinned == ROGUE
    assert pin.update([ROGUE, CTRL]) is Pin.FOREIGN
    assert pin.foreign_names() == '/bilateral_controller (gid 0101010101010101)'
    assert pin.update([CTRL]) is Pin.FOREIGN          # the first one left: the other is still not taken
    assert pin.update([ROGUE]) is Pin.ACCEPTED
    assert pin.update([]) is Pin.WAITING              # another was seen: what is queued cannot be attributed


def test_samples_queued_after_the_only_publisher_left_are_taken():
    pin = PublisherPin('/foot/joint_states')
    assert pin.update([ROGUE]) is Pin.ACCEPTED
    assert pin.update([]) is Pin.ACCEPTED             # the player finished; its last samples are still queued
    assert pin.update([CTRL]) is Pin.FOREIGN
    named = PublisherPin('/master/effort_command', expected='/bilateral_controller')
    assert named.update([CTRL]) is Pin.ACCEPTED and named.update([]) is Pin.ACCEPTED


def test_expected_entries():
    assert expected_of(['/a=node', '/b=/ns/other']) == {'/a': '/node', '/b': '/ns/other'}
    for bad in ('/a', 'a=node', '/a='):
        try:
            expected_of([bad])
        except ValueError as e:
            assert 'TOPIC=NODE' in str(e)
        else:
            raise AssertionError(bad)


# --- replay -------------------------------------------------------------------------------------------------

def _compute(trace):
    def compute(k, got):
        trace.append(k)
        return (k, tuple(sorted(got.items())))
    return compute


def test_gaps_are_kept_as_ranges_and_named():
    g = Gaps()
    for a, b in ((3, 3), (4, 6), (9, 9), (12, 11)):
        g.add(a, b)
    assert g.ranges == [(3, 6), (9, 9)] and g.count == 5 and g.steps() == [3, 4, 5, 6, 9]
    assert g.text() == '3-6, 9'


def test_strict_responder_stops_at_a_gap_and_replay_goes_on():
    """The stateful controller of a run refuses a step ahead of the next one, so one missing input stops it
    for good; in replay it skips that step, names it, and answers the rest."""
    stream = [(k, n) for k in range(10) for n in ('master', 'slave') if (k, n) != (4, 'slave')]
    strict = Responder(['master', 'slave'], _compute([]), stateful=True)
    trace = []
    replay = Responder(['master', 'slave'], _compute(trace), stateful=True, replay_window=1)
    strict_answers, replay_answers = [], []
    for k, n in stream:
        strict_answers += [s for s, _ in strict.offer(n, k, float(k))[1]]
        replay_answers += [s for s, _ in replay.offer(n, k, float(k))[1]]
    assert strict_answers == [0, 1, 2, 3]
    replay_answers += [s for s, _ in replay.drain(flush=True)]
    assert replay_answers == [0, 1, 2, 3, 5, 6, 7, 8, 9] == trace
    assert replay.gaps.steps() == [4]


@settings(max_examples=300, deadline=None)
@given(steps=st.integers(1, 40), drops=st.sets(st.tuples(st.integers(0, 39), st.sampled_from(['a', 'b', 'c']))),
       window=st.integers(1, 4), swaps=st.lists(st.integers(0, 200), max_size=10), last=st.booleans())
def test_replay_answers_every_complete_step_once_in_order_and_names_the_others(steps, drops, window, swaps, last):
    """A replay in stamp order (inputs of a step in any order, reordered across steps by less than
    ``window`` steps) with any messages dropped: every step whose inputs all arrive is answered exactly
    once, in step order, with its own inputs; every other step before the last input is in the gaps."""
    inputs = ['a', 'b', 'c']
    stream = [(k, n) for k in range(steps) for n in inputs if (k, n) not in drops]
    for i in swaps:  # reorder neighbours less than `window` steps apart
        if i + 1 < len(stream) and stream[i + 1][0] - stream[i][0] < window:
            stream[i], stream[i + 1] = stream[i + 1], stream[i]
    trace = []
    r = Responder(inputs, _compute(trace), stateful=True, replay_window=window,
                  last_step=steps if last else None)
    answered = []
    for k, n in stream:
        verdict, out = r.offer(n, k, (k, n))
        assert verdict in (Offer.ACCEPTED, Offer.DUPLICATE)
        answered += out
    answered += r.drain(flush=True)
    complete = [k for k in range(steps) if all((k, n) not in drops for n in inputs)]
    assert [s for s, _ in answered] == complete == trace
    for s, (k, got) in answered:
        assert s == k and got == tuple((n, (k, n)) for n in inputs)
    seen = max((k for k, _ in stream), default=-1)
    assert r.gaps.steps() == [k for k in range(seen + 1) if k not in complete]
