"""Per-message cost of the loop's message handling in one process: rclpy's conversion vs the loop's CDR.

    python -m bench.codec

Typed: ``serialize_message``/``deserialize_message`` (what a typed publisher/subscription pays on top of
DDS: Python message <-> C struct <-> CDR). Raw: the loop's :mod:`hadamard_contact_ros.ros.cdr` encoders
and decoders on the same message, plus the checks of :mod:`hadamard_contact_ros.ros.messages`.
"""

from __future__ import annotations

import json
import sys
import time


def _per_call_us(f, n: int = 20000) -> float:
    best = float('inf')
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            f()
        best = min(best, (time.perf_counter() - t) / n * 1e6)
    return best


def run() -> dict:
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from hadamard_contact_ros.ros.cdr import JointStateEncoder, decode_joint_state
    from hadamard_contact_ros.ros.messages import read_joint_state
    m = JointState()
    m.name = ['master_joint']
    m.position, m.velocity, m.effort = [0.1], [0.2], [0.3]
    data = serialize_message(m)
    enc = JointStateEncoder(['master_joint'])

    def typed_fill_serialize():
        m.header.stamp.sec, m.header.stamp.nanosec = 1, 2
        m.position, m.velocity, m.effort = [0.1], [0.2], [0.3]
        return serialize_message(m)

    out = {
        'typed_publish_side_us': _per_call_us(typed_fill_serialize),
        'raw_publish_side_us': _per_call_us(lambda: enc.encode(1, 2, (0.1,), (0.2,), (0.3,))),
        'typed_take_side_us': _per_call_us(lambda: read_joint_state(deserialize_message(data, JointState),
                                                                    ('master_joint',))),
        'raw_take_side_us': _per_call_us(lambda: read_joint_state(decode_joint_state(data), ('master_joint',))),
    }
    return out


def main() -> None:
    r = run()
    print(f"JointState publish side: typed {r['typed_publish_side_us']:.1f} us, raw {r['raw_publish_side_us']:.1f} us; "
          f"take side (with checks): typed {r['typed_take_side_us']:.1f} us, raw {r['raw_take_side_us']:.1f} us")
    print(json.dumps(r))


if __name__ == '__main__':
    sys.exit(main())
