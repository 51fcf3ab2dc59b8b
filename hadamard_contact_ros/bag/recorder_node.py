"""``bag_recorder``: record topics to a rosbag2 bag (mcap or sqlite3), losing nothing.

Run: ``bag_recorder -o runs/run1 /master/state /slave/state`` (``-a`` for all, ``-e REGEX``, ``-x REGEX``,
``-s sqlite3``, ...), or the same as parameters (``--ros-args -p topics:="['/master/state']"``); a CLI
option overrides its parameter. Each selected topic is subscribed once discovery shows a publisher: raw
(the CDR bytes go to the bag untouched), keep-all, with the reliability and durability its publishers
offer; its type, type hash and offered QoS go into the bag. The recorder prints ``recording N topics to
PATH`` once every ``wait_for_topics`` topic is matched, flushes every ``flush_period`` s, takes what is
still queued on SIGINT/SIGTERM and ends with ``recorded M messages on N topics to PATH (lost L)``, ``L``
the losses the middleware reported. Bag time (``bag_time``: receipt or header stamp), what it can lose
and when, and the private rclpy routes it takes where the public ones cost more (the sweep of
:mod:`hadamard_contact_ros.ros.sweep`, polled event statuses, rclpy's own ``/clock`` subscription
dropped): docs/bags.md.
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, cast

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import EventHandler, QoSSubscriptionEventType, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import qos_policy_name_from_kind
from rclpy.time import Time

from hadamard_contact_ros.bag.cli_args import overrides
from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.bag.ros_types import ensure_definition, message_class, qos_to_dict, request_qos
from hadamard_contact_ros.bag.topic_filter import TopicFilter
from hadamard_contact_ros.bag.writer import BagWriter, Connection
from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import param
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.realtime import demote_and_log, keep_demoting
from hadamard_contact_ros.ros.runtime import StartupError, main_of
from hadamard_contact_ros.ros.sweep import sweep

CLOCK_TOPIC = '/clock'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'


def stamp_ns(data: bytes) -> int:
    """The time that leads a serialized message (CDR, either byte order) in nanoseconds: a
    ``rosgraph_msgs/Clock``'s clock, or the stamp of a message whose first field is a ``std_msgs/Header``
    (a ``builtin_interfaces/Time`` ``sec: int32, nanosec: uint32`` right after the 4-byte encapsulation)."""
    sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nanosec


def set_nice(value: int) -> str | None:
    """Give every thread of this process the nice value ``value``; the error text if refused, else None.

    Linux keeps a nice value per thread, and the middleware's threads (the shared-memory and UDP receive
    threads that take samples off the transport) exist before the node reads its parameters, so each task
    of ``/proc/self/task`` is set; threads started later inherit the value."""
    try:
        tids = [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        tids = [0]
    for tid in tids:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, value)
        except ProcessLookupError:
            continue  # a thread that ended meanwhile
        except OSError as e:
            return f'cannot set nice {value}: {e.strerror}'
    return None


def is_stamped(cls: type) -> bool:
    """Whether messages of the rclpy class ``cls`` begin with a ``std_msgs/Header``."""
    fields = iter(cls.get_fields_and_field_types().values())  # type: ignore[attr-defined]  # generated, untyped
    return next(fields, None) == 'std_msgs/Header'


@dataclass(frozen=True)
class RecorderParams:
    topics: tuple = param((), 'topics to record (names are resolved and remapped like any topic)')
    all_topics: bool = param(False, 'record every topic (hidden ones only with include_hidden_topics)')
    regex: str = param('', 'also record topics matching this regular expression (re.search)')
    exclude_topics: tuple = param((), 'never record these topics')
    exclude_regex: str = param('', 'never record topics matching this regular expression')
    include_hidden_topics: bool = param(False, 'let all_topics/regex take hidden topics (a part starting with _)')
    wait_for_topics: tuple = param((), 'topics that must be subscribed and matched before the ready line')
    ready_timeout: float = param(0.0, 'exit 1 if not ready after this long (0: wait forever)', unit='s',
                                 low=0.0)
    ready_file: str = param('', 'touch this file when ready (besides the ready line on stdout)')
    output_dir: str = param('.', 'folder in which the bag directory is created')
    bag_name: str = param('', 'bag directory name (default rosbag2_YYYY_MM_DD-HH_MM_SS, as rosbag2)')
    storage: str = param('mcap', 'storage plugin', choices=('mcap', 'sqlite3'))
    compression: str = param('none', 'compressor', choices=('none', 'zstd'))
    compression_mode: str = param('', "'' picks chunk for mcap, message for sqlite3",
                                  choices=('', 'chunk', 'message', 'file'))
    max_bag_size: int = param(0, 'start a new storage file at this size (0: never)', unit='B', low=0)
    max_bag_duration: float = param(0.0, 'start a new storage file after this much bag time (0: never)',
                                    unit='s', low=0.0)
    chunk_size: int = param(1 << 20, 'mcap chunk size', unit='B', low=1024, high=1 << 30)
    flush_period: float = param(0.25, 'write data and metadata.yaml to disk this often', unit='s',
                                low=0.01, high=60.0)
    discovery_period: float = param(0.1, 'poll the graph for new topics this often', unit='s', low=0.01,
                                    high=60.0)
    nice: int = param(0, 'nice value of every thread of the process, the middleware receive threads included '
                      '(0: as started; below the current value needs CAP_SYS_NICE)', low=-20, high=19,
                      read_only=True)
    bag_time: str = param('receipt', 'bag time of a message whose first field is a std_msgs/Header: its '
                          'receipt time or its header stamp (/clock: always its own time)',
                          choices=('receipt', 'header'), read_only=True)


def add_cli(parser: argparse.ArgumentParser) -> None:
    """``ros2 bag record``-like options before ``--ros-args``; each overrides its parameter."""
    parser.add_argument('topics', nargs='*', help='topics to record')
    parser.add_argument('-a', '--all', dest='all_topics', action='store_true', default=None)
    parser.add_argument('-e', '--regex')
    parser.add_argument('-x', '--exclude-regex')
    parser.add_argument('--exclude-topics', nargs='+')
    parser.add_argument('--include-hidden-topics', action='store_true', default=None)
    parser.add_argument('-o', '--output', help='bag directory to create (sets output_dir and bag_name)')
    parser.add_argument('-s', '--storage', choices=('mcap', 'sqlite3'))
    parser.add_argument('--compression-format', dest='compression', choices=('none', 'zstd'))
    parser.add_argument('--compression-mode', choices=('chunk', 'message', 'file'))
    parser.add_argument('-b', '--max-bag-size', type=int, metavar='BYTES')
    parser.add_argument('-d', '--max-bag-duration', type=float, metavar='S')
    parser.add_argument('--wait-for-topics', nargs='+')
    parser.add_argument('--ready-file')
    parser.add_argument('--ready-timeout', type=float, metavar='S')
    parser.add_argument('--flush-period', type=float, metavar='S')
    parser.add_argument('--bag-time', choices=('receipt', 'header'),
                        help='bag time of stamped messages (default: receipt)')


_CLI_NAMES = ('topics', 'all_topics', 'regex', 'exclude_regex', 'exclude_topics', 'include_hidden_topics',
              'output_dir', 'bag_name', 'storage', 'compression', 'compression_mode', 'max_bag_size',
              'max_bag_duration', 'wait_for_topics', 'ready_file', 'ready_timeout', 'flush_period', 'bag_time')


def _cli_overrides(opts: argparse.Namespace | None) -> list:
    if opts is None:
        return []
    opts = argparse.Namespace(**vars(opts))
    if not opts.topics:
        opts.topics = None  # no positional topics: keep the parameter
    if opts.output:
        out = Path(opts.output)
        opts.output_dir, opts.bag_name = str(out.parent), out.name
    return overrides(opts, _CLI_NAMES)


class BagRecorder(Node):
    """See the module doc."""

    def __init__(self, opts: argparse.Namespace | None = None) -> None:
        super().__init__('bag_recorder', parameter_overrides=_cli_overrides(opts))
        self.p: RecorderParams = DeclaredParams(self, RecorderParams).value
        p = self.p
        resolve = self.resolve_topic_name
        self.filter = TopicFilter.make([resolve(t) for t in p.topics], p.all_topics, p.regex,
                                       [resolve(t) for t in p.exclude_topics], p.exclude_regex,
                                       p.include_hidden_topics)
        self.wait_for = [resolve(t) for t in p.wait_for_topics]
        for t in self.wait_for:
            if not self.filter(t):
                raise ParameterError(f'wait_for_topics: {t} is not selected for recording; add it to topics')
        if p.nice:
            refused = set_nice(p.nice)
            if refused:
                self.get_logger().warning(f'{refused}; recording at nice {os.getpriority(os.PRIO_PROCESS, 0)}')
        demote_and_log(self)  # under SCHED_FIFO: Fast DDS's writer threads as normal ones
        name = p.bag_name or datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
        self.path = Path(p.output_dir) / name
        try:
            self.bag = BagWriter(self.path, p.storage, None if p.compression == 'none' else p.compression,
                                 p.compression_mode or None, chunk_size=p.chunk_size, max_bag_size=p.max_bag_size,
                                 max_bag_duration_ns=int(p.max_bag_duration * 1e9),
                                 custom_data={'recorder': 'hadamard_contact_ros bag_recorder'})
        except BagError as e:
            raise StartupError(str(e)) from None
        self.done = False
        self.exit_code = 0
        self.ready = False
        self.received = 0
        self.swept = 0
        """Messages taken by the sweep rather than an executor event (a measure of missed events)."""
        self.lost = 0
        self._last_rx = time.monotonic()
        self._started = time.monotonic()
        self._last_wait_note = self._started
        self._subs: dict[str, Any] = {}
        self._lost_handlers: list[tuple[str, Any]] = []
        self._skipped: set[str] = set()
        # self._clock: the node's ROSClock (rclpy's Node keeps it there; get_clock() returns it)
        self._sim_time = self._clock.ros_time_is_active
        self._by_stamp = p.bag_time == 'header'
        self._tick_ns: int | None = None
        """Sim time from the recorded /clock, once it is recorded (None: the node's clock)."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p.discovery_period, self._discover, clock=steady)
        self.create_timer(p.flush_period, self._flush, clock=steady)
        self.create_timer(0.05, self._sweep, clock=steady)
        keep_demoting(self)  # (threads Fast DDS starts later, too)
        self._discover()

    # -- discovery ---------------------------------------------------------------------------------------
    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._subs or name in self._skipped or not self.filter(name):
                continue
            if len(types) != 1:
                self.get_logger().warning(f'{name} has several types {types}; not recorded')
                self._skipped.add(name)
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue  # subscribers only: wait for a publisher, whose QoS we record
            try:
                self._subscribe(name, types[0], infos)
            except BagError as e:
                self.get_logger().error(f'{name} not recorded: {e}')
                self._skipped.add(name)
        self._check_ready()

    def _subscribe(self, name: str, msgtype: str, infos: list[Any]) -> None:
        cls = message_class(msgtype)
        offers = [i.qos_profile for i in infos]
        given = str(infos[0].topic_type_hash)
        # None when the middleware gave none: the writer computes it
        type_hash = given if given.startswith('RIHS01_') and not set(given[7:]) <= {'0'} else None
        conn = self.bag.add_connection(name, msgtype, [qos_to_dict(q) for q in offers], type_hash,
                                       msgdef=ensure_definition(msgtype))
        events = SubscriptionEventCallbacks(message_lost=lambda ev: None)
        is_clock = (name, msgtype) == (CLOCK_TOPIC, CLOCK_TYPE)
        if is_clock:
            on_data = self._on_clock
        elif self._by_stamp and is_stamped(cls):
            on_data = self._on_stamped
        else:
            on_data = self._on_message

        def on_raw(data: bytes) -> None:
            on_data(conn, data)
        sub = self.create_subscription(cls, name, on_raw, request_qos(offers), raw=True, event_callbacks=events)
        # The event statuses (message lost, and rclpy's default incompatible QoS/type handlers) are polled
        # in the flush timer instead of being left to the executor: under a flood the EventsExecutor
        # (rclpy 7.1) kept re-dispatching message_lost with no change and never returned from spin_once,
        # so the recorder hung on SIGINT. rclpy has no public call that reads a status outside an executor,
        # hence the private flag in _poll_lost; the public alternative, the SingleThreadedExecutor, costs
        # more CPU per message (module doc).
        for handler in cast('list[EventHandler]', sub.event_handlers):  # rclpy 7.1 annotates the list as one
            self.remove_waitable(handler)
            self._lost_handlers.append((name, handler))
        self._subs[name] = sub
        self.get_logger().info(f'subscribed to {name} ({msgtype})')
        if is_clock:
            self._tick_ns = self._clock.now().nanoseconds
            self._drop_time_source_subscription()

    def _drop_time_source_subscription(self) -> None:
        """With /clock recorded, the recorded ticks drive the clock: rclpy's TimeSource subscription to the
        same topic would deliver every tick a second time.

        rclpy offers no public way to keep sim time and drop that subscription (switching ``use_sim_time``
        off would, but then the node reports a parameter it does not follow), hence the private attribute.
        The second delivery costs about 20 us per tick, almost as much as recording a message
        (``python -m bench.recorder --only cpu``: ``events + time source``)."""
        source = getattr(self, '_time_source', None)
        sub = getattr(source, '_clock_sub', None)
        if self._tick_ns is not None and source is not None and sub is not None:
            self.destroy_subscription(sub)
            source._clock_sub = None  # rclpy subscribes again if use_sim_time is switched off and on

    def _poll_lost(self) -> None:
        """Take each subscription's event statuses: count lost messages, warn about incompatibilities."""
        for topic, handler in self._lost_handlers:
            handler._ready_to_take_data = True  # take the status now (rcl_take_event), ready or not
            try:
                ev = handler.take_data()
            except Exception:  # noqa: BLE001 - a status we cannot read must not stop the recording
                continue
            n = int(getattr(ev, 'total_count_change', 0) or 0)
            if n <= 0:
                continue
            kind = handler.event_type
            if kind == QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST:
                self.lost += n
                self.get_logger().error(f'{topic}: the middleware reports {n} message(s) lost '
                                        f'({self.lost} in all)')
            elif kind == QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_INCOMPATIBLE_QOS:
                policy = qos_policy_name_from_kind(ev.last_policy_kind)
                self.get_logger().error(f'{topic}: a publisher offers QoS incompatible with the recording '
                                        f'({policy}); its messages are NOT recorded')
            elif kind == QoSSubscriptionEventType.RCL_SUBSCRIPTION_INCOMPATIBLE_TYPE:
                self.get_logger().error(f'{topic}: a publisher has another type; its messages are NOT recorded')

    def _check_ready(self) -> None:
        if self.ready:
            return
        missing = [t for t in self.wait_for if not (t in self._subs and self._subs[t].get_publisher_count())]
        if not missing:
            self.ready = True
            print(f'recording {len(self._subs)} topics to {self.path}', flush=True)
            self.get_logger().info(f'ready: recording {sorted(self._subs)}')
            if self.p.ready_file:
                Path(self.p.ready_file).touch()
            return
        now = time.monotonic()
        if self.p.ready_timeout and now - self._started > self.p.ready_timeout:
            print(f'bag_recorder: not ready after {self.p.ready_timeout:g} s; still waiting for '
                  f'{", ".join(missing)}', file=sys.stderr, flush=True)
            self.exit_code, self.done = 1, True
        elif now - self._last_wait_note > 5.0:
            self._last_wait_note = now
            self.get_logger().info(f'waiting for {", ".join(missing)}')

    # -- data --------------------------------------------------------------------------------------------
    def _on_clock(self, conn: Connection, data: bytes) -> None:
        """A recorded /clock tick, at its own time with sim time or ``bag_time: header`` (else at receipt);
        with sim time it also sets the node's clock."""
        if self._sim_time or self._by_stamp:
            try:
                t = stamp_ns(data)
            except (struct.error, IndexError):
                t = -1  # not a Clock after all: keep the time we have, record the bytes anyway
            if t >= 0:
                if self._sim_time:
                    self._tick_ns = t
                    self._clock.set_ros_time_override(Time(nanoseconds=t, clock_type=self._clock.clock_type))
                self._write(conn, t, data)
                return
        self._on_message(conn, data)

    def _on_stamped(self, conn: Connection, data: bytes) -> None:
        """A message that begins with a std_msgs/Header, recorded at its header stamp (``bag_time: header``);
        one whose bytes hold no valid stamp (short, negative) gets its receipt time."""
        try:
            t = stamp_ns(data)
        except (struct.error, IndexError):
            t = -1
        if t >= 0:
            self._write(conn, t, data)
        else:
            self._on_message(conn, data)

    def _on_message(self, conn: Connection, data: bytes) -> None:
        """A message recorded at its receipt time."""
        # The ROS clock is the system clock unless sim time is active; time_ns() is 40x cheaper than now().
        if not self._sim_time:
            t = time.time_ns()
        else:
            t = self._tick_ns if self._tick_ns is not None else self._clock.now().nanoseconds
        self._write(conn, t, data)

    def _write(self, conn: Connection, t: int, data: bytes) -> None:
        try:
            self.bag.write(conn, t, data)
        except (BagError, OSError) as e:
            self._fail(f'cannot write to {self.path}: {e}')
            return
        self.received += 1
        self._last_rx = time.monotonic()

    def _sweep(self) -> None:
        """Take what the executor was not told about (see :mod:`hadamard_contact_ros.ros.sweep`)."""
        if not self.bag.closed:
            self.swept += sweep(self)

    def _flush(self) -> None:
        self._sim_time = self._clock.ros_time_is_active  # use_sim_time may be switched at run time
        if self._sim_time:
            self._drop_time_source_subscription()
        if self.bag.closed:
            return
        self._poll_lost()
        try:
            self.bag.flush()
        except (BagError, OSError) as e:
            self._fail(f'cannot flush {self.path}: {e}')

    def _fail(self, text: str) -> None:
        if not self.done:
            print(f'bag_recorder: {text}', file=sys.stderr, flush=True)
        self.exit_code, self.done = 1, True

    def drained(self) -> bool:
        """For the runtime's draining shutdown: nothing arrived for a little while, nothing left unread."""
        self._sweep()
        return time.monotonic() - self._last_rx > 0.3

    def close(self) -> None:
        if self.bag.closed:
            return
        self._sweep()  # whatever is still queued in the readers goes into the bag too
        self._poll_lost()
        for _, handler in self._lost_handlers:  # destroy_node() expects to find them among the waitables
            self.add_waitable(handler)
        self._lost_handlers.clear()
        if self.lost:
            self.bag.custom_data['messages_lost'] = str(self.lost)
        self.bag.close()
        if self.swept:
            self.get_logger().info(f'{self.swept} messages were taken by the periodic sweep')
        print(f'recorded {self.bag.message_count} messages on {len(self._subs)} topics to {self.path} '
              f'(lost {self.lost})', flush=True)


main = main_of(BagRecorder, extra=add_cli, drain_on_signal=True, prog='bag_recorder')

if __name__ == '__main__':
    main()
