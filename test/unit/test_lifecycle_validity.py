"""The verdict on a run from its plants' counters (ROS-free): what makes a run invalid, and the reasons."""

from __future__ import annotations

from hadamard_contact_ros.experiment.validity import MAX_STALE_SHARE, judge

PLANTS = ('master_plant', 'slave_plant')


def _counters(**master):
    clean = {'step': 5000, 'watchdog_trips': 0, 'watchdog_steps': 0, 'late_steps': 0}
    return {'master_plant': {**clean, **master}, 'slave_plant': dict(clean)}


def _timing(master_first: float = 100.0, slave_first: float = 100.0):
    return {'master_plant': {'first_step_wall': master_first}, 'slave_plant': {'first_step_wall': slave_first}}


def test_a_clean_run_is_valid():
    v = judge(PLANTS, _counters(), _timing(), 0.001, free_running=True)
    assert v.valid and v.reasons == []


def test_a_tripped_watchdog_makes_the_run_invalid_naming_node_and_counter():
    # the case seen: the master started 1.15 s early and its watchdog held zero force for 949 steps
    v = judge(PLANTS, _counters(watchdog_trips=1, watchdog_steps=949), _timing(), 0.001, free_running=True)
    assert not v.valid
    assert v.reasons == ['master_plant: watchdog_steps=949 (watchdog_trips=1): the watchdog applied zero force '
                         'in 949 steps']


def test_stale_steps_beyond_the_share_make_the_run_invalid():
    limit = int(5000 * MAX_STALE_SHARE)
    assert judge(PLANTS, _counters(late_steps=limit), _timing(), 0.001, free_running=True).valid
    v = judge(PLANTS, _counters(late_steps=limit + 1), _timing(), 0.001, free_running=True)
    assert not v.valid and v.reasons[0].startswith('master_plant: late_steps=51 of 5000 (1.0% > 1.0%)')
    assert judge(PLANTS, _counters(late_steps=900), _timing(), 0.001, True, max_stale_share=0.2).valid


def test_plants_that_did_not_start_together_make_a_free_running_run_invalid():
    v = judge(PLANTS, _counters(), _timing(100.0, 100.0015), 0.001, free_running=True)
    assert not v.valid and 'did not start together' in v.reasons[0] and '1.500 ms apart' in v.reasons[0]
    assert judge(PLANTS, _counters(), _timing(100.0, 100.0015), 0.001, free_running=False).valid  # lockstep


def test_a_plant_without_counters_is_a_reason():
    v = judge(PLANTS, {'slave_plant': _counters()['slave_plant']}, _timing(), 0.001, free_running=False)
    assert not v.valid and v.reasons[0].startswith('master_plant: no fault counters')
