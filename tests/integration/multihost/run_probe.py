"""Print ``RUNNING <wall time>`` once the plant's RunStatus says RUNNING, then exit 0.

Run on a host of the test bed (same DDS environment as the stack) so the test knows when
the real-time run began without a DDS participant of its own in the root namespace.
"""

import sys
import time

import rclpy

from his_msgs.msg import RunStatus
from his_ros import qos


def main():
    rclpy.init()
    node = rclpy.create_node('run_probe')
    seen = []
    node.create_subscription(RunStatus, '/his/run_status',
                             lambda m: seen.append(m) if m.state == RunStatus.RUNNING else None,
                             qos.STATUS)
    end = time.monotonic() + float(sys.argv[1] if len(sys.argv) > 1 else 180)
    while not seen and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f'RUNNING {time.time():.3f}' if seen else 'TIMEOUT', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if seen else 1


if __name__ == '__main__':
    raise SystemExit(main())
