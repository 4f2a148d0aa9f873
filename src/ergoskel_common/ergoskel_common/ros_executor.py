"""An rclpy executor whose stream subscriptions cost a wait, not a wait-set rebuild (rclpy glue).

The stock ``SingleThreadedExecutor`` of Jazzy rebuilds its wait set in Python
before every callback: every subscription, timer, service, guard condition
and QoS event handler of the node, about 200 us on a 2-core machine, more
than everything a sample needs (bench/live_graph_bench.py). At 1 kHz and seven
nodes that alone fills both cores.

:class:`StreamExecutor` keeps the stock executor for everything and adds a
fast path: it waits on one wait set of the nodes' subscriptions, timers,
services and clients, made again only when those change. It takes and calls
itself the ready subscriptions whose callback takes the message alone (those
of :func:`ergoskel_common.ros_io.subscribe`, and others such as each node's
``/clock`` under sim time, which must tick finely for a 1 kHz graph), in the
order they were made, then the due plain timers (the supervisor's 100 Hz
watchdog would otherwise cost a stock pass each tick). When anything else is
ready (a parameter or re-arm service, a client's response, a callback with
message info, a coroutine) the stock ``spin_once`` then runs and serves it
as usual; it also runs at least every ``FULL_PASS_S``, for QoS events and
guard conditions, so a shutdown or Ctrl-C is seen within that time too. The wait set and the take
are the calls rclpy's own executor and ``rclpy.wait_for_message`` make.

:meth:`StreamExecutor.compose` is rclcpp's intra-process delivery for nodes
spun together in one process: a stream topic that one of them publishes goes
from its publisher straight to the callbacks of the others, without DDS.
In one process a take costs 10-25 us and a publish 7-16 us, and a sample of
the ergoskel graph made 19 takes and 13 publishes: most of the one core its
Python runs on.
"""

from __future__ import annotations

import inspect
import math
import time

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription

STREAM_MARK = '_ergoskel_stream'  # on ros_io.subscribe's subscriptions: their on_messages
STAMPED_MARK = '_ergoskel_stamped'  # on ros_io.StampedPublisher's publishers: the StampedPublisher


def _plain(entity) -> bool:
    """Whether the fast path may call ``entity``'s callback itself: with the message only (or
    a stream's batch) and not a coroutine. The rest is the stock executor's to await."""
    if getattr(entity, STREAM_MARK, None) is not None:
        return True
    if isinstance(entity, Subscription) and \
            getattr(entity, '_callback_type', None) is not Subscription.CallbackType.MessageOnly:
        return False
    return not inspect.iscoroutinefunction(entity.callback)


