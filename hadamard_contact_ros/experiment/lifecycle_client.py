"""The experiment runner's side of the managed start: one rclpy node in the run's ROS domain that drives the
graph's nodes through their standard lifecycle services (``~/change_state``, ``~/get_state`` of
``lifecycle_msgs``), asks the plants whether their connections are matched (``~/ready``, std_srvs/Trigger),
and sets their common ``start_time`` (``~/set_parameters``).

Every call goes to all the named nodes at once and is waited for until a deadline (the run's
``start_timeout``); a node that answers ``success: false`` or does not answer in time raises
:class:`ExperimentError` naming it (and, through ``reason``, the line its log gives for it); ``check`` is
called while waiting, so a node process that dies meanwhile stops the wait at once.

A response can be lost on the way back. rmw_fastrtps sends a service's response only to a client whose
response reader the service has matched, and waits 100 ms for that match; a call made as soon as the
client sees the service (each side of a DDS connection matches on its own) can find the service's side not
yet matched on a busy machine, and the node logs ``failed to send response (timeout): client will not
receive response``. So an answer later than :data:`ASK_AGAIN_S` is asked for again: an idempotent request
(``get_state``, ``ready``, ``set_parameters``) is sent again, and a transition, which must not be
triggered twice, is checked with ``get_state``: the node has answered once it is in the transition's goal
state.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from hadamard_contact_ros.experiment.errors import ExperimentError
from hadamard_contact_ros.ros.middleware import use_profiles

TRANSITIONS = {'configure': (Transition.TRANSITION_CONFIGURE, 'inactive'),
               'activate': (Transition.TRANSITION_ACTIVATE, 'active'),
               'deactivate': (Transition.TRANSITION_DEACTIVATE, 'inactive'),
               'cleanup': (Transition.TRANSITION_CLEANUP, 'unconfigured'),
               'shutdown': (Transition.TRANSITION_UNCONFIGURED_SHUTDOWN, 'finalized')}
"""Transition name -> (id, the state it leads to)."""


ASK_AGAIN_S = 1.0
"""An answer not there this long after the request (s) is asked for again, and again every as long.
A node answers within milliseconds when its response is not lost; the value only bounds the time a lost one
costs, so no speed of the machine makes an answer wrong."""


def _nothing() -> None:
    return None


def _same(result: Any) -> Any:
    return result


class LifecycleClient:
    """An rclpy context and node of its own in ROS domain ``domain_id`` (localhost discovery unless the
    environment says otherwise)."""

    def __init__(self, domain_id: int | None = None, name: str = 'experiment_runner',
                 check: Callable[[], None] = _nothing, reason: Callable[[str], str] = lambda node: '') -> None:
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        use_profiles()
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.check = check
        self.reason = reason
        self._clients: dict[tuple[str, str], Any] = {}

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def __enter__(self) -> LifecycleClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- plumbing ---------------------------------------------------------------------------------
    def _client(self, node: str, service: str, srv_type: type):
        key = (node, service)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, f'/{node.lstrip("/")}/{service}')
        return self._clients[key]

    def _spin_until(self, done: Callable[[], bool], deadline: float) -> bool:
        while not done():
            if time.monotonic() > deadline:
                return False
            self.check()
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def connect(self, nodes: Sequence[str], services: Sequence[tuple[str, type]], timeout: float) -> None:
        """Make the clients of ``services`` (name, type) of every node now and wait until each one's
        service is there (discovery of a new client's service takes a while; a start instant must not)."""
        deadline = time.monotonic() + timeout
        clients = {(n, name): self._client(n, name, t) for n in nodes for name, t in services}
        if not self._spin_until(lambda: all(c.service_is_ready() for c in clients.values()), deadline):
            (n, name), _ = next((k, c) for k, c in clients.items() if not c.service_is_ready())
            raise ExperimentError(f'node {n} did not offer /{n}/{name} within start_timeout {timeout:g} s')

    def call_all(self, nodes: Sequence[str], service: str, srv_type: type, request: Callable[[str], Any],
                 timeout: float, what: str, ask_again: Callable[[str], tuple[Any, Callable[[Any], Any]]] | None = None,
                 last_heard: Callable[[str], str] = lambda node: '') -> dict[str, Any]:
        """Call ``/<node>/<service>`` on every node at once (each once its service is there); the responses.

        A node whose answer is later than :data:`ASK_AGAIN_S` is asked again, and again every as long:
        ``ask_again(node)`` gives a future and what its result means (the response, or None for "not yet");
        by default the same request is sent again. Raises naming the nodes that did not answer within
        ``timeout`` (with ``last_heard(node)`` if it says something)."""
        deadline = time.monotonic() + timeout
        clients = {n: self._client(n, service, srv_type) for n in nodes}
        if not self._spin_until(lambda: all(c.service_is_ready() for c in clients.values()), deadline):
            missing = [n for n, c in clients.items() if not c.service_is_ready()]
            raise ExperimentError(f'{self._named(missing)} did not {what} within start_timeout {timeout:g} s '
                                  f'(no /{missing[0]}/{service} service)')
        again = ask_again or (lambda n: (clients[n].call_async(request(n)), _same))
        asked: dict[str, list[tuple[Any, Callable[[Any], Any]]]] = {
            n: [(c.call_async(request(n)), _same)] for n, c in clients.items()}
        answers: dict[str, Any] = {}
        next_ask = time.monotonic() + ASK_AGAIN_S

        def settled() -> bool:
            nonlocal next_ask
            for n, futures in asked.items():
                for f, means in [x for x in futures if x[0].done()]:
                    futures.remove((f, means))
                    meant = means(f.result()) if f.result() is not None and n not in answers else None
                    if meant is not None:
                        answers[n] = meant
            if len(answers) == len(asked):
                return True
            if time.monotonic() >= next_ask:
                for n in asked:
                    if n not in answers:
                        asked[n].append(again(n))
                next_ask = time.monotonic() + ASK_AGAIN_S
            return False

        try:
            if not self._spin_until(settled, deadline):
                missing = [n for n in nodes if n not in answers]
                heard = last_heard(missing[0])
                raise ExperimentError(f'{self._named(missing)} did not {what} within start_timeout {timeout:g} s '
                                      f'(no answer from /{missing[0]}/{service}' +
                                      (f'; {heard})' if heard else ')'))
        finally:
            for futures in asked.values():
                for f, _ in futures:
                    if not f.done():
                        f.cancel()
        return {n: answers[n] for n in nodes}

    @staticmethod
    def _named(nodes: Sequence[str]) -> str:
        return ('node ' if len(nodes) == 1 else 'nodes ') + ', '.join(nodes)

    # -- the lifecycle ----------------------------------------------------------------------------
    def change_state(self, nodes: Sequence[str], transition: str, timeout: float) -> None:
        """Take every node through ``transition`` (configure, activate, ...) and check it arrived."""
        tid, goal = TRANSITIONS[transition]
        if not nodes:
            return
        seen: dict[str, str] = {}

        def arrived(node: str, state: Any) -> ChangeState.Response | None:
            seen[node] = state.current_state.label
            return ChangeState.Response(success=True) if seen[node] == goal else None

        def check(node: str) -> tuple[Any, Callable[[Any], Any]]:
            future = self._client(node, 'get_state', GetState).call_async(GetState.Request())
            return future, lambda state: arrived(node, state)

        answers = self.call_all(nodes, 'change_state', ChangeState,
                                lambda n: ChangeState.Request(transition=Transition(id=tid)), timeout,
                                f'{transition} (reach {goal})', ask_again=check,
                                last_heard=lambda n: f'its get_state says {seen[n]}' if n in seen else '')
        failed = [n for n, r in answers.items() if not r.success]
        if failed:
            why = self.reason(failed[0])
            raise ExperimentError(f'node {failed[0]} failed to {transition}' + (f': {why}' if why else '') +
                                  (f' (also failed: {", ".join(failed[1:])})' if failed[1:] else ''))
        states = self.states(nodes, timeout)
        wrong = {n: s for n, s in states.items() if s != goal}
        if wrong:
            n, s = next(iter(wrong.items()))
            raise ExperimentError(f'node {n} is {s} after {transition}, not {goal}')

    def states(self, nodes: Sequence[str], timeout: float) -> dict[str, str]:
        """The current lifecycle state (label) of every node."""
        answers = self.call_all(nodes, 'get_state', GetState, lambda n: GetState.Request(), timeout,
                                'answer get_state')
        return {n: r.current_state.label for n, r in answers.items()}

    def wait_ready(self, plants: Sequence[str], timeout: float) -> None:
        """Until every plant's ``~/ready`` says its inputs have publishers and its state its subscribers."""
        deadline = time.monotonic() + timeout
        waiting: dict[str, str] = {n: '' for n in plants}
        while waiting:
            left = deadline - time.monotonic()
            if left <= 0:
                n, msg = next(iter(waiting.items()))
                raise ExperimentError(f'node {n} was not connected within start_timeout {timeout:g} s: {msg}')
            answers = self.call_all(list(waiting), 'ready', Trigger, lambda n: Trigger.Request(), left,
                                    'answer ~/ready')
            waiting = {n: r.message for n, r in answers.items() if not r.success}
            if waiting:
                self._spin_until(lambda: False, min(deadline, time.monotonic() + 0.05))

    def set_parameters(self, nodes: Sequence[str], values: dict[str, Any], timeout: float) -> None:
        """Set ``values`` on every node (``~/set_parameters``); raises naming a node that refused."""
        msgs = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        answers = self.call_all(nodes, 'set_parameters', SetParameters,
                                lambda n: SetParameters.Request(parameters=msgs), timeout, 'take its parameters')
        for n, r in answers.items():
            bad = [res.reason for res in r.results if not res.successful]
            if bad:
                raise ExperimentError(f'node {n} refused {", ".join(values)}: {bad[0]}')


def managed_start(client: LifecycleClient, responders: Sequence[str], plants: Sequence[str], timeout: float,
                  wait: Callable[[], None] = _nothing, lead: float = 0.5) -> float:
    """The managed start of a run.

    Configure every node, ``wait()`` (e.g. for the recorder), wait until the plants are connected, activate the
    responders, set one ``start_time`` (now + ``lead`` s, system clock)
    on every plant, activate the plants. Returns the start time. (A plant activated after it starts at once;
    its ``timing`` summary shows by how much, and the run's validity checks the spread.)"""
    client.connect(responders, [('change_state', ChangeState), ('get_state', GetState)], timeout)
    client.connect(plants, [('change_state', ChangeState), ('get_state', GetState),
                            ('set_parameters', SetParameters)], timeout)
    client.change_state([*responders, *plants], 'configure', timeout)
    wait()
    client.wait_ready(plants, timeout)
    client.change_state(responders, 'activate', timeout)
    start = time.time() + lead
    if plants:
        client.set_parameters(plants, {'start_time': start}, timeout)
        client.change_state(plants, 'activate', timeout)
    return start
