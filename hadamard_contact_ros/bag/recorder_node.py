"""``bag_recorder``: record topics to a rosbag2 bag (mcap or sqlite3), losing nothing.

Run: ``bag_recorder --ros-args -p topics:="['/master/state', '/slave/state']" -p bag_name:=run1``
(or ``-p all_topics:=true``, ``-p regex:='^/(master|slave)/'``, ``-p use_sim_time:=true``).

* Discovery polls the graph every ``discovery_period`` s (as rosbag2 does) and subscribes to each selected
  topic once it has a publisher, with ``raw=True`` (the CDR bytes go to the bag untouched), KEEP_ALL
  history and the reliability/durability the publishers offer. Each topic's type, type hash (from the
  publisher's endpoint info) and offered QoS profiles go into the bag.
* Timestamps are the node's clock at receipt: sim time with ``use_sim_time``.
* The bag is flushed every ``flush_period`` s (steady clock): a SIGKILL loses at most that much. SIGINT or
  SIGTERM first takes what is still queued for the recorder, then closes the bag.
* Ready line: once every topic of ``wait_for_topics`` is subscribed and matched to a publisher (at once
  if the list is empty, after the first discovery pass), it prints ``recording N topics to PATH`` on
  stdout (and touches ``ready_file`` if set). Experiment scripts wait for it before starting the plants.
* Loss: message-lost events of the middleware are counted and reported; the final line is
  ``recorded M messages on N topics to PATH (lost L)``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node

from hadamard_contact_ros.bag.errors import BagError
from hadamard_contact_ros.ros.sweep import sweep
from hadamard_contact_ros.bag.ros_types import ensure_definition, message_class, qos_to_dict, request_qos
from hadamard_contact_ros.bag.topic_filter import TopicFilter
from hadamard_contact_ros.bag.writer import BagWriter, Connection
from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import param
from hadamard_contact_ros.ros.params import DeclaredParams
from hadamard_contact_ros.ros.runtime import StartupError, main_of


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


class BagRecorder(Node):
    """See the module doc."""

    def __init__(self) -> None:
        super().__init__('bag_recorder')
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
        self._matched: dict[str, int] = {}
        self._skipped: set[str] = set()
        self._clock = self.get_clock()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p.discovery_period, self._discover, clock=steady)
        self.create_timer(p.flush_period, self._flush, clock=steady)
        self.create_timer(0.05, self._sweep, clock=steady)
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
        type_hash = str(infos[0].topic_type_hash)
        if not type_hash.startswith('RIHS01_') or set(type_hash[7:]) <= {'0'}:
            type_hash = None  # middleware gave none: compute it
        conn = self.bag.add_connection(name, msgtype, [qos_to_dict(q) for q in offers], type_hash,
                                       msgdef=ensure_definition(msgtype))
        self._matched[name] = 0
        events = SubscriptionEventCallbacks(message_lost=lambda ev, t=name: self._on_lost(t, ev),
                                            matched=lambda ev, t=name: self._on_matched(t, ev))
        self._subs[name] = self.create_subscription(cls, name, lambda data, c=conn: self._on_message(c, data),
                                                    request_qos(offers), raw=True, event_callbacks=events)
        self.get_logger().info(f'subscribed to {name} ({msgtype})')

    def _on_matched(self, topic: str, ev: Any) -> None:
        self._matched[topic] = int(ev.current_count)

    def _on_lost(self, topic: str, ev: Any) -> None:
        n = int(ev.total_count_change)
        if n <= 0:  # the EventsExecutor also delivers events without a change
            return
        self.lost += n
        self.get_logger().error(f'{topic}: the middleware reports {n} message(s) lost ({self.lost} in all)')

    def _check_ready(self) -> None:
        if self.ready:
            return
        missing = [t for t in self.wait_for
                   if not (self._matched.get(t, 0) > 0 or (t in self._subs and self._subs[t].get_publisher_count()))]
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
    def _on_message(self, conn: Connection, data: bytes) -> None:
        try:
            self.bag.write(conn, self._clock.now().nanoseconds, data)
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
        if self.bag.closed:
            return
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
        if self.lost:
            self.bag.custom_data['messages_lost'] = str(self.lost)
        self.bag.close()
        if self.swept:
            self.get_logger().info(f'{self.swept} messages were taken by the periodic sweep')
        print(f'recorded {self.bag.message_count} messages on {len(self._subs)} topics to {self.path} '
              f'(lost {self.lost})', flush=True)


main = main_of(BagRecorder, drain_on_signal=True, prog='bag_recorder')

if __name__ == '__main__':
    main()
