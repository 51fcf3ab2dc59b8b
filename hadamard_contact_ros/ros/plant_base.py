"""The time-keeping side of the loop: a managed plant node that steps in lockstep or free-running.

Lockstep (default): publish the state of step ``k``, wait until every input of ``k`` is in (a
:class:`StepBarrier`), advance, repeat; after ``N = duration/Ts`` steps publish the last state and exit 0.
A waiting plant says what it waits for, re-publishes its state, and exits 3 after ``stall_timeout``.
Free-running: the plant's clock (:mod:`.ticker`) steps it every ``Ts / real_time_factor`` with the newest
input of each kind that the stamp window admits (:class:`~hadamard_contact_ros.lockstep.admission.FreeWindow`);
a watchdog replaces a command older than ``command_timeout`` by its safe value (zero force). Every input
is taken from one publisher (:mod:`.input_guard`). Fault counters and the loop latency go to
``/diagnostics`` and, at the end, to the ``counters {...}`` and ``timing {...}`` lines the runner reads.

Subclasses give the inputs (name -> topic, type, parser), how to publish the state and how to advance.
The protocol is in docs/lockstep.md and docs/design.md, the transitions in docs/lifecycle.md, the guards
in docs/reliability.md.
"""

from __future__ import annotations

import json
import time
from array import array
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from hadamard_contact_ros.lockstep.admission import FreeWindow, Pin, Stamp, timeout_steps
from hadamard_contact_ros.lockstep.barrier import Offer, StepBarrier
from hadamard_contact_ros.lockstep.grid import period_ns
from hadamard_contact_ros.lockstep.latency import StepLatency
from hadamard_contact_ros.lockstep.params import LoopParams
from hadamard_contact_ros.ros import qos
from hadamard_contact_ros.ros.diagnostics import Diagnostics, summary
from hadamard_contact_ros.ros.input_guard import EXIT_FOREIGN, PublisherGuard
from hadamard_contact_ros.ros.managed import ManagedNode
from hadamard_contact_ros.ros.messages import ClockWriter, Rejected, decoder, step_of
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.throttle import ThrottledLog
from hadamard_contact_ros.ros.ticker import Ticker

EXIT_STALLED = 3
START_EARLY = 0.02
"""Seconds before ``start_time`` at which the steady-clock timer wakes the plant, which then waits for it."""
LONG_PERIODS = 4
"""A step period longer than this many sample times is listed in the timing summary (``long_periods``)."""
MAX_LONG_PERIODS = 100
"""At most this many of the longest periods are listed."""

START_SPIN = 0.004
"""The last seconds before ``start_time``, waited for by polling the clock rather than sleeping (the wake-up
from a sleep comes up to a few ms late on a loaded machine)."""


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


def long_periods(step_ns: Any, periods_ms: Any, limit_ms: float, most: int = MAX_LONG_PERIODS) -> list[list[float]]:
    """The periods ``periods_ms`` (``diff(step_ns)`` in ms, of the step instants ``step_ns``, monotonic ns)
    longer than ``limit_ms``: at most ``most`` of the longest, in time order, each as [its end on the
    monotonic clock in s, its length in ms]. Where a stall was, to set beside what else the machine did then
    (``bench.wakeup``)."""
    import numpy as np
    long = np.flatnonzero(periods_ms > limit_ms)
    long = np.sort(long[np.argsort(periods_ms[long], kind='stable')[::-1][:most]])
    return [[float(step_ns[i + 1]) / 1e9, float(periods_ms[i])] for i in long]


