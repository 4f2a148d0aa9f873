"""An rclpy executor whose stream subscriptions cost a wait, not a wait-set rebuild (rclpy glue).

The stock ``SingleThreadedExecutor`` of Jazzy rebuilds its wait set in Python
before every callback: every subscription, timer, service, guard condition
and QoS event handler of the node, about 200 us on a 2-core machine, more
than everything a sample needs (bench/live_graph_bench.py). At 1 kHz and seven
nodes that alone fills both cores.

:class:`StreamExecutor` keeps the stock executor for everything and adds a
fast path: it waits on one wait set of the nodes' subscriptions, timers,
services and clients, made again only when those change, and takes and
calls the ready subscriptions made by :func:`ergoskel_common.ros_io.subscribe`
itself, in the order they were made. When anything else is ready (a timer,
a parameter or re-arm service, a client's response, another subscription)
the stock ``spin_once`` then runs and serves it as usual; it also runs at
least every ``FULL_PASS_S``, for QoS events and guard conditions, so a
shutdown or Ctrl-C is seen within that time too. The wait set and the take
are the calls rclpy's own executor and ``rclpy.wait_for_message`` make.
"""

from __future__ import annotations

import math
import time

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

STREAM_MARK = '_ergoskel_stream'  # set on subscriptions whose callback takes a plain message


class StreamExecutor(SingleThreadedExecutor):

    FULL_PASS_S = 0.1

    def __init__(self, *, context=None) -> None:
        super().__init__(context=context)
        self._key = None
        self._wait_set = None
        self._entities = ((), (), (), ())
        self._next_full = 0.0

    def _refresh(self):
        nodes = self.get_nodes()
        subs = tuple(s for n in nodes for s in n.subscriptions)
        timers = tuple(t for n in nodes for t in n.timers)
        services = tuple(s for n in nodes for s in n.services)
        clients = tuple(c for n in nodes for c in n.clients)
        key = tuple(map(id, subs + timers + services + clients))
        if key != self._key:  # the cache holds the entities, so their ids stay theirs
            self._key, self._entities = key, (subs, timers, services, clients)
            self._wait_set = _rclpy.WaitSet(len(subs), 0, len(timers), len(clients),
                                            len(services), 0, self.context.handle)
        return self._entities

    def spin_once(self, timeout_sec: float | None = None) -> None:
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
        ready = ws.get_ready_entities('subscription')
        others = False
        for s in subs:
            if s.handle.pointer not in ready:
                continue
            if not getattr(s, STREAM_MARK, False):
                others = True
                continue
            with s.handle:
                taken = s.handle.take_message(s.msg_type, s.raw)
            if taken is not None:
                s.callback(taken[0])
        # The streams are drained, so the stock pass finds what else is ready.
        if (others or ws.get_ready_entities('timer') or ws.get_ready_entities('service')
                or ws.get_ready_entities('client')):
            self._next_full = time.monotonic() + self.FULL_PASS_S
            super().spin_once(timeout_sec=0.0)
