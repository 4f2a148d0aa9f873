"""Every node's ``main``: init, spin until Ctrl-C or launch shutdown, clean up (rclpy glue).

The shape of ``demo_nodes_py``'s mains, written once, on :func:`ros_executor.make_executor`;
nodes spun together in one process get their streams to each other in-process
(:class:`ros_executor.LocalDelivery`).
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException

from .ros_executor import LocalDelivery, make_executor


def spin(*node_classes, args=None) -> None:
    """Run one node of each of ``node_classes`` (no-argument ``rclpy.node.Node`` subclasses)."""
    rclpy.init(args=args)
    nodes, executor = [], None
    try:
        nodes = [cls() for cls in node_classes]
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        if len(nodes) > 1:
            delivery = LocalDelivery(executor)
            composed = delivery.compose(nodes)
            nodes[0].get_logger().info('delivered in this process: ' + ', '.join(composed)
                                       + '; taken once for all its nodes: '
                                       + ', '.join(sorted(delivery.shared)))
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # Ctrl-C (or a launch shutdown) while the nodes were being made: the signal shut
        # the context down under a node still creating its subscriptions, whose rclpy
        # call then failed. That is a shutdown asked for, not a failure.
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
