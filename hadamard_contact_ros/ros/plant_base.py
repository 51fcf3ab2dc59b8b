"""The time-keeping side of the loop: a plant node that steps in lockstep or free-running.

Lockstep (default): publish the state of step ``k``, wait until every input of step ``k`` is in (a
:class:`StepBarrier`), advance, repeat; after ``N = duration/Ts`` steps publish the last state, and exit 0.
Before step 0 the plant waits until each input topic has a publisher and its state topic has
``min_subscribers`` subscribers. While it waits it logs once a second which inputs of which step it waits for, and
re-publishes its state when a new reader appears (a restarted node) or after ``resend_period``; after
``stall_timeout`` without progress (``start_timeout`` at step 0, whose inputs depend on every node of the
graph having started) it exits 3, naming the missing inputs.
Optional pacing (``real_time_factor > 0``) sleeps to the wall clock.

Free-running: the plant's clock (:mod:`hadamard_contact_ros.ros.ticker`, ``free_running_clock``) steps it
every ``Ts / real_time_factor`` (1 if 0) with the latest input of each kind (zero-order hold); inputs not
stamped with the current step are counted as late, inputs stamped more than 1 s beyond the plant's step
are refused. Watchdog: an input with a safe value (the
actuator command: zero force) of which nothing has arrived for ``command_timeout`` (simulated seconds, i.e.
``command_timeout / real_time_factor`` of wall time, as a hardware watchdog counts) is replaced by the safe
value until a fresh one arrives; the trip and the recovery are logged and counted. (By arrival, not by
stamp: free-running plants tick on their own timers, so a command's stamp, the step of the state the
controller answered, is not the receiving plant's step.) Loop latency: for each fresh input that answers
the plant's own state (:attr:`Input.answers_state`), the wall time from publishing the state of the
stamp's step to the step that applies it (:mod:`hadamard_contact_ros.lockstep.latency`), on
``/diagnostics`` and in the timing summary.

Fault counters go to ``/diagnostics`` at 1 Hz and to the log when the run ends.

Subclasses give the inputs (name -> topic, type, parser), how to publish the state and how to advance.
"""

from __future__ import annotations

import json
import time
from array import array
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from hadamard_contact_ros.lockstep.barrier import Offer, StepBarrier
from hadamard_contact_ros.lockstep.latency import StepLatency
from hadamard_contact_ros.lockstep.params import LoopParams
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.diagnostics import Diagnostics, summary
from hadamard_contact_ros.ros.messages import ClockWriter, Rejected, decoder, step_of
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.throttle import ThrottledLog
from hadamard_contact_ros.ros.ticker import Ticker

EXIT_STALLED = 3


@dataclass(frozen=True)
class Input:
    topic: str
    msg_type: type
    parse: Callable[[Any], Any]
    """Message -> value for :meth:`SteppedPlantNode.advance`; raises :class:`Rejected`."""
    safe: Any = None
    """Free-running watchdog: the value used while this input is older than ``command_timeout``
    (None: no watchdog on this input)."""
    answers_state: bool = True
    """The input answers this plant's own state (its stamp is the step of that state), so the time from
    publishing the state to applying the input is the loop latency (free-running statistics)."""

    def reader(self, ts_ns: int) -> Callable[[Any], tuple[int, Any]]:
        """``data -> (step, value)`` for this input's subscription: decode, take the step from the stamp,
        parse; raises :class:`Rejected` at the first check that fails."""
        decode = decoder(self.msg_type)
        parse = self.parse

        def read(data: Any) -> tuple[int, Any]:
            msg = decode(data)
            return step_of(msg, ts_ns), parse(msg)
        return read


