"""Every node's ``main``: init, spin until Ctrl-C or launch shutdown, clean up (rclpy glue).

The shape of ``demo_nodes_py``'s mains, written once, on the :class:`StreamExecutor`; nodes
spun together get their topics to each other in-process (``StreamExecutor.compose``).
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException

from .ros_executor import StreamExecutor


def spin(*node_classes, args=None) -> None:
    """Run one node of each of ``node_classes`` (no-argument ``rclpy.node.Node`` subclasses)."""
    rclpy.init(args=args)
    nodes = [cls() for cls in node_classes]
    executor = StreamExecutor()
    for node in nodes:
        executor.add_node(node)
    composed = executor.compose()
    if composed:
        nodes[0].get_logger().info('delivered in this process: ' + ', '.join(composed))
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
