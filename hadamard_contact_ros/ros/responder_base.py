"""The answering side of the loop: controller, operator and environment nodes.

Lockstep: inputs are offered to a :class:`Responder`, which computes step ``k`` once all inputs of ``k``
are in and returns cached answers for re-sent inputs; each answer is published stamped ``t_k``.
Free-running: every message of the first (trigger) input is answered at once with the latest value of
each other input (zero-order hold); other inputs not of the trigger's step are counted as late.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from rclpy.node import Node

from hadamard_contact_ros.lockstep.barrier import Offer, Responder
from hadamard_contact_ros.lockstep.params import ResponderParams
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.messages import Rejected, decoder, step_of
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.plant_base import Input
from hadamard_contact_ros.ros.throttle import ThrottledLog


class ResponderNode(Node):
    """Base of the nodes that answer the plants' steps; see the module doc."""

    def __init__(self, node_name: str) -> None:
        super().__init__(node_name)
        self.timing = DeclaredParams(self, ResponderParams)
        self.rejects = ThrottledLog(self.get_logger())
        self.late_inputs = 0
        self.responder: Responder | None = None

    def start_responding(self, ts: float, inputs: dict[str, Input], compute: Callable[[int, Mapping[str, Any]], Any],
                         publish: Callable[[int, Any], None], *, stateful: bool) -> None:
        """Subscribe to ``inputs`` (after the subclass declared its parameters and publishers)."""
        tp = self.timing.value
        self.ts_ns = int(round(ts * 1e9))
        self._inputs = inputs
        self._publish_answer = publish
        self._compute = compute
        self._trigger = next(iter(inputs))
        self._latest: dict[str, tuple[int, Any]] = {}
        last = int(round(tp.duration / ts)) if tp.duration > 0 else None
        self.last_step = last
        self.responder = Responder(inputs, compute, stateful=stateful, cache=tp.answer_cache, last_step=last)
        for name, spec in inputs.items():
            self.create_subscription(spec.msg_type, spec.topic, self._make_cb(name, spec), qos.LOOP, raw=True)

    def _make_cb(self, name: str, spec: Input):
        free = self.timing.value.timing == 'free_running'
        decode = decoder(spec.msg_type)

        def cb(data) -> None:
            try:
                msg = decode(data)
                k = step_of(msg, self.ts_ns)
                value = spec.parse(msg)
            except Rejected as e:
                self.rejects.warn('rejected', f'{spec.topic}: rejected message: {e}')
                return
            if free:
                self._free(name, k, value)
                return
            verdict, answers = self.responder.offer(name, k, value)
            if verdict is Offer.FUTURE and (self.last_step is None or k < self.last_step):
                self.rejects.warn('future', f'{spec.topic}: input for step {k}, but the next step to answer is '
                                  f'{self.responder.next_step}; refused (a plant restarted, or this node joined '
                                  f'a run in progress and cannot continue its state)')
            elif verdict is Offer.STALE:
                self.rejects.counts['stale'] += 1
            for step, answer in answers:
                self._publish_answer(step, answer)
        return cb

    def _free(self, name: str, k: int, value: Any) -> None:
        prev = self._latest.get(name)
        if prev is None or k >= prev[0]:
            self._latest[name] = (k, value)
        if name != self._trigger or (self.last_step is not None and k >= self.last_step):
            return
        values = {}
        for other in self._inputs:
            latest = self._latest.get(other)
            if latest is None:
                return
            if latest[0] != k:
                self.late_inputs += 1
            values[other] = latest[1]
        self._publish_answer(k, self._compute(k, values))
