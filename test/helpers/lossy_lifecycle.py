"""A managed node whose responses on some lifecycle services are lost, as rmw_fastrtps loses one.

    python test/helpers/lossy_lifecycle.py --name lossy [--lose change_state get_state] [--fail-configure]

The node takes every request and acts on it (a transition is made), but the first response of each
service named by ``--lose`` is never sent: the service's ``send_response`` drops it and prints
``lost the response of <service>`` on stdout. That is what a client sees when rmw_fastrtps gives up
sending a response (``failed to send response (timeout): client will not receive response``) because the
service had not matched the client's response reader yet. ``--fail-configure`` makes ``configure`` fail
(the node stays unconfigured). It runs until SIGINT or SIGTERM and exits 0.
"""

from __future__ import annotations

import argparse
import signal
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn


class Lossy(LifecycleNode):
    def __init__(self, name: str, fail_configure: bool) -> None:
        super().__init__(name)
        self.fail_configure = fail_configure

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        return TransitionCallbackReturn.FAILURE if self.fail_configure else TransitionCallbackReturn.SUCCESS


def lose_first_response(service: Any, name: str) -> None:
    send = service.send_response

    def dropped(response: Any, header: Any) -> None:
        print(f'lost the response of {name}', flush=True)
        service.send_response = send

    service.send_response = dropped


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--name', default='lossy')
    ap.add_argument('--lose', nargs='*', default=['change_state'], choices=('change_state', 'get_state'))
    ap.add_argument('--fail-configure', action='store_true')
    a = ap.parse_args()
    rclpy.init()
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = Lossy(a.name, a.fail_configure)
    for name in a.lose:
        lose_first_response(getattr(node, f'_service_{name}'), name)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print('ready', flush=True)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