class StreamExecutor(SingleThreadedExecutor):

    FULL_PASS_S = 0.1
    LOCAL_ROUNDS = 100  # of in-process delivery at most, between two looks at DDS

    def __init__(self, *, context=None) -> None:
        super().__init__(context=context)
        self._key = None
        self._wait_set = None
        self._entities = ((), (), (), ())  # what the wait set holds
        self._fast = ((), ())   # the subscriptions and timers this fast path calls
        self._stock = ((), ())  # those the stock pass serves
        self._next_full = 0.0
        self._local = []  # (queue, on_messages) of composed subscriptions, in the order made

    def compose(self) -> list[str]:
        """Deliver in this process each stream topic that a node of this executor publishes.

        Call it once every node is added. Each ``ros_io.subscribe`` subscription whose
        topic and type a ``StampedPublisher`` of these nodes has is replaced by a queue
        that publisher fills and :meth:`spin_once` hands on, whole, to its callback. Its
        DDS subscription is destroyed, so that no message comes twice: another process
        publishing on such a topic is then not heard (two publishers of one stream would
        be a wiring fault anyway), and ``ros2 node info`` no longer lists it. (Kept but
        never taken from, such readers stalled Fast DDS for 0.27 s in 3 of 7 runs of
        the bench.) Publishers still publish to other processes' subscribers.
        Returns the topics composed.
        """
        publishers = {}
        for node in self.get_nodes():
            for pub in node.publishers:
                stamped = getattr(pub, STAMPED_MARK, None)
                if stamped is not None:
                    publishers.setdefault((pub.topic_name, pub.msg_type), []).append(stamped)
        composed = set()
        for node in self.get_nodes():
            for sub in list(node.subscriptions):
                on_messages = getattr(sub, STREAM_MARK, None)
                local = publishers.get((sub.topic_name, sub.msg_type))
                if on_messages is None or not local:
                    continue
                queue = []
                for stamped in local:
                    stamped.local.append(queue)
                self._local.append((queue, on_messages))
                composed.add(sub.topic_name)
                node.destroy_subscription(sub)
        return sorted(composed)

    def _deliver_local(self) -> bool:
        """Hand each composed queue's messages to its callback, round after round, until
        what they publish to each other has settled: a sample goes through the graph
        before the next DDS wait. Whether messages are left after ``LOCAL_ROUNDS``."""
        for _ in range(self.LOCAL_ROUNDS):
            idle = True
            for queue, on_messages in self._local:
                if queue:
                    idle = False
                    batch = queue[:]
                    queue.clear()
                    on_messages(batch)
            if idle:
                return False
        return True

    def _refresh(self):
        nodes = self.get_nodes()
        subs = tuple(s for n in nodes for s in n.subscriptions)
        timers = tuple(t for n in nodes for t in n.timers)
        services = tuple(s for n in nodes for s in n.services)
        clients = tuple(c for n in nodes for c in n.clients)
        key = tuple(map(id, subs + timers + services + clients))
        if key != self._key:  # the cache holds the entities, so their ids stay theirs
            self._key, self._entities = key, (subs, timers, services, clients)
            self._fast = (tuple(filter(_plain, subs)), tuple(filter(_plain, timers)))
            self._stock = (tuple(e for e in subs if not _plain(e)),
                           tuple(e for e in timers if not _plain(e)))
            self._wait_set = _rclpy.WaitSet(len(subs), 0, len(timers), len(clients),
                                            len(services), 0, self.context.handle)
        return self._entities

    def spin_once(self, timeout_sec: float | None = None) -> None:
        if self._local and self._deliver_local():
            timeout_sec = 0.0  # rounds left: look at DDS without waiting
        now = time.monotonic()
        if now >= self._next_full:
            self._next_full = now + self.FULL_PASS_S
            super().spin_once(timeout_sec=0.0)
            return
        subs, timers, services, clients = self._refresh()
        wait_s = self._next_full - now
        if timeout_sec is not None and timeout_sec >= 0.0:
            wait_s = min(wait_s, timeout_sec)
        ws = self._wait_set
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        for t in timers:
            ws.add_timer(t.handle)
        for s in services:
            ws.add_service(s.handle)
        for c in clients:
            ws.add_client(c.handle)
        ws.wait(int(math.ceil(wait_s * 1e9)))
        if not self.context.ok():
            raise ExternalShutdownException()
        (fast_subs, fast_timers), (stock_subs, stock_timers) = self._fast, self._stock
        ready = ws.get_ready_entities('subscription')
        others = any(s.handle.pointer in ready for s in stock_subs)
        for s in fast_subs:
            if s.handle.pointer not in ready:
                continue
            with s.handle:
                taken = s.handle.take_message(s.msg_type, s.raw)
            if taken is not None:
                s.callback(taken[0])
        ready = ws.get_ready_entities('timer')
        others = others or any(t.handle.pointer in ready for t in stock_timers)
        for t in fast_timers:
            if t.handle.pointer not in ready:
                continue
            with t.handle:  # what the stock executor does: rcl may flag a cancelled timer
                due = t.handle.is_timer_ready()
                if due:
                    t.handle.call_timer()
            if due:
                t.callback()
        # The streams are drained, so the stock pass finds what else is ready.
        if others or ws.get_ready_entities('service') or ws.get_ready_entities('client'):
            self._next_full = time.monotonic() + self.FULL_PASS_S
            super().spin_once(timeout_sec=0.0)
