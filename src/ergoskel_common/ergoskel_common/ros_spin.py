"""Every node's ``main``: init, spin until Ctrl-C or launch shutdown, clean up (rclpy glue).

The shape of ``demo_nodes_py``'s mains, written once, on :func:`ros_executor.make_executor`;
nodes spun together in one process get their streams to each other in-process
(:class:`ros_executor.LocalDelivery`). With SROS2 on, a process whose keystore does not
grant its nodes what they need stops before it starts, with one line that says what
(``security.check_keystore``): Enforce refuses it, Permissive warns and goes on.
"""

from __future__ import annotations

import os
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from .ros_executor import LocalDelivery, make_executor
from .security import check_keystore


def spin(*node_classes, args=None) -> None:
    """Run one node of each of ``node_classes`` (no-argument ``rclpy.node.Node`` subclasses)."""
    refusal = check_keystore(node_classes, sys.argv if args is None else args)
    if refusal is not None:
        if os.environ.get('ROS_SECURITY_STRATEGY') == 'Enforce':
            sys.exit(f'ergoskel: security: {refusal}')
        print(f'ergoskel: security (Permissive, going on): {refusal}', file=sys.stderr)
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
