"""The answering side of the loop: controller, operator and environment nodes.

Lockstep: inputs are offered to a :class:`Responder`, which computes step ``k`` once all inputs of ``k``
are in and returns cached answers for re-sent inputs; each answer is published stamped ``t_k``.
Free-running: every message of the first (trigger) input is answered at once with the latest value of
each other input (zero-order hold); other inputs not of the trigger's step are counted as late.
``replay`` (lockstep, recorded inputs played back with no plant waiting): each complete step is answered
in step order; a step that never completes is skipped and counted (``missed_steps``).

Bad input is refused before it touches any state (:mod:`hadamard_contact_ros.ros.messages`), counted by
reason and logged at most once a second; every input topic is taken from one publisher
(:mod:`hadamard_contact_ros.ros.input_guard`). A managed node (:mod:`hadamard_contact_ros.ros.managed`): an
inactive responder answers nothing, so the plants' watchdogs apply zero force. The rules in full:
docs/reliability.md ("Bad input", "Replay into a responder") and docs/lifecycle.md.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any

from rclpy.clock import Clock, ClockType

from hadamard_contact_ros.lockstep.admission import Pin
from hadamard_contact_ros.lockstep.barrier import Offer, Responder
from hadamard_contact_ros.lockstep.grid import period_ns
from hadamard_contact_ros.lockstep.params import ResponderParams
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.diagnostics import Diagnostics, summary
from hadamard_contact_ros.ros.input_guard import EXIT_FOREIGN, PublisherGuard
from hadamard_contact_ros.ros.managed import ManagedNode
from hadamard_contact_ros.ros.messages import Rejected
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.plant_base import Input
from hadamard_contact_ros.ros.throttle import ThrottledLog

MATCH_CHECK_S = 0.01
"""Replay: how often (steady seconds) the input subscriptions are asked whether they matched a publisher."""


class ResponderNode(ManagedNode):
    """Base of the nodes that answer the plants' steps; see the module doc."""

    def __init__(self, node_name: str) -> None:
        super().__init__(node_name)
        self.late_inputs = 0
        self.responder: Responder | None = None
        self.exit_code = 0
        self.failed = False

    def configure(self) -> None:
        """The timing parameters; subclasses then declare theirs, create their (lifecycle) publishers and
        call :meth:`start_responding`."""
        self.timing = DeclaredParams(self, ResponderParams)
        self.rejects = ThrottledLog(self.get_logger())
        self.late_inputs = 0
        self.responder = None

    def start_responding(self, ts: float, inputs: dict[str, Input], compute: Callable[[int, Mapping[str, Any]], Any],
                         publish: Callable[[int, Any], None], *, stateful: bool,
                         last_step: int | None = None) -> None:
        """Subscribe to ``inputs`` (after the subclass declared its parameters and publishers).

        ``last_step``: the first step not answered, where the node's own model knows it (a walk of
        ``walking.steps``); else ``duration / ts`` (``duration = 0``: no limit). With both, the earlier."""
        tp = self.timing.value
        self.ts_ns = period_ns(ts)
        self._inputs = inputs
        self._publish_answer = publish
        self._compute = compute
        self._trigger = next(iter(inputs))
        self._latest: dict[str, tuple[int, Any]] = {}
        self._fresh: set[str] = set()
        self._free_window = max(1, int(round(1.0 / ts)))  # free-running: a jump of more than 1 s is refused
        last = int(round(tp.duration / ts)) if tp.duration > 0 else None
        if last_step is not None:
            last = last_step if last is None else min(last, last_step)
        self.last_step = last
        replay = tp.replay and tp.timing == 'lockstep'
        self.responder = Responder(inputs, compute, stateful=stateful, cache=tp.answer_cache, last_step=last,
                                   sequential=True, replay_window=tp.replay_window if replay else None)
        # A replay's inputs come from a player, not from the nodes a run's params file names.
        expected = () if replay else tp.expected_publishers
        self.guard = PublisherGuard(self, [s.topic for s in inputs.values()], expected, self._fail)
        # A replay has no plant to re-send what a full reader queue would drop: the reader keeps everything.
        profile = qos.RECORDER if replay else qos.LATEST if tp.timing == 'free_running' else qos.LOOP
        self._input_subs = [self.create_subscription(spec.msg_type, spec.topic,
                                                     self.gated(spec.topic, self._make_cb(name, spec)),
                                                     profile, raw=True)
                            for name, spec in inputs.items()]
        if replay:
            self._match_timer = self.create_timer(MATCH_CHECK_S, self._report_matched,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diagnostics = Diagnostics(self, self.counters)

    def _report_matched(self) -> None:
        """Replay: log ``replay: inputs matched`` once every input subscription has matched a publisher.

        A reliable publisher that sees this node's subscription may still be unknown to the subscription
        (each side matches on its own); what it sends before then reaches this node only as a late
        retransmission, after later steps were answered, and those steps count as missed. A player started
        paused and resumed on this line (``ros2 bag play --start-paused``, then the space key; ``bag_player
        --start-paused``, then ``~/resume``) loses nothing to discovery."""
        counts = {s.topic_name: s.get_publisher_count() for s in self._input_subs}
        if min(counts.values(), default=0) < 1:
            return
        self._match_timer.cancel()
        self.get_logger().info('replay: inputs matched (' + ', '.join(f'{t}: {n} publisher{"s" * (n != 1)}'
                                                                      for t, n in counts.items()) + ')')

    def counters(self) -> dict[str, int]:
        """Fault counters (``/diagnostics`` and the log line at the end); subclasses add theirs."""
        r = self.responder
        return {'answered': r.answered if r is not None else 0, 'rejected': self.rejects.counts['rejected'],
                'future': self.rejects.counts['future'], 'stale': self.rejects.counts['stale'],
                'foreign_publisher': self.rejects.counts['foreign_publisher'],
                'unidentified_publisher': self.rejects.counts['unidentified_publisher'], 'late': self.late_inputs,
                'missed_steps': r.gaps.count if r is not None else 0}

    def close(self) -> None:
        """Called by the runtime before the process exits: answer what a replay still holds, log the fault
        counters once (and the steps a replay missed), if configured."""
        r = self.responder
        if r is None:
            return
        if r.replay_window is not None:
            for step, answer in r.drain(flush=True):
                self._publish_answer(step, answer)
            self.get_logger().info(f'replay: answered {r.answered} steps (up to step {r.next_step - 1}); '
                                   f'missed {r.gaps.count}: {r.gaps.text()}')
        self.get_logger().info(f'fault counters: {summary(self.counters())}')
        self.get_logger().info('counters ' + json.dumps(self.counters()))

    def _fail(self, text: str) -> None:
        """Stop with :data:`EXIT_FOREIGN` (a foreign publisher on an input the run names)."""
        self.get_logger().error(text)
        self.exit_code, self.failed = EXIT_FOREIGN, True

    def _make_cb(self, name: str, spec: Input):
        free = self.timing.value.timing == 'free_running'
        read = spec.reader(self.ts_ns)

        def cb(data) -> None:
            try:
                k, value = read(data)
            except Rejected as e:
                self.rejects.warn('rejected', f'{spec.topic}: rejected message: {e}')
                return
            if self.guard.admit(spec.topic) is not Pin.ACCEPTED:
                self.rejects.warn(*self.guard.refusal(spec.topic))
                return
            if free:
                self._free(name, k, value)
                return
            r = self.responder
            assert r is not None  # set by start_responding before the subscriptions that call this
            missed = r.gaps.count
            verdict, answers = r.offer(name, k, value)
            if verdict is Offer.FUTURE and self.last_step is not None and k > self.last_step:
                self.rejects.warn('future', f'{spec.topic}: input for step {k}, beyond the run (last step '
                                  f'{self.last_step}); refused')
            elif verdict is Offer.FUTURE and (self.last_step is None or k < self.last_step):
                self.rejects.warn('future', f'{spec.topic}: input for step {k}, but the next step to answer is '
                                  f'{r.next_step}; refused (a plant restarted, or this node joined '
                                  f'a run in progress and cannot continue its state)')
            elif verdict is Offer.STALE:
                self.rejects.warn('stale', f'{spec.topic}: input for step {k}, already passed (next step '
                                  f'{r.next_step}); dropped')
            if r.gaps.count != missed:
                self.rejects.warn('missed', f'replay: steps never complete, skipped: '
                                  f'{r.gaps.text()}')
            for step, answer in answers:
                self._publish_answer(step, answer)
        return cb

    def _free(self, name: str, k: int, value: Any) -> None:
        if self.last_step is not None and k > self.last_step:
            self.rejects.warn('future', f'{self._inputs[name].topic}: input for step {k}, beyond the run '
                              f'(last step {self.last_step}); refused')
            return
        prev = self._latest.get(name)
        if prev is not None and k > prev[0] + self._free_window:
            self.rejects.warn('future', f'{self._inputs[name].topic}: input for step {k}, more than '
                              f'{self._free_window} steps after the previous one ({prev[0]}); refused')
            return
        if prev is None or k >= prev[0]:
            self._latest[name] = (k, value)
            self._fresh.add(name)
        if name != self._trigger or (self.last_step is not None and k >= self.last_step):
            return
        values = {}
        for other in self._inputs:
            latest = self._latest.get(other)
            if latest is None:
                return
            # Late = nothing new of it since the last answer (another plant's step count is its own).
            if other not in self._fresh:
                self.late_inputs += 1
            values[other] = latest[1]
        self._fresh.clear()
        self._publish_answer(k, self._compute(k, values))