class SteppedPlantNode(ManagedNode):
    """Base of the plants; see the module doc."""

    def __init__(self, node_name: str, inputs: dict[str, Input], state_topic: str) -> None:
        super().__init__(node_name)
        self.ts = 0.0
        self.ts_ns = 0
        self.steps = 0
        self.inputs = inputs
        self.state_topic = state_topic
        self.done = False
        self.exit_code = 0
        self._gate_timer: Timer | None = None
        self._watch_timer: Timer | None = None
        self._started = False

    def configure(self) -> None:
        """Parameters, the ``/clock`` publisher, the input subscriptions, ``~/ready`` and the diagnostics;
        subclasses then declare their model and call :meth:`set_time_grid`."""
        self.loop = DeclaredParams(self, LoopParams)
        lp = self.loop.value
        self.rejects = ThrottledLog(self.get_logger())
        self.barrier = StepBarrier(self.inputs)
        self.late_inputs = 0
        self.late_steps = 0
        self._step_ns = array('q')
        """Wall time (monotonic ns) at which each step was published, for the timing summary at the end."""
        self._first_wall = 0.0
        """System time (s since the epoch) at which step 0 was published (the common start of the plants)."""
        self.watchdog_trips = 0
        self.watchdog_steps = 0
        self.failed = False
        self._tripped: set[str] = set()
        self._windows: dict[str, FreeWindow] = {}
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
        self.clock_pub = (self.create_lifecycle_publisher(ClockMsg, '/clock', qos.CLOCK) if lp.publish_clock
                          else None)
        self._clock_writer: ClockWriter | None = None
        profile = qos.LATEST if lp.timing == 'free_running' else qos.LOOP
        for name, spec in self.inputs.items():
            self.create_subscription(spec.msg_type, spec.topic, self.gated(spec.topic, self._make_cb(name, spec)),
                                     profile, raw=True)
        self.guard = PublisherGuard(self, [s.topic for s in self.inputs.values()], lp.expected_publishers,
                                    self._fail)
        self.create_service(Trigger, '~/ready', self._on_ready)
        self.diagnostics = Diagnostics(self, self.counters)

    def activate(self) -> None:
        """Start (after the start gate, at ``start_time``), or resume after a :meth:`deactivate`."""
        self.loop.take_pending()  # start_time, set while inactive
        if self._started:
            self._resume()
            return
        self._t_start = time.monotonic()
        self._gate_timer = self.create_timer(0.02, self._start_gate, clock=self._steady)

    def deactivate(self) -> None:
        """The safe state: stop stepping (simulated time stands still, no force acts) and forget the inputs
        held, so a resumed plant applies the safe value (zero actuator force) until fresh commands arrive."""
        for t in (self._gate_timer, self._watch_timer):
            if t is not None:
                t.cancel()
        if self.ticker is not None:
            self.ticker.stop()
        self._latest.clear()
        self._fresh.clear()
        self.get_logger().info(f'deactivated at step {self.step}: stepping stopped, held inputs dropped')

    def release(self) -> None:
        """Cleanup/shutdown: the timers go with the other entities; a new configure starts from step 0."""
        if self.ticker is not None:
            self.ticker.stop()
        self._gate_timer = self._watch_timer = self.ticker = None
        self._started = False

    def _resume(self) -> None:
        free = self.loop.value.timing == 'free_running'
        if self.done or (self.ticker if free else self._watch_timer) is None:
            return
        self._last_progress = time.monotonic()
        self._wall0 = self._last_progress - self.step * self.ts / (self.loop.value.real_time_factor or 1.0)
        if free:
            self._start_ticker(self.loop.value)
        else:
            self._publish(self.step)
            assert self._watch_timer is not None  # lockstep: checked above
            self._watch_timer.reset()
        self.get_logger().info(f'resumed at step {self.step}')

    def _on_ready(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """``~/ready`` (std_srvs/Trigger): success once every input has a publisher and the state its
        subscribers (what the start gate waits for); else the message says what is missing."""
        waiting = self._ready_to_start()
        response.success = not waiting
        response.message = 'waiting for ' + ', '.join(waiting) if waiting else 'ready'
        return response

    def counters(self) -> dict[str, int]:
        """Fault counters (``/diagnostics`` and the final log line)."""
        return {'step': self.step, 'rejected': self.rejects.counts['rejected'],
                'future': self.rejects.counts['future'], 'stale': self.rejects.counts['stale'],
                'foreign_publisher': self.rejects.counts['foreign_publisher'],
                'unidentified_publisher': self.rejects.counts['unidentified_publisher'], 'late': self.late_inputs,
                'watchdog_trips': self.watchdog_trips, 'watchdog_steps': self.watchdog_steps,
                'late_steps': self.late_steps}

    def set_time_grid(self, ts: float, steps: int) -> None:
        """Subclasses call this once their model parameters are declared (before spinning)."""
        self.ts, self.ts_ns, self.steps = ts, period_ns(ts), steps
        self._clock_writer = ClockWriter(self.ts_ns)
        lp = self.loop.value
        max_age = timeout_steps(lp.command_timeout, ts)
        self._windows = {n: FreeWindow(lp.max_lead_steps, max_age if s.safe is not None else None)
                         for n, s in self.inputs.items()}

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
            if self.guard.admit(spec.topic) is not Pin.ACCEPTED:
                self.rejects.warn(*self.guard.refusal(spec.topic))
                return
            self._on_input(name, k, value)
        return cb

    def _fail(self, text: str) -> None:
        """Stop with :data:`EXIT_FOREIGN` (a foreign publisher on an input the run names)."""
        self.get_logger().error(text)
        if not self.done:
            self.exit_code = EXIT_FOREIGN
        self.done = self.failed = True

    def _on_input(self, name: str, k: int, value: Any) -> None:
        if self.loop.value.timing == 'free_running':
            window = self._windows[name]
            verdict: Stamp | Offer = window.offer(self.step, k)
            if verdict is Stamp.ACCEPTED:
                self._latest[name] = (k, value)
                self._fresh.add(name)
            elif verdict is not Stamp.DUPLICATE:
                self.rejects.warn(verdict.value, f'{self.inputs[name].topic}: input for step {k} while at step '
                                  f'{self.step}, holding step {window.held}; refused (taken: newer than the held '
                                  f'one, at most {window.lead} ahead, at most {window.max_age} behind)')
            return
        if not self._started or self.done:
            return
        verdict = self.barrier.offer(name, k, value)
        if verdict is Offer.EARLY:
            self.rejects.warn('future', f'{self.inputs[name].topic}: input for step {k}, refused: one came ahead '
                              f'of this step before (not from the graph: which one is genuine is unknown)')
        elif verdict is Offer.FUTURE:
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
        if not waiting:  # each input from its one publisher (a foreign one makes the guard stop the plant)
            waiting = [f'{s.topic} from {self.guard.pins[s.topic].expected or "one publisher"}'
                       for s in self.inputs.values() if self.guard.refresh(s.topic) is not Pin.ACCEPTED]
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
        assert self._gate_timer is not None  # the timer that calls this
        self._gate_timer.cancel()
        delay = lp.start_time - time.time()
        if delay > START_EARLY:
            # Wake a little early on the steady clock, then wait for the start instant itself.
            self._gate_timer = self.create_timer(delay - START_EARLY, self._start_at, clock=self._steady)
            return
        self._start()

    def _start_at(self) -> None:
        assert self._gate_timer is not None  # the timer that calls this
        self._gate_timer.cancel()
        start = self.loop.value.start_time
        if start - time.time() > START_SPIN:
            time.sleep(start - time.time() - START_SPIN)
        while time.time() < start:  # the last START_SPIN s: a sleep's wake-up may come a few ms late
            pass
        self._start()

    def _start(self) -> None:
        """Step 0: publish the first state, start the timer of the timing mode."""
        lp = self.loop.value
        self._started = True
        self._cpu0 = time.process_time()
        self._wall0 = time.monotonic()
        self._last_progress = self._wall0
        self._first_wall = time.time()
        self._publish(0)  # first, so that step 0 goes out at the start instant; the bookkeeping follows
        self._readers = self.count_subscribers(self.state_topic)
        late = f', {(self._first_wall - lp.start_time) * 1e3:.3f} ms after start_time' if lp.start_time > 0 else ''
        self.get_logger().info(f'starting: {self.steps} steps of {self.ts:g} s ({lp.timing}){late}')
        if lp.timing == 'free_running':
            self._start_ticker(lp, int(round(lp.start_time * 1e9)) if lp.start_time > 0 else None)
        else:
            self._watch_timer = self.create_timer(min(0.1, lp.resend_period / 2), self._watch, clock=self._steady)
        if self.steps == 0:
            self._finish()

    def _publish(self, k: int) -> None:
        if k == len(self._step_ns):
            self._step_ns.append(time.monotonic_ns())
        self.publish_state(k)
        if self.clock_pub is not None:
            assert self._clock_writer is not None  # set_time_grid comes before any step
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
        self.get_logger().info('counters ' + json.dumps(self.counters()))
        if self._watch_timer is not None:
            self._watch_timer.cancel()
        if self.ticker is not None:
            self.ticker.stop()
        self.done = True

    def timing_summary(self) -> dict[str, Any]:
        """Steps, wall time, steps/s and the wall-clock step period (median/p99/max, ms) so far."""
        t = self._step_ns
        out: dict[str, Any] = {'steps': len(t) - 1, 'late_inputs': self.late_inputs, 'late_steps': self.late_steps,
                               'cpu_s': time.process_time() - self._cpu0, 'start_time': self.loop.value.start_time,
                               'first_step_wall': self._first_wall}
        if len(t) >= 2:
            import numpy as np
            ns = np.frombuffer(t, dtype=np.int64)
            d = np.diff(ns).astype(np.float64) / 1e6
            wall = (t[-1] - t[0]) / 1e9
            out.update(wall_s=wall, steps_per_s=(len(t) - 1) / wall if wall > 0 else None,
                       period_ms={'median': float(np.median(d)), 'p99': float(np.percentile(d, 99)),
                                  'max': float(d.max()), 'min': float(d.min())})
            out['long_periods'] = long_periods(ns, d, LONG_PERIODS * self.ts * 1e3)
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

    def _free_tick(self, periods: int = 1) -> None:
        """The steps of ``periods`` grid periods (more than one after the clock fell behind): the first on
        what arrived, the rest on the same inputs, each counted late."""
        for _ in range(periods):
            if self.done:
                return
            self._free_step()

    def _free_step(self) -> None:
        values = {}
        late = False
        timeout = self.loop.value.command_timeout
        for name, spec in self.inputs.items():
            latest = self._latest.get(name)
            # Late = nothing new arrived during the last period (the answer's stamp need not be ours: a
            # hand-started plant counts its steps from its own start).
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

    def _start_ticker(self, lp: LoopParams, origin_ns: int | None = None) -> None:
        """The free-running clock, at the start (on the grid of ``start_time``, where set) or again on a
        resume (the statistics go on)."""
        if self.ticker is None:
            self.latency = {n: StepLatency() for n, s in self.inputs.items() if s.answers_state}
            self.diagnostics.add(self.latency_values)
        self.ticker = Ticker(self, int(round(self.ts_ns / (lp.real_time_factor or 1.0))), self._free_tick,
                             lp.free_running_clock, on_error=self._tick_failed, origin_ns=origin_ns)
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
        age = self._windows[name].age_steps(self.step) * self.ts  # simulated seconds since the held stamp
        if age > timeout + 1e-12:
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
