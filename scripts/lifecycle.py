#!/usr/bin/env python3
"""Drive managed nodes by hand, in the current ROS domain (``scripts/lifecycle.py TRANSITION NODE...``).

Transitions: configure, activate, deactivate, cleanup; ``get`` prints each node's state.
"""
import sys

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState

IDS = {'configure': Transition.TRANSITION_CONFIGURE, 'activate': Transition.TRANSITION_ACTIVATE,
       'deactivate': Transition.TRANSITION_DEACTIVATE, 'cleanup': Transition.TRANSITION_CLEANUP}


def call(node, srv_type, name, request):
    cli = node.create_client(srv_type, name)
    if not cli.wait_for_service(timeout_sec=30.0):
        sys.exit(f'{name}: no such service (is the node running in this ROS domain?)')
    future = cli.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
    return future.result() or sys.exit(f'{name}: no answer')


if len(sys.argv) < 3 or sys.argv[1] not in (*IDS, 'get'):
    sys.exit(__doc__.strip())
rclpy.init()
node, failed = rclpy.create_node('lifecycle_cli'), 0
for target in sys.argv[2:]:
    if sys.argv[1] != 'get':
        ok = call(node, ChangeState, f'/{target}/change_state', ChangeState.Request(
            transition=Transition(id=IDS[sys.argv[1]]))).success
        failed += not ok
    state = call(node, GetState, f'/{target}/get_state', GetState.Request()).current_state.label
    print(f'{target}: {state}' + ('' if sys.argv[1] == 'get' or ok else f' ({sys.argv[1]} failed; see its log)'))
sys.exit(1 if failed else 0)
