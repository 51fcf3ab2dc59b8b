"""Helpers for fault-injection tests on a running graph: join its ROS domain, set parameters through the
nodes' ``set_parameters`` services, publish garbage, read the nodes' fault counters."""

from __future__ import annotations

import json
import os
import re
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from hadamard_contact_ros.experiment.lifecycle_client import ASK_AGAIN_S
from hadamard_contact_ros.ros import qos


def wait_for(predicate: Callable[[], Any], timeout: float, what: str, proc=None) -> Any:
    """Poll ``predicate`` until it returns something truthy (not a timing assertion: a generous bound)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            out, err = proc.communicate()
            raise AssertionError(f'runner exited ({proc.returncode}) while waiting for {what}:\n{out}\n{err}')
        time.sleep(0.05)
    raise AssertionError(f'gave up waiting for {what}')


def read_text(path: Path) -> str:
    try:
        return path.read_text(errors='replace')
    except OSError:
        return ''


def domain_of(out: Path, proc=None) -> int:
    f = out / 'logs' / 'domain_id'
    return int(wait_for(lambda: read_text(f).strip(), 60, f'{f}', proc))


def pids_of(out: Path) -> dict[str, int]:
    return json.loads(read_text(out / 'logs' / 'pids.json') or '{}')


BILATERAL_PLANTS = ('master_plant', 'slave_plant')
FOOT_PLANTS = ('paddle_foot_plant',)


def wait_started(out: Path, proc, timeout: float = 90.0, plants: tuple[str, ...] = BILATERAL_PLANTS
                 ) -> dict[str, int]:
    """Until every plant of the run (the bilateral ones by default, or ``FOOT_PLANTS``) logged 'starting';
    returns the node pids."""
    def started():
        return all('starting:' in read_text(out / 'logs' / f'{p}.log') for p in plants)
    wait_for(started, timeout, 'the plants to start', proc)
    return pids_of(out)


@contextmanager
def joined_run(proc, out: Path, after_step: int, plants: tuple[str, ...] = BILATERAL_PLANTS,
               services: tuple[str, ...] = ()) -> Iterator[tuple['DomainClient', dict[str, int]]]:
    """Once the run's ``plants`` started and its ``/clock`` passed ``after_step``: a :class:`DomainClient`
    in the run's domain, and the node pids. On the way out, always: the client closed, the runner stopped.

    The client joins as soon as the run has its domain and connects to the parameter services of
    ``services`` (nodes) on the way: a new client needs a second or so until its service answers, and done
    while the run goes that ate a 3 s paced run (a change meant for step ~100 landed after step 3000)."""
    client = None
    try:
        client = DomainClient(domain_of(out, proc), 'fault_injector')
        pids = wait_started(out, proc, plants=plants)
        for node in services:
            client.connect(node)
        wait_for(lambda: client.spin(0.05) or client.step > after_step, 60, f'the run to pass step {after_step}',
                 proc)
        yield client, pids
    finally:
        if client is not None:
            client.close()
        stop_runner(proc)


def signal_mid_run(proc, out: Path, node: str, sig: int, after_step: int,
                   plants: tuple[str, ...] = BILATERAL_PLANTS, timeout: float = 120.0,
                   then: Callable[['DomainClient', dict[str, int]], None] | None = None
                   ) -> tuple[str, str, dict[str, int]]:
    """Once the run passed ``after_step`` (:func:`joined_run`), send ``sig`` to ``node``, call
    ``then(client, pids)`` if given (e.g. to continue it later), and wait for the runner to end. Returns its
    (stdout, stderr) and the node pids. The node is continued on the way out if it was stopped."""
    with joined_run(proc, out, after_step, plants) as (client, pids):
        try:
            signal_pid(pids[node], sig)
            if then is not None:
                then(client, pids)
            stdout, stderr = proc.communicate(timeout=timeout)
        finally:
            signal_pid(pids[node], signal.SIGCONT)
    return stdout, stderr, pids


def fault_counters(log: Path) -> dict[str, int]:
    """The last 'fault counters: k=v ...' line of a node's log, as a dict (empty if none)."""
    found = re.findall(r'fault counters: (.*)', read_text(log))
    if not found or found[-1].strip() == 'none':
        return {}
    return {k: int(v) for k, v in (kv.split('=') for kv in found[-1].split())}


def signal_pid(pid: int, sig: int, expect: str = '__node:=') -> None:
    """Signal ``pid`` if it is still the node we started (its command line names ``expect``), never a
    process that took the id over after ours ended."""
    try:
        cmdline = Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
    except OSError:
        return
    if expect not in cmdline:
        return
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def stop_runner(proc) -> None:
    """SIGINT the runner (it stops its nodes), SIGKILL as the last resort."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=30)
        except Exception:  # noqa: BLE001
            proc.kill()
            proc.communicate()


class DomainClient:
    """An rclpy context and node of our own in another run's domain (localhost discovery)."""

    def __init__(self, domain_id: int, name: str = 'fault_injector') -> None:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.step = -1
        self._clients: dict[str, Any] = {}
        self.node.create_subscription(Clock, '/clock', self._on_clock, qos.CLOCK)

    def _on_clock(self, msg: Clock) -> None:
        self.step = max(self.step, (msg.clock.sec * 1_000_000_000 + msg.clock.nanosec) // 1_000_000)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def connect(self, node: str, timeout: float = 30.0):
        """The client of ``/<node>/set_parameters``, made once and kept, once its service is there."""
        cli = self._clients.get(node)
        if cli is None:
            cli = self._clients[node] = self.node.create_client(SetParameters, f'/{node}/set_parameters')
        wait_for(lambda: cli.wait_for_service(timeout_sec=0.1), timeout, f'the {node} parameter service')
        return cli

    def set_parameters(self, node: str, values: dict[str, Any], timeout: float = 30.0):
        """Call ``/<node>/set_parameters`` (rcl_interfaces/srv/SetParameters); the per-parameter results."""
        cli = self.connect(node, timeout)
        req = SetParameters.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        end = time.monotonic() + timeout
        futures = []
        while not any(f.done() for f in futures):  # a lost response is asked for again (lifecycle_client)
            assert time.monotonic() < end, f'no answer from /{node}/set_parameters'
            futures.append(cli.call_async(req))
            self.executor.spin_until_future_complete(futures[-1], timeout_sec=ASK_AGAIN_S)
        answer = next(f for f in futures if f.done()).result()
        for f in futures:
            if not f.done():
                f.cancel()
        return answer.results

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)