class SteppedPlantNode(Node):
    """Base of the plants; see the module doc."""

    def __init__(self, node_name: str, inputs: dict[str, Input], state_topic: str) -> None:
        super().__init__(node_name)
        self.loop = DeclaredParams(self, LoopParams)
        lp = self.loop.value
        self.ts = 0.0
        self.ts_ns = 0
        self.steps = 0
        self.inputs = inputs
        self.state_topic = state_topic
        self.done = False
        self.exit_code = 0
        self.rejects = ThrottledLog(self.get_logger())
        self.barrier = StepBarrier(inputs)
        self.late_inputs = 0
        self.late_steps = 0
        self._step_ns = array('q')
        """Wall time (monotonic ns) at which each step was published, for the timing summary at the end."""
        self.watchdog_trips = 0
        self.watchdog_steps = 0
        self._tripped: set[str] = set()
        self._arrived: dict[str, float] = {}
        self._fresh: set[str] = set()
        """Free-running: inputs that brought something new since the last tick."""
        self._latest: dict[str, tuple[int, Any]] = {}
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._started = False
        self._t_start = time.monotonic()
        self._last_progress = time.monotonic()
        self._last_send = 0.0
        self._last_wait_log = 0.0
        self._readers = 0
        self._wall0 = 0.0
        self._cpu0 = 0.0
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', qos.CLOCK) if lp.publish_clock else None
        self._clock_writer: ClockWriter | None = None
        for name, spec in inputs.items():
            self.create_subscription(spec.msg_type, spec.topic, self._make_cb(name, spec), qos.LOOP, raw=True)
        self._gate_timer = self.create_timer(0.02, self._start_gate, clock=self._steady)
        self._watch_timer = None
        self.diagnostics = Diagnostics(self, self.counters)

    def counters(self) -> dict[str, int]:
        """Fault counters (``/diagnostics`` and the final log line)."""
        return {'step': self.step, 'rejected': self.rejects.counts['rejected'],
                'future': self.rejects.counts['future'], 'stale': self.rejects.counts['stale'],
                'late': self.late_inputs, 'watchdog_trips': self.watchdog_trips,
                'watchdog_steps': self.watchdog_steps}

    def set_time_grid(self, ts: float, steps: int) -> None:
        """Subclasses call this once their model parameters are declared (before spinning)."""
        self.ts, self.ts_ns, self.steps = ts, int(round(ts * 1e9)), steps
        self._clock_writer = ClockWriter(self.ts_ns)
        self._free_window = max(1, int(round(1.0 / ts)))

    # -- to be provided by subclasses -------------------------------------------------------------
    def publish_state(self, k: int) -> None:
        raise NotImplementedError

    def advance(self, values: dict[str, Any]) -> None:
        """Integrate one period with the inputs of the current step."""
        raise NotImplementedError

    def hold_value(self, name: str) -> Any:
        """Free-running: the value to use for an input that has never arrived."""
        raise NotImplementedError

    # -- protocol ---------------------------------------------------------------------------------
    @property
    def step(self) -> int:
        return self.barrier.step

    def _make_cb(self, name: str, spec: Input):
        read = None

        def cb(data) -> None:
            nonlocal read
            if read is None:  # the time grid is set after the subscriptions are made
                read = spec.reader(self.ts_ns)
            try:
                k, value = read(data)
            except Rejected as e:
                self.rejects.warn('rejected', f'{spec.topic}: rejected message: {e}')
                return
            self._on_input(name, k, value)
        return cb

    def _on_input(self, name: str, k: int, value: Any) -> None:
        if self.loop.value.timing == 'free_running':
            if k > self.step + self._free_window:
                # Free-running plants tick on their own timers, so a command stamped with the other plant's
                # step may be a little ahead; more than 1 s ahead only comes from a wrong or rogue peer.
                self.rejects.warn('future', f'{self.inputs[name].topic}: input for step {k} while at step '
                                  f'{self.step}; refused (more than {self._free_window} steps ahead)')
                return
            prev = self._latest.get(name)
            if prev is None or k >= prev[0]:
                self._latest[name] = (k, value)
                self._fresh.add(name)
            self._arrived[name] = time.monotonic()
            return
        if not self._started or self.done:
            return
        verdict = self.barrier.offer(name, k, value)
        if verdict is Offer.FUTURE:
            self.rejects.warn('future', f'{self.inputs[name].topic}: input for step {k} while at step '
                              f'{self.step}; refused (a peer restarted or runs another experiment?)')
        elif verdict is Offer.STALE:
            self.rejects.warn('stale', f'{self.inputs[name].topic}: input for step {k}, already passed '
                              f'(at step {self.step}); dropped')
        if self.barrier.complete:
            self._do_step(self.barrier.values())

    def _ready_to_start(self) -> list[str]:
        waiting = [f'a publisher on {s.topic}' for s in self.inputs.values()
                   if self.count_publishers(s.topic) < 1]
        need = self.loop.value.min_subscribers
        have = self.count_subscribers(self.state_topic)
        if have < need:
            waiting.append(f'{need} subscribers on {self.state_topic} (have {have})')
        return waiting

    def _start_gate(self) -> None:
        waiting = self._ready_to_start()
        lp = self.loop.value
        now = time.monotonic()
        if waiting:
            if lp.start_timeout > 0 and now - self._t_start > lp.start_timeout:
                self.get_logger().error(f'gave up after {lp.start_timeout:g} s waiting for ' + ', '.join(waiting))
                self.exit_code, self.done = EXIT_STALLED, True
            elif now - self._last_send > 2.0:
                self._last_send = now
                self.get_logger().info('waiting to start for ' + ', '.join(waiting))
            return
        self._gate_timer.cancel()
        self._readers = self.count_subscribers(self.state_topic)
        self._started = True
        self._cpu0 = time.process_time()
        self._wall0 = time.monotonic()
        self._last_progress = self._wall0
        self.get_logger().info(f'starting: {self.steps} steps of {self.ts:g} s ({lp.timing})')
        self._publish(0)
        if lp.timing == 'free_running':
            self._start_ticker(lp)
        else:
            self._watch_timer = self.create_timer(min(0.1, lp.resend_period / 2), self._watch, clock=self._steady)
        if self.steps == 0:
            self._finish()

    def _publish(self, k: int) -> None:
        if k == len(self._step_ns):
            self._step_ns.append(time.monotonic_ns())
        self.publish_state(k)
        if self.clock_pub is not None:
            self.clock_pub.publish(self._clock_writer.fill(k))
        self._last_send = time.monotonic()

    def _do_step(self, values: dict[str, Any]) -> None:
        if self.loop.take_pending():
            self.get_logger().info('timing parameters changed')
        self.advance(values)
        self.barrier.advance()
        self._last_progress = time.monotonic()
        rtf = self.loop.value.real_time_factor
        if rtf > 0.0:
            delay = self._wall0 + self.step * self.ts / rtf - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        self._publish(self.step)
        if self.step >= self.steps:
            self._finish()

    def _finish(self) -> None:
        self.get_logger().info(f'finished at step {self.step} (t = {self.step * self.ts:g} s); '
                               f'rejected inputs: {dict(self.rejects.counts) or 0}, late: {self.late_inputs}; '
                               f'fault counters: {summary(self.counters())}')
        self.get_logger().info('timing ' + json.dumps(self.timing_summary()))
        if self._watch_timer is not None:
            self._watch_timer.cancel()
        if self.ticker is not None:
            self.ticker.stop()
        self.done = True

    def timing_summary(self) -> dict[str, Any]:
        """Steps, wall time, steps/s and the wall-clock step period (median/p99/max, ms) so far."""
        t = self._step_ns
        out: dict[str, Any] = {'steps': len(t) - 1, 'late_inputs': self.late_inputs, 'late_steps': self.late_steps,
                               'cpu_s': time.process_time() - self._cpu0}
        if len(t) >= 2:
            import numpy as np
            d = np.diff(np.frombuffer(t, dtype=np.int64)) / 1e6
            wall = (t[-1] - t[0]) / 1e9
            out.update(wall_s=wall, steps_per_s=(len(t) - 1) / wall if wall > 0 else None,
                       period_ms={'median': float(np.median(d)), 'p99': float(np.percentile(d, 99)),
                                  'max': float(d.max()), 'min': float(d.min())})
        if self.ticker is not None:
            out.update(self.ticker.summary(), latency={n: s.summary() for n, s in self.latency.items()},
                       loop_closed=self.loop_closed)
        return out

    def _watch(self) -> None:
        if self.done:
            return
        lp = self.loop.value
        now = time.monotonic()
        waited = now - self._last_progress
        # Step 0 is still part of the start: its inputs come from nodes that may not have matched every
        # peer yet (the other plant, started a moment later on a loaded machine), so it gets start_timeout.
        limit = lp.stall_timeout if self.step > 0 else lp.start_timeout
        if limit > 0 and waited > limit:
            self.get_logger().error(f'stalled at step {self.step} for {limit:g} s, waiting for '
                                    + ', '.join(self.inputs[n].topic for n in self.barrier.missing()))
            self.exit_code, self.done = EXIT_STALLED, True
            return
        if waited > 1.0 and now - self._last_wait_log > 1.0:
            self._last_wait_log = now
            self.get_logger().warning(f'step {self.step}: waiting {waited:.1f} s for '
                                      + ', '.join(self.inputs[n].topic for n in self.barrier.missing()))
        # Reliable, transient-local QoS delivers the state to every matched reader, late ones included, so
        # a re-publish is only needed for a reader that appeared since (a restarted node) or as a last resort.
        readers = self.count_subscribers(self.state_topic)
        if readers > self._readers or now - self._last_send > lp.resend_period:
            self.get_logger().warning(f'step {self.step}: re-publishing the state '
                                      f'({readers} readers of {self.state_topic}, {self._readers} before)')
            self._publish(self.step)
        self._readers = readers

    def _free_tick(self) -> None:
        if self.done:
            return
        values = {}
        late = False
        timeout = self.loop.value.command_timeout
        for name, spec in self.inputs.items():
            latest = self._latest.get(name)
            # Late = nothing new arrived during the last period. (Each free-running plant counts its own
            # steps from its own start, so an answer stamped with the other plant's step never equals ours.)
            if name not in self._fresh:
                self.late_inputs += 1
                late = True
            values[name] = latest[1] if latest is not None else self.hold_value(name)
            if spec.safe is not None and timeout > 0.0:
                self._watchdog(name, spec, latest, timeout, values)
        # A swap, not a clear: the clock thread steps while the executor's thread adds arrivals.
        fresh, self._fresh = self._fresh, set()
        self._record_latency(fresh)
        self.late_steps += late
        self.advance(values)
        self.barrier.advance()
        self._publish(self.step)
        if self.step >= self.steps:
            self._finish()

    # -- free-running clock and loop latency (the mechanism: :mod:`hadamard_contact_ros.ros.ticker`) ---
    ticker: Ticker | None = None
    latency: dict[str, StepLatency] = {}
    loop_closed: dict[str, int] | None = None

    def _start_ticker(self, lp: LoopParams) -> None:
        self.latency = {n: StepLatency() for n, s in self.inputs.items() if s.answers_state}
        self.ticker = Ticker(self, int(round(self.ts_ns / (lp.real_time_factor or 1.0))), self._free_tick,
                             lp.free_running_clock, on_error=self._tick_failed)
        self.diagnostics.add(self.latency_values)
        self.ticker.start()

    def _tick_failed(self, e: BaseException) -> None:
        self.get_logger().error(f'free-running step {self.step} failed: {e!r}')
        self.exit_code, self.done = 1, True

    def _record_latency(self, fresh: set[str]) -> None:
        """Per fresh input that answers this plant's state ``k``: publication of ``k`` -> this step. Also
        notes the step at which every input had arrived once (the loop closed; steps before it are the
        start-up's, while the other side still starts)."""
        now, j, sent = time.monotonic_ns(), self.step, self._step_ns
        if self.loop_closed is None and len(self._latest) == len(self.inputs):
            self.loop_closed = {'step': j, 'late_steps_before': self.late_steps}
        for name in fresh:
            stats = self.latency.get(name)
            k = self._latest[name][0]
            if stats is not None and 0 <= k < len(sent) and k <= j:
                stats.add(k, j, sent[k], now)

    def latency_values(self) -> dict[str, str]:
        """``/diagnostics`` values: per input, the loop latency's median / p99 / max (ms) so far."""
        out = {}
        for name, s in self.latency.items():
            m = s.wall.summary_ms()
            for q in ('median', 'p99', 'max'):
                out[f'latency_{name}_{q}_ms'] = 'n/a' if m[q] is None else f'{m[q]:.3f}'
        if self.ticker is not None:
            out['skipped_periods'] = str(self.ticker.skipped_periods)
        return out

    def _watchdog(self, name: str, spec: Input, latest: tuple[int, Any] | None, timeout: float,
                  values: dict[str, Any]) -> None:
        """Replace a too-old input by its safe value (free-running); log the trip and the recovery."""
        rtf = self.loop.value.real_time_factor or 1.0
        age = (time.monotonic() - self._arrived.get(name, self._wall0)) * rtf  # in simulated seconds
        if age > timeout:
            values[name] = spec.safe
            self.watchdog_steps += 1
            if name not in self._tripped:
                self._tripped.add(name)
                self.watchdog_trips += 1
                self.get_logger().error(f'watchdog: no {spec.topic} for {age:.3f} s (> command_timeout '
                                        f'{timeout:g} s) at step {self.step}; applying {spec.safe!r} (the safe '
                                        f'state) until fresh inputs arrive')
        elif name in self._tripped:
            self._tripped.discard(name)
            self.get_logger().warning(f'watchdog: fresh {spec.topic} again at step {self.step}; resuming '
                                      f'({self.watchdog_steps} steps at the safe value so far)')
