"""The loop's managed nodes: zero current unless active (rclpy glue).

The supervisor, the PID and the motor are rclpy ``LifecycleNode``\\ s. They make
their publishers and subscriptions when they are made (a composed process wires
its nodes to each other as it starts: ``ros_executor.LocalDelivery``), and they
keep answering every sample in every state, so that the loop never goes silent
and trips a watchdog; but only an active one lets a non-zero current through:

- unconfigured, inactive, finalized: the node commands (or applies) zero current;
- activate: the node follows the loop again, from a clean state;
- deactivate, shutdown, error: back to zero current.

The launch file brings them to active by itself (``ergoskel.launch.py``), and
``ros2 lifecycle set /safety deactivate`` works by hand.
"""

from __future__ import annotations

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn


class ManagedNode(LifecycleNode):
    """A loop node that commands zero current unless it is active.

    Subclasses read :attr:`active`, and may extend :meth:`activated` and
    :meth:`stopped`.
    """

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        self.active = False

    def activated(self) -> None:
        """Called as the node becomes active."""

    def stopped(self, why: str) -> None:
        """Called as the node stops following the loop (deactivate, shutdown, error)."""

    def on_activate(self, state) -> TransitionCallbackReturn:
        self.activated()
        self.active = True
        self.get_logger().info('active: following the loop')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        return self.stop_following('inactive')

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        return self.stop_following('shut down')

    def on_error(self, state) -> TransitionCallbackReturn:
        self.stop_following('error')
        return TransitionCallbackReturn.SUCCESS  # back to unconfigured, at zero current

    def stop_following(self, why: str) -> TransitionCallbackReturn:
        was = self.active
        self.active = False
        self.stopped(why)
        if was:
            self.get_logger().warning(f'{why}: commanding zero current')
        return TransitionCallbackReturn.SUCCESS


def bring_up(nodes) -> None:
    """Configure and activate every lifecycle node of ``nodes`` in this process, in order (for
    a process that runs the graph itself: benches and tests; a launch uses lifecycle
    events)."""
    for node in nodes:
        if isinstance(node, LifecycleNode):
            for step in (node.trigger_configure, node.trigger_activate):
                if step() != TransitionCallbackReturn.SUCCESS:
                    raise RuntimeError(f'{node.get_name()}: {step.__name__} failed')
