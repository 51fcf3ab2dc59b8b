"""Managed (lifecycle) loop nodes: set up in ``configure``, acting only while ``active``.

Every loop node is a ROS 2 managed node (:class:`rclpy.lifecycle.LifecycleNode`, driven through the
standard ``~/change_state`` and ``~/get_state`` services of ``lifecycle_msgs``). The subclass's
:meth:`ManagedNode.configure` declares and validates the parameters and creates the publishers (lifecycle
publishers for the loop outputs), subscriptions, services and timers; a bad parameter fails the
transition with one log line and leaves the node ``unconfigured``, holding nothing. :meth:`activate`
starts it acting, :meth:`deactivate` is the safe state (inputs dropped, nothing published), and
``cleanup`` / ``shutdown`` destroy what ``configure`` created while the parameter values stay declared.
``autostart`` (read-only, default false) configures and activates the node as its process starts, for a
node started by hand. What each transition does per node: docs/lifecycle.md.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeGuard

from lifecycle_msgs.msg import State
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.ros.realtime import demote_and_log, keep_demoting
from hadamard_contact_ros.ros.throttle import ThrottledLog

AUTOSTART = 'autostart'
IGNORED_OVERRIDES = ('qos_overrides.', 'start_type_description_service')
"""Parameter names rclpy itself reads from the overrides without declaring them on every node."""


class ManagedNode(LifecycleNode):
    """Base of the loop nodes; see the module doc. Subclasses override :meth:`configure`,
    :meth:`activate`, :meth:`deactivate` and :meth:`release` (calling ``super()`` first)."""

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        self._kept: set[str] = set()
        self._owned: dict[str, list[Any]] = {}
        self._param_callbacks: list[Callable] = []
        self._configuring = False
        super().__init__(node_name, **kwargs)
        self.autostart = bool(self.declare_parameter(AUTOSTART, False, ParameterDescriptor(
            name=AUTOSTART, type=ParameterType.PARAMETER_BOOL, read_only=True,
            description='configure and activate at once when the process starts (hand use); false: wait '
                        'for the lifecycle transitions (~/change_state)',
            additional_constraints='accepts true or false')).value)
        self.active = False
        self.warn_unknown_parameters = True
        """Warn at configure about parameters given that this node does not declare (off where several nodes
        share a process: a plain ``-p`` there is given to every one of them)."""
        self.configure_error = ''
        """The one-line reason of the last failed configure ('' if none)."""
        self.rejects = ThrottledLog(self.get_logger())
        keep_demoting(self)  # (threads Fast DDS starts later, too)

    def destroy_node(self) -> None:
        """Destroy the node and then its lifecycle state machine.

        rclpy's ``LifecycleNode`` leaves the state machine, which holds the rcl node, to the garbage
        collector, so the process's DDS participant outlived ``rclpy.shutdown``. C++'s static destructors
        then destroyed it at the exit, after Python's own finalization had stopped faulthandler. That raced
        the rmw graph thread still taking from it (a segfault in 3 of 93 per-side runs at ``--realtime 80``),
        or hung with no teardown deadline left (docs/lifecycle.md)."""
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()

    # -- to be provided by subclasses -------------------------------------------------------------
    def configure(self) -> None:
        """Declare parameters, create publishers and subscriptions; raise :class:`ParameterError`."""

    def activate(self) -> None:
        """Start acting."""

    def deactivate(self) -> None:
        """Stop acting; hold the safe state."""

    def release(self) -> None:
        """Drop what :meth:`configure` set up beyond the entities (destroyed by the base)."""

    # -- inputs -----------------------------------------------------------------------------------
    def gated(self, topic: str, cb: Callable[[Any], None]) -> Callable[[Any], None]:
        """``cb`` while active; otherwise the message is dropped, counted as ``inactive`` and logged."""
        def on_message(data: Any) -> None:
            if self.active:
                cb(data)
            else:
                self.rejects.warn('inactive', f'{topic}: input while {self.state_label()}; dropped (the node '
                                  f'acts only when active)')
        return on_message

    def state_label(self) -> str:
        return self._state_machine.current_state[1]

    # -- the declarations configure makes, released again by cleanup/shutdown ----------------------
    def declare_parameter(self, name: str, value: Any = None, descriptor: ParameterDescriptor | None = None,
                          ignore_override: bool = False):
        if name in self._kept:  # declared by an earlier configure: keep its value
            return self.get_parameter(name)
        p = super().declare_parameter(name, value, descriptor, ignore_override)
        if self._configuring:
            self._kept.add(name)
        return p

    def add_on_set_parameters_callback(self, callback: Callable) -> None:
        super().add_on_set_parameters_callback(callback)
        if self._configuring:
            self._param_callbacks.append(callback)

    def _entities(self) -> dict[str, list[Any]]:
        return {'publisher': list(self.publishers), 'subscription': list(self.subscriptions),
                'service': list(self.services), 'client': list(self.clients), 'timer': list(self.timers)}

    def _release_all(self) -> None:
        self.active = False
        self.release()
        for kind, items in self._owned.items():
            destroy = getattr(self, f'destroy_{kind}')
            for item in items:
                if kind == 'publisher':
                    self._managed_entities.discard(item)
                destroy(item)
        self._owned = {}
        for cb in self._param_callbacks:
            if cb in self._on_set_parameters_callbacks:
                self.remove_on_set_parameters_callback(cb)
        self._param_callbacks = []

    # -- transitions ------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        before = {k: set(map(id, v)) for k, v in self._entities().items()}
        self._configuring = True
        try:
            self.configure()
            failure = ''
        except ParameterError as e:
            failure = f'parameter error: {e}'
        except Exception as e:  # noqa: BLE001 - a transition callback must answer, never raise
            failure = f'{type(e).__name__}: {e}'
        finally:
            self._configuring = False
            self._owned = {k: [x for x in v if id(x) not in before[k]] for k, v in self._entities().items()}
        self.configure_error = failure
        if failure:
            if not self.autostart:  # autostarted, the process prints the one line itself (exit 2)
                self.get_logger().error(f'configure failed: {failure}')
            self._release_all()
            return TransitionCallbackReturn.FAILURE
        demote_and_log(self)  # Fast DDS's writer threads (made with the publishers), under SCHED_FIFO
        unknown = self.unknown_overrides() if self.warn_unknown_parameters else []
        if unknown:
            self.get_logger().warning(f'unknown parameter(s) ignored: {", ".join(unknown)} (given by -p or a '
                                      f'--params-file section of this node; --help lists the parameters)')
        return super().on_configure(state)

    def unknown_overrides(self) -> list[str]:
        """Parameters given to this node (``-p``, its ``--params-file`` section) that it does not declare.

        A misspelt name would otherwise leave the parameter meant at its default without a word. (rclpy keeps
        the overrides only in the private ``_parameter_overrides``; no public call lists them.)"""
        given = getattr(self, '_parameter_overrides', {}) or {}
        return sorted(n for n in given if not self.has_parameter(n) and not n.startswith(IGNORED_OVERRIDES))

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        ret = super().on_activate(state)  # enables the lifecycle publishers
        if ret != TransitionCallbackReturn.SUCCESS:
            return ret
        self.active = True
        try:
            self.activate()
        except Exception as e:  # noqa: BLE001
            self.get_logger().error(f'activate failed: {type(e).__name__}: {e}')
            self.active = False
            super().on_deactivate(state)
            return TransitionCallbackReturn.FAILURE
        demote_and_log(self)  # Fast DDS's writer threads (made with the publishers), under SCHED_FIFO
        self.get_logger().info('active')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.deactivate()
        self.get_logger().info('inactive (safe state)')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release_all()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if state.label == 'active':
            self.on_deactivate(state)
        if state.label != 'unconfigured':
            self._release_all()
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release_all()
        return TransitionCallbackReturn.SUCCESS


class StartFailed(Exception):
    """An autostarted node could not be configured (not for a parameter) or activated; one line."""


def is_managed(node: object) -> TypeGuard[ManagedNode]:
    return isinstance(node, ManagedNode)


def autostart(nodes: Sequence[ManagedNode]) -> None:
    """Configure every node, then (all configured) activate every node; a failed configure raises
    :class:`ParameterError` with its reason (the runtime prints it and exits 2), any other failure
    :class:`StartFailed`."""
    for node in nodes:
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            reason = node.configure_error
            if reason.startswith('parameter error: '):
                raise ParameterError(reason[len('parameter error: '):])
            raise StartFailed(f'{node.get_name()}: configure failed: {reason}')
    for node in nodes:
        if node.trigger_activate() != TransitionCallbackReturn.SUCCESS:
            raise StartFailed(f'{node.get_name()}: activate failed (see the log)')


def finalize(node: ManagedNode) -> None:
    """The shutdown transition, on the way out of the process (nothing if already finalized)."""
    if node._state_machine.current_state[0] != State.PRIMARY_STATE_FINALIZED:
        try:
            node.trigger_shutdown()
        except Exception:  # noqa: BLE001 - best effort on the way out
            pass
