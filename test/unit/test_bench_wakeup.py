"""``bench.wakeup``: the machine's own wake-up lateness, the floor under a free-running plant's period."""

from __future__ import annotations

import os
import threading

from bench import wakeup


def _cpu(cpu: int, late: list[tuple[float, float]], worst: float = 0.0) -> dict:
    return {'cpu': cpu, 'policy': 'normal', 'wakeups': 1000, 'max_ms': max([worst, *(m for _, m in late)]),
            'over_1ms': len(late), 'over_4ms': sum(m > 4 for _, m in late), 'late': late}


def test_every_cpu_late_at_once_is_an_episode_and_one_cpu_late_is_not():
    """Cpu 0 late at 10.000 s and 20.000 s, cpu 1 at 10.003 s (within 5 ms) and 30.0 s: one episode, at
    10.000 s, whose lateness is the larger of the two."""
    s = wakeup.summarize([_cpu(0, [(10.000, 6.0), (20.000, 9.0)]), _cpu(1, [(10.003, 12.5), (30.0, 5.0)])])
    assert s['all_cpus_late'] == [(10.000, 12.5)]
    assert s['max_ms'] == 12.5 and s['over_4ms'] == 4


def test_one_cpu_has_no_episodes_and_the_largest_lateness_counts_below_4_ms_too():
    s = wakeup.summarize([_cpu(0, [], worst=3.2)])
    assert s['all_cpus_late'] == [] and s['max_ms'] == 3.2 and s['over_4ms'] == 0


def test_a_probe_under_normal_scheduling_says_so_and_counts_its_wake_ups():
    """Priority 0: no SCHED_FIFO asked for, the policy says ``normal``; a 0.05 s probe wakes at least once
    and its lateness is never negative (it sleeps to a grid point, then reads the clock)."""
    out: list[dict] = []
    # In a thread of its own: the probe pins the calling thread to its CPU, not this test process.
    t = threading.Thread(target=lambda: out.append(wakeup.probe(sorted(os.sched_getaffinity(0))[0], 0.05, 0)))
    t.start()
    t.join()
    r = out[0]
    assert r['policy'] == 'normal' and r['wakeups'] >= 1 and r['max_ms'] >= 0.0
    assert r['over_4ms'] == sum(m > 4 for _, m in r['late'])


def test_a_plant_period_coincides_with_a_probe_stall_only_where_the_intervals_overlap():
    """Probe: woken 5 ms late at 10.005 s (stalled from 10.000 s). A plant period of 6 ms ending at
    10.004 s overlaps it; one of 4 ms ending at 9.999 s and one ending at 10.020 s of 10 ms do not."""
    s = wakeup.summarize([_cpu(0, [(10.005, 5.0)])])
    assert wakeup.coinciding([[10.004, 6.0]], s) == 1
    assert wakeup.coinciding([[9.999, 4.0], [10.020, 10.0]], s) == 0


def test_a_probe_ends_when_asked_even_where_sigint_is_ignored():
    """A benchmark started as a background job of a script ignores SIGINT, and so do its children: the
    probe processes end on SIGTERM, and :meth:`Probe.result` has a figure of every CPU."""
    import signal

    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        p = wakeup.Probe(priority=0).start()
    finally:
        signal.signal(signal.SIGINT, before)
    r = p.result(timeout=60.0)
    assert [c['cpu'] for c in r['cpus']] == sorted(os.sched_getaffinity(0)) and r['policy'] == 'normal'
