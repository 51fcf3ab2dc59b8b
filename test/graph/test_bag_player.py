"""bag_player as a real process: a second recorder records what it replays; services; bad bags."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from nodes_util import PY, Proc, recorder, ros_env

from hadamard_contact_ros.bag import BagWriter, read_messages, serialize
from hadamard_contact_ros.experiment.sides import recorded_count

pytestmark = pytest.mark.graph  # real node processes over DDS

JS = 'sensor_msgs/msg/JointState'


def make_bag(path: Path, n: int, topics: tuple[str, ...] = ('/a', '/b'), period_ns: int = 1_000_000,
             t0: int = 5_000_000_000, **kw) -> None:
    """``n`` JointStates per topic every ``period_ns``, velocity = index, starting at bag time ``t0``."""
    with BagWriter(path, **kw) as bag:
        conns = [bag.add_connection(t, JS) for t in topics]
        for i in range(n):
            d = {'header': {'stamp': {'sec': 0, 'nanosec': 0}, 'frame_id': ''}, 'name': [], 'position': [],
                 'velocity': [float(i)], 'effort': []}
            for c in conns:
                bag.write(c, t0 + i * period_ns, serialize(d, JS))


def player(domain: int, *args: str) -> Proc:
    return Proc([PY, '-m', 'hadamard_contact_ros.bag.player_node', *args], ros_env(domain))


def by_topic(path: Path) -> dict[str, list[tuple[int, int]]]:
    out: dict[str, list[tuple[int, int]]] = {}
    for topic, _, t, msg in read_messages(path):
        if topic == '/clock':
            continue
        out.setdefault(topic, []).append((t, int(msg.velocity[0])))
    return out


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_replay_is_recorded_in_full_with_bag_clock_and_remap(tmp_path: Path, storage: str, domain: int) -> None:
    make_bag(tmp_path / 'orig', 1500, storage=storage)
    # sqlite3: read ahead by the prefetch thread instead of preloading (preload_mb 0), the path of big bags
    preload = ['-p', 'preload_mb:=0.0'] if storage == 'sqlite3' else []
    play = player(domain, str(tmp_path / 'orig'), '--wait-for-subscribers', '1', '--clock-topics', '/a',
                  '--rate', '1.5', '--ros-args', '-r', '/b:=/replayed/b', *preload)
    rec = recorder(tmp_path, 'copy', domain, "topics:=['/a', '/replayed/b']",
                   "wait_for_topics:=['/a', '/replayed/b']", 'use_sim_time:=true')
    try:
        report = play.wait_line('played ', timeout=40)
        assert play.p.wait(20) == 0, play.err[-5:]
    finally:
        play.stop()
        rec.stop()
    assert report.startswith('played 3000 messages in ') and '(rate 1.5): late max ' in report
    assert not any('Traceback' in line for line in play.err + rec.err), (play.err, rec.err)
    got = by_topic(tmp_path / 'copy')
    why = (rec.lines[-2:], rec.err[-5:], play.err[-5:])
    assert [v for _, v in got['/a']] == list(range(1500)), why
    assert [v for _, v in got['/replayed/b']] == list(range(1500)), why
    # The copy was stamped on the bag's clock (published before each /a message): 5.0 s .. 6.5 s, not on
    # the wall clock (~1.8e18 ns). The recorder may take its first message before its first /clock.
    stamps = [t for t, _ in got['/a'] + got['/replayed/b']]
    assert max(stamps) <= 6_500_000_000, why
    assert sum(s >= 5_000_000_000 for s in stamps) >= len(stamps) - 2, sorted(stamps)[:5]


def test_pause_resume_and_rate_services(tmp_path: Path, domain: int) -> None:
    rclpy = pytest.importorskip('rclpy')
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import SetBool, Trigger
    make_bag(tmp_path / 'orig', 200, topics=('/a',))
    play = player(domain, str(tmp_path / 'orig'), '--start-paused')
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('test_client', context=ctx)
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)

    def call(cli, req):
        assert cli.wait_for_service(timeout_sec=20.0), cli.srv_name
        fut = cli.call_async(req)
        ex.spin_until_future_complete(fut, timeout_sec=20.0)
        assert fut.done()
        return fut.result()

    try:
        set_paused = node.create_client(SetBool, '/bag_player/set_paused')
        res = call(set_paused, SetBool.Request(data=True))
        assert res.success and res.message == 'paused (unchanged)'
        time.sleep(0.5)  # a 0.2 s bag would be over by now if pausing did not hold
        assert not any(line.startswith('played ') for line in play.lines) and play.p.poll() is None
        setp = node.create_client(SetParameters, '/bag_player/set_parameters')
        res = call(setp, SetParameters.Request(parameters=[Parameter(name='rate', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=4.0))]))
        assert res.results[0].successful
        res = call(setp, SetParameters.Request(parameters=[Parameter(name='rate', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0))]))
        assert not res.results[0].successful  # out of range, refused with the reason
        time.sleep(0.2)  # the new rate is taken at the player's next parameter poll (20 Hz)
        res = call(node.create_client(Trigger, '/bag_player/resume'), Trigger.Request())
        assert res.success and res.message == 'playing'
        report = play.wait_line('played ', timeout=20)
        assert report.startswith('played 200 messages') and '(rate 4)' in report
        assert play.p.wait(20) == 0
    finally:
        play.stop()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def _bad_bags(tmp: Path) -> dict[str, Path]:
    make_bag(tmp / 'cut', 3000, topics=('/a',))
    f = tmp / 'cut' / 'cut_0.mcap'
    f.write_bytes(f.read_bytes()[: f.stat().st_size - 200])
    (tmp / 'foreign').mkdir()
    (tmp / 'foreign' / 'metadata.yaml').write_text('hello: [1, 2]\n')
    (tmp / 'zip.mcap').write_bytes(b'PK\x03\x04' + bytes(500))
    (tmp / 'plain').mkdir()
    with BagWriter(tmp / 'custom') as bag:  # a type this machine has no Python package for
        c = bag.add_connection('/thing', 'my_msgs/msg/Thing', msgdef='int32 x\n', type_hash='RIHS01_' + '1' * 64)
        bag.write(c, 0, b'\x00\x01\x00\x00\x07\x00\x00\x00')
    return {'missing': tmp / 'nope', 'truncated': tmp / 'cut', 'foreign metadata': tmp / 'foreign',
            'foreign file': tmp / 'zip.mcap', 'no metadata': tmp / 'plain', 'unknown type': tmp / 'custom'}


def test_bad_bags_give_one_line_and_exit_1(tmp_path: Path, domain: int) -> None:
    expected = {'missing': 'does not exist', 'truncated': 'truncated or damaged',
                'foreign metadata': 'not rosbag2 metadata', 'foreign file': 'truncated or damaged',
                'no metadata': 'no metadata.yaml', 'unknown type': 'not installed for Python'}
    procs = {k: player(domain, str(p)) for k, p in _bad_bags(tmp_path).items()}
    for k, proc in procs.items():
        code = proc.p.wait(120)  # a guard above runtime.TEARDOWN_S
        proc.stop()
        errors, stuck = _own_lines(proc.err)
        assert code == 1, (k, proc.err)
        errors = [line for line in errors if not line.startswith('[WARN]')]  # the skip warning is logged
        assert len(errors) == 1, (k, proc.err)
        assert errors[0].startswith('bag_player: ') and expected[k] in errors[0], (k, proc.err)
    none = player(domain)
    code = none.p.wait(120)
    none.stop()
    errors, stuck = _own_lines(none.err)
    assert code == (1 if stuck else 2) and errors == ['bag_player: no bag given: bag_player BAG (or -p bag:=PATH)']


def _own_lines(err: list[str]) -> tuple[list[str], bool]:
    """A process's stderr up to the stack dump of its teardown deadline (``Timeout (...)!``: Fast DDS
    deadlocked while destroying the participant, with the other players' participants coming and going,
    and the watchdog ended it with exit 1, ros/runtime.py TEARDOWN_S), and whether there was one."""
    for i, line in enumerate(err):
        if line.startswith('Timeout ('):
            return err[:i], True
    return err, False


def test_loop_offset_filter_delay_and_clock(tmp_path: Path, domain: int) -> None:
    make_bag(tmp_path / 'orig', 200, topics=('/a', '/b'))  # bag time 5.000 .. 5.199 s
    play = player(domain, str(tmp_path / 'orig'), '--loop', '--start-offset', '0.1', '--topics', '/a',
                  '--delay', '0.2', '--clock', '100', '--wait-for-subscribers', '1')
    rec = recorder(tmp_path, 'copy', domain, "topics:=['/a', '/b', '/clock']", "wait_for_topics:=['/a']",
                   'flush_period:=0.05')
    try:
        rec.wait_line('recording ')
        deadline = time.monotonic() + 60
        while recorded_count(tmp_path / 'copy', '/a') < 250:  # 2.5 loops
            assert time.monotonic() < deadline and play.p.poll() is None, (play.err, rec.err)
            time.sleep(0.05)
        assert play.stop() == 0
    finally:
        play.stop()
        rec.stop()
    assert play.lines[-1].startswith('played ')  # the report also ends a looped run stopped by SIGINT
    got = by_topic(tmp_path / 'copy')
    assert '/b' not in got  # filtered out
    values = [v for _, v in got['/a']]
    assert len(values) >= 250
    assert values == [100 + i % 100 for i in range(len(values))]  # offset 0.1 s, looped, nothing lost
    clock = [msg.clock.sec * 10**9 + msg.clock.nanosec for topic, _, _, msg in read_messages(tmp_path / 'copy')
             if topic == '/clock']
    # bag time of the played span (a tick may fall between the last message and the loop restart)
    assert clock and all(5_100_000_000 <= c <= 5_210_000_000 for c in clock), [c for c in clock if c > 5.2e9]
