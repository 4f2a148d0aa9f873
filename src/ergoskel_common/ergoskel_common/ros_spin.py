"""Every node's ``main``: init, spin until Ctrl-C or launch shutdown, clean up (rclpy glue).

The shape of ``demo_nodes_py``'s mains, written once, on :func:`ros_executor.make_executor`;
nodes spun together in one process get their streams to each other in-process
(:class:`ros_executor.LocalDelivery`). With SROS2 on, a process whose keystore does not
grant its nodes what they need stops before it starts, with one line that says what
(``security.check_keystore``): Enforce refuses it, Permissive warns and goes on.

``--realtime`` (before ``--ros-args``; the launch file's ``realtime:=true``) puts the
process at real-time priority first, and ``--cpus 1`` pins it (``realtime.go_realtime``):
what is refused is said in one line each, and the process runs on without it.
"""

from __future__ import annotations

import argparse
import os
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

from .realtime import PRIORITY, go_realtime, parse_cpus
from .ros_executor import LocalDelivery, make_executor
from .security import check_keystore


def options(args) -> argparse.Namespace:
    """This process's own options: the words before ``--ros-args``."""
    ap = argparse.ArgumentParser(prog=os.path.basename(args[0]) if args else 'ergoskel')
    ap.add_argument('--realtime', action='store_true',
                    help=f'SCHED_FIFO at priority {PRIORITY}, memory locked')
    ap.add_argument('--cpus', type=parse_cpus, default=None,
                    help="with --realtime, the CPUs to run on: '1', '0,2-3'")
    return ap.parse_args(remove_ros_args(args)[1:])


def spin(*node_classes, args=None) -> None:
    """Run one node of each of ``node_classes`` (no-argument ``rclpy.node.Node`` subclasses)."""
    argv = sys.argv if args is None else args
    own = options(argv)
    if own.realtime:
        for refused in go_realtime(cpus=own.cpus):
            print(f'ergoskel: realtime (going on without): {refused}', file=sys.stderr)
    refusal = check_keystore(node_classes, argv)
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
