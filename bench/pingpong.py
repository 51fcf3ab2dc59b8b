"""The floor: a cross-process ping-pong of the loop's own message type over the loop's QoS.

Two processes, each one rclpy node on the chosen executor (EventsExecutor driven by ``spin_once`` or
SingleThreadedExecutor): the pinger publishes a ``sensor_msgs/JointState`` (one joint, position, velocity
and effort, stamped, as a plant's state) on ``/ping``; the echo publishes every message it takes back on
``/pong``; the pinger sends the next ping from the pong's callback. One message in flight, so round trips
per second = 1 / mean latency. QoS: :data:`hadamard_contact_ros.ros.qos.LOOP`.

    python -m bench.pingpong [--executor events|single] [--duration 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

from bench.common import PY, REPO, percentile, ros_env, sigterm_raises, stop
from hadamard_contact_ros.ros.middleware import use_profiles


def _spin(node, executor_kind: str, until) -> None:
    from hadamard_contact_ros.ros.runtime import make_executor
    ex = make_executor(executor_kind)
    ex.add_node(node)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    try:
        while rclpy.ok() and not until():
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ex.shutdown(timeout_sec=1.0)


def echo(executor_kind: str, raw: bool = False) -> None:
    import rclpy
    from sensor_msgs.msg import JointState

    from hadamard_contact_ros.ros import qos
    use_profiles()  # the nodes' middleware settings (hadamard_contact_ros.ros.middleware)
    rclpy.init()
    node = rclpy.create_node('pingpong_echo')
    pub = node.create_publisher(JointState, '/pong', qos.LOOP)
    node.create_subscription(JointState, '/ping', pub.publish, qos.LOOP, raw=raw)
    _spin(node, executor_kind, lambda: False)
    node.destroy_node()
    rclpy.try_shutdown()


def ping(executor_kind: str, duration: float, warmup: int = 500, raw: bool = False) -> dict:
    import rclpy
    from sensor_msgs.msg import JointState

    from hadamard_contact_ros.ros import qos
    from hadamard_contact_ros.ros.stamps import set_stamp
    use_profiles()  # the nodes' middleware settings (hadamard_contact_ros.ros.middleware)
    rclpy.init()
    node = rclpy.create_node('pingpong_ping')
    pub = node.create_publisher(JointState, '/ping', qos.LOOP)
    msg = JointState()  # typed: the message object is converted by rclpy on every publish and take
    msg.name = ['joint']
    if raw:
        from hadamard_contact_ros.ros.cdr import JointStateEncoder, decode_joint_state
        enc = JointStateEncoder(('joint',))
    st = {'k': 0, 't_send': 0, 'rtt': [], 'measuring': False, 't0': 0.0, 'done': False}

    def send() -> None:
        st['k'] += 1
        st['t_send'] = time.perf_counter_ns()
        k = st['k']
        if raw:
            pub.publish(enc.encode(k // 1000, (k % 1000) * 1_000_000, (0.1 * k,), (0.2,), (0.3,)))
        else:
            set_stamp(msg.header.stamp, k, 1_000_000)
            msg.position, msg.velocity, msg.effort = [0.1 * k], [0.2], [0.3]
            pub.publish(msg)

    def on_pong(msg) -> None:
        if raw:
            msg = decode_joint_state(msg)
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if ns != st['k'] * 1_000_000:
            return  # a transient-local replay of an older ping
        now = time.perf_counter_ns()
        if st['measuring']:
            st['rtt'].append(now - st['t_send'])
            if time.monotonic() - st['t0'] >= duration:
                st['done'], st['cpu1'] = True, time.process_time()
                return
        elif st['k'] >= warmup:
            st['measuring'], st['t0'], st['cpu0'] = True, time.monotonic(), time.process_time()
        send()

    node.create_subscription(JointState, '/pong', on_pong, qos.LOOP, raw=raw)
    deadline = time.monotonic() + 30.0
    while node.count_subscribers('/ping') < 1 or node.count_publishers('/pong') < 1:
        if time.monotonic() > deadline:
            raise SystemExit('pingpong: the echo did not match within 30 s')
        time.sleep(0.05)
    time.sleep(0.5)  # DDS matching runs behind graph discovery
    started = {'sent': False}

    def until() -> bool:
        if not started['sent']:
            started['sent'] = True
            send()
        return st['done']
    t_start = time.monotonic()
    _spin(node, executor_kind, until)
    wall = time.monotonic() - st['t0']
    node.destroy_node()
    rclpy.try_shutdown()
    rtt = st['rtt']
    return {'executor': executor_kind, 'raw': raw, 'round_trips': len(rtt), 'wall_s': wall,
            'round_trips_per_s': len(rtt) / wall if wall > 0 else float('nan'),
            'median_us': percentile(rtt, 50) / 1e3, 'p99_us': percentile(rtt, 99) / 1e3,
            'max_us': max(rtt) / 1e3 if rtt else float('nan'),
            'pinger_cpu_us_per_round_trip': 1e6 * (st['cpu1'] - st['cpu0']) / max(1, len(rtt)), 'setup_s': st['t0'] - t_start}


def run(executor_kind: str, duration: float, raw: bool = False) -> dict:
    """Both sides as processes in a leased domain; returns the pinger's figures."""
    from hadamard_contact_ros.experiment.domain import DomainLease
    with DomainLease() as lease:
        env = ros_env(lease.domain_id)
        e = subprocess.Popen([PY, '-m', 'bench.pingpong', '--role', 'echo', '--executor', executor_kind]
                             + (['--raw'] if raw else []),
                             cwd=REPO, env=env, stdin=subprocess.DEVNULL)
        try:
            p = subprocess.run([PY, '-m', 'bench.pingpong', '--role', 'ping', '--executor', executor_kind,
                                '--duration', str(duration)] + (['--raw'] if raw else []), cwd=REPO, env=env, capture_output=True, text=True,
                               timeout=duration + 90)
        finally:
            stop(e)
        if p.returncode != 0:
            raise RuntimeError(f'pingpong ({executor_kind}) failed: {p.stderr[-2000:]}')
        return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--role', choices=('both', 'ping', 'echo'), default='both')
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--duration', type=float, default=5.0)
    ap.add_argument('--raw', action='store_true', help='serialized bytes in and out (no message conversion)')
    a = ap.parse_args(argv)
    sigterm_raises()
    if a.role == 'echo':
        echo(a.executor, a.raw)
    elif a.role == 'ping':
        print(json.dumps(ping(a.executor, a.duration, raw=a.raw)))
    else:
        r = run(a.executor, a.duration, a.raw)
        print(f"floor ({r['executor']}{', raw' if r['raw'] else ''}): {r['round_trips_per_s']:.0f} round trips/s, median "
              f"{r['median_us']:.0f} us, p99 {r['p99_us']:.0f} us")
        print(json.dumps(r))


if __name__ == '__main__':
    sys.exit(main())
