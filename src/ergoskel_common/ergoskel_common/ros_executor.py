"""The executor every ergoskel node spins on, and in-process delivery between nodes spun
together (rclpy glue; rclpy's public API only).

:func:`make_executor` gives ``rclpy.experimental.EventsExecutor`` (rclpy 7.1.4 and later):
it takes messages and calls callbacks from C++ events, where Jazzy's
``SingleThreadedExecutor`` rebuilds its wait set in Python before every callback
(110-270 us on a 2-core machine, more than a sample's work; see
bench/live_graph_bench.py, which runs both). On an older rclpy, or with
``ERGOSKEL_EXECUTOR=single``, it gives the stock ``SingleThreadedExecutor``,
saying so in one line when it was not asked for.

:class:`LocalDelivery` is what rclpy does not have and rclcpp calls intra-process
delivery: a stream that one node of the process publishes goes from its
publisher straight to the callbacks of the others, without DDS. In one process
a DDS take costs 10-25 us and a publish 7-16 us, and a sample of the ergoskel
graph makes 19 deliveries and 13 publishes; the bench measures the composed
graph with and without it.
"""

from __future__ import annotations

import os
import sys
from xml.etree import ElementTree

from ament_index_python.packages import get_package_share_directory
from rclpy.executors import SingleThreadedExecutor

from .ros_io import stamped_publishers_of, streams_of

EVENTS_SINCE = (7, 1, 4)  # the first Jazzy rclpy with rclpy.experimental.EventsExecutor
EXECUTOR_ENV = 'ERGOSKEL_EXECUTOR'  # 'events' (the default) or 'single'


def rclpy_version() -> tuple[int, ...]:
    """rclpy's version, from the package.xml it installs (rclpy has no __version__)."""
    share = get_package_share_directory('rclpy')
    text = ElementTree.parse(os.path.join(share, 'package.xml')).findtext('version')
    return tuple(int(part) for part in text.strip().split('.'))


def make_executor(context=None):
    """The executor to spin ergoskel nodes on (see the module docstring)."""
    choice = os.environ.get(EXECUTOR_ENV, 'events')
    if choice not in ('events', 'single'):
        raise ValueError(f'{EXECUTOR_ENV}={choice!r}: expected events or single')
    if choice == 'events':
        version = rclpy_version()
        if version >= EVENTS_SINCE:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=context)
        print(f'ergoskel: rclpy {".".join(map(str, version))} predates EventsExecutor (7.1.4): '
              'spinning on SingleThreadedExecutor', file=sys.stderr)
    return SingleThreadedExecutor(context=context)


class LocalDelivery:
    """Streams published and subscribed by nodes of one executor, handed over in-process.

    :meth:`compose` replaces each ``ros_io.subscribe`` stream whose topic and type a
    ``ros_io.StampedPublisher`` of these nodes has by a queue that publisher fills.
    The queues are handed, whole, to their callbacks once the callback that
    published has returned, round after round, until what the nodes publish to
    each other has settled: a sample goes through the graph in one go. After a
    stream's DDS callback that is done right there; after any other callback (a
    timer's, a service's), in a task asked of the executor (``Executor.create_task``;
    a task costs about 20 us, so the 1 kHz path does without). The streams' DDS
    subscriptions are destroyed, so that no message comes twice: another process
    publishing on such a topic is then not heard (two publishers of one stream
    would be a wiring fault anyway), and ``ros2 node info`` no longer lists them.
    Publishers still publish to other processes' subscribers. An exception in a
    callback comes out of the executor's spin, as from a DDS callback.

    A topic from another process that several of these nodes subscribe to (with one
    QoS) is taken from DDS once, by the stream made first, and handed to the others'
    callbacks in the order they were made (``shared`` lists those topics; the other
    streams' DDS subscriptions are destroyed). Each further DDS subscription to a topic
    costs a take and its conversion to Python a message, 24-36 us here (docs/ros2.md,
    "Where the tail came from"): composed, the insole voltage
    (insole, safety) and the joint states (hd, required_torque, safety) were five
    takes a sample, now two.
    """

    ROUNDS = 100  # of hand-over at most in one go, so that DDS and timers get a turn

    def __init__(self, executor) -> None:
        self.executor = executor
        self.routes: list[tuple[list, object]] = []  # (queue, on_messages), in the order made
        self.pending = False  # queues have messages, and a hand-over is due
        self.hosting = False  # a stream's DDS callback runs, and hands over when it returns
        self.shared: set[str] = set()  # topics from other processes taken once for several nodes

    def compose(self, nodes) -> list[str]:
        """Wire the streams between ``nodes`` (once every node is made); the topics composed."""
        publishers: dict = {}
        for node in nodes:
            for pub in stamped_publishers_of(node):
                publishers.setdefault((pub.topic, pub.msg_type), []).append(pub)
        composed = set()
        takers: dict = {}  # (topic, type) -> the streams that take it from DDS for the process
        for node in nodes:
            for stream in streams_of(node):
                local = publishers.get((stream.topic, stream.msg_type))
                if not local:
                    stream.delivery = self
                    key = (stream.topic, stream.msg_type)
                    taker = next((t for t in takers.get(key, ()) if t.qos == stream.qos), None)
                    if taker is None:
                        takers.setdefault(key, []).append(stream)
                    else:
                        taker.sharing.append(stream)
                        self.shared.add(stream.topic)
                        node.destroy_subscription(stream.subscription)
                    continue
                queue: list = []
                for pub in local:
                    pub.local.append(queue)
                    pub.delivery = self
                self.routes.append((queue, stream.on_messages))
                composed.add(stream.topic)
                node.destroy_subscription(stream.subscription)
        return sorted(composed)

    def wake(self) -> None:
        """A queue has messages: hand them over once the running callback has returned."""
        if not self.pending:
            self.pending = True
            if not self.hosting:
                self.executor.create_task(self.deliver)

    def deliver(self) -> None:
        """Hand each queue's messages to its callback until none are left (or ROUNDS)."""
        try:
            for _ in range(self.ROUNDS):
                if not self._round():
                    return
        finally:
            self.pending = False  # what the callbacks published meanwhile is this go's
        self.wake()  # rounds left: a task, behind what DDS has brought meanwhile

    def _round(self) -> bool:
        """One hand-over of every queue, in the order made; whether any had messages."""
        busy = False
        for queue, on_messages in self.routes:
            if queue:
                busy = True
                batch = queue[:]
                queue.clear()
                on_messages(batch)
                del batch  # free to refill now, not copied (StampedPublisher.msg)
        return busy
