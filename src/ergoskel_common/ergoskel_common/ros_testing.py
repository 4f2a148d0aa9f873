"""What the node tests share: a probe node that feeds a node under test and collects its outputs.

Imports rclpy; used only by tests that run where ROS 2 is installed.
"""

from __future__ import annotations

import time

import rclpy

from .ros_executor import make_executor
from .ros_io import STREAM_QOS


class Probe:
    """Publishes to and listens on the topics of one node under test, on one executor."""

    def __init__(self, node, outputs: dict, inputs: dict) -> None:
        """``outputs``/``inputs``: topic -> message type, from the node's point of view."""
        self.node = node
        self.probe = rclpy.create_node('probe')
        self.got = {t: [] for t in outputs}
        for topic, msg_type in outputs.items():
            self.probe.create_subscription(msg_type, topic, self.got[topic].append, STREAM_QOS)
        self.pubs = {t: self.probe.create_publisher(m, t, STREAM_QOS) for t, m in inputs.items()}
        self.executor = make_executor()
        self.executor.add_node(node)
        self.executor.add_node(self.probe)
        self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values())
                        and all(self.probe.count_publishers(t) > 0 for t in outputs))

    def spin_until(self, done, timeout_s: float = 10.0) -> None:
        end = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > end:
                raise TimeoutError('probe: condition not met in time')
            self.executor.spin_once(timeout_sec=0.01)

    def publish(self, topic: str, msg) -> None:
        self.pubs[topic].publish(msg)

    def wait_for(self, topic: str, count: int) -> list:
        self.spin_until(lambda: len(self.got[topic]) >= count)
        return self.got[topic]

    def close(self) -> None:
        self.executor.shutdown()
        self.probe.destroy_node()
        self.node.destroy_node()
