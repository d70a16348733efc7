"""A bare writer and reader for bench_restart.py's transport probe: ``--role writer``
publishes a sensor_msgs/JointState every millisecond on ``probe`` (reliable, keep-last 1,
volatile: the plant's joint_states in real time) and prints ``slow`` with the duration (ms)
and the time.monotonic() of every publish() that took longer than SLOW_PUBLISH_S; ``--role
reader`` subscribes and prints ``matched`` once its reader has matched a writer and ``got``
at its first sample, each with the time.monotonic() of the event, then spins until killed."""

import argparse
import time

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState

from redelta_nodes import qos

SLOW_PUBLISH_S = 0.010      # ten periods of the writer


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--role', choices=('writer', 'reader'), required=True)
    args = parser.parse_args()
    rclpy.init()
    node = Node(f'probe_{args.role}')
    if args.role == 'writer':
        pub = node.create_publisher(JointState, 'probe', qos.REALTIME)
        msg = JointState(name=['arm_1', 'arm_2', 'arm_3', 'arm_4'], position=[0.0] * 4)

        def tick():
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
            started = time.monotonic()
            pub.publish(msg)
            took = time.monotonic() - started
            if took > SLOW_PUBLISH_S:
                print(f'slow {took * 1e3:.3f} {started:.6f}', flush=True)
        node.create_timer(0.001, tick)
    else:
        said = set()

        def say(what):
            if what not in said:
                said.add(what)
                print(f'{what} {time.monotonic():.6f}', flush=True)
        sub = node.create_subscription(JointState, 'probe', lambda _: say('got'), qos.REALTIME)
        node.create_timer(0.005, lambda: sub.get_publisher_count() and say('matched'))
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
