"""Every node's ``main``: init, spin until Ctrl-C or launch shutdown, clean up (rclpy glue).

The shape of ``demo_nodes_py``'s mains, written once.
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException


def spin(node_class, args=None) -> None:
    """Run one node of ``node_class`` (a no-argument ``rclpy.node.Node`` subclass)."""
    rclpy.init(args=args)
    node = node_class()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
