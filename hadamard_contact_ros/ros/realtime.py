"""Real-time scheduling of a node process: ``SCHED_FIFO`` for the loop, normal scheduling for Fast DDS's
asynchronous writer threads.

A loop process started under ``SCHED_FIFO`` (``chrt -f PRIO``, or a runner's ``--realtime PRIO``) has
every thread at that priority: the clock thread, the executor and the DDS receive threads, which is what
holds the rate while other work loads the machine. Fast DDS's ``dds.asyn.*`` threads (they send the
writers' repairs and heartbeats) spin at a real-time priority, starving every normal-priority process of
the core (docs/benchmarks.md, "Real-time scheduling"). :func:`demote_helper_threads` puts
those threads back under ``SCHED_OTHER``; the nodes call it after each lifecycle transition that may have
made new ones, and every :data:`RECHECK_S` (Fast DDS starts some of them lazily, at a moment that depends
on the machine's load: a recorder that looked once, at its start, found none in a run on a busy machine).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType

HELPER_PREFIXES = ('dds.asyn',)
"""Threads (by ``comm`` name) that run under normal scheduling in a real-time process."""

RECHECK_S = 1.0
"""How often a real-time node process looks again for helper threads to demote (a read of
``/proc/self/task``)."""


def realtime_priority() -> int:
    """The calling thread's ``SCHED_FIFO``/``SCHED_RR`` priority, or 0 under normal scheduling."""
    if not hasattr(os, 'sched_getscheduler'):
        return 0
    if os.sched_getscheduler(0) not in (os.SCHED_FIFO, os.SCHED_RR):
        return 0
    return int(os.sched_getparam(0).sched_priority)


def threads(task_dir: Path = Path('/proc/self/task')) -> list[tuple[int, str]]:
    """The calling process's threads as (thread id, ``comm`` name), from ``task_dir`` (Linux; [] without it).
    A thread that ended while it was read is left out."""
    try:
        tasks = list(task_dir.iterdir())
    except OSError:
        return []
    found = []
    for task in tasks:
        try:
            found.append((int(task.name), (task / 'comm').read_text().strip()))
        except (OSError, ValueError):
            continue
    return found


def demote_helper_threads(task_dir: Path = Path('/proc/self/task')) -> list[str]:
    """Put this process's :data:`HELPER_PREFIXES` threads under ``SCHED_OTHER``; their names.

    Nothing happens in a process under normal scheduling. A thread that ended meanwhile is skipped."""
    if realtime_priority() == 0:
        return []
    demoted = []
    for tid, name in threads(task_dir):
        try:
            if name.startswith(HELPER_PREFIXES) and os.sched_getscheduler(tid) != os.SCHED_OTHER:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
                demoted.append(name)
        except OSError:  # it ended meanwhile
            continue
    return demoted



def demotion_note() -> str | None:
    """:func:`demote_helper_threads`, and the log line that says what it did (None if nothing)."""
    demoted = demote_helper_threads()
    if not demoted:
        return None
    return f'SCHED_FIFO {realtime_priority()}; normal scheduling for {", ".join(sorted(set(demoted)))}'


def demote_and_log(node: Any) -> None:
    """:func:`demotion_note` into ``node``'s log (nothing under normal scheduling)."""
    note = demotion_note()
    if note:
        node.get_logger().info(note)


def keep_demoting(node: Any) -> Any:
    """In a real-time process, a steady-clock timer of ``node`` that runs :func:`demote_and_log` every
    :data:`RECHECK_S` (the timer; None under normal scheduling, where there is nothing to demote)."""
    if not realtime_priority():
        return None
    return node.create_timer(RECHECK_S, lambda: demote_and_log(node), clock=Clock(clock_type=ClockType.STEADY_TIME))


def above_the_rest() -> int:
    """In a ``SCHED_FIFO`` process, put the calling thread (the clock) one priority above the process's
    other threads; the new priority (0 under normal scheduling).

    Threads of one ``SCHED_FIFO`` priority do not preempt each other: at the process's own priority the
    clock would wait, past its deadline, for the executor or a receive thread to block."""
    prio = realtime_priority()
    if prio == 0:
        return 0
    raised = min(prio + 1, 98)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(raised))
    except OSError:
        return prio
    return raised
