"""StreamExecutor under real rclpy: streams taken whole, in order; timers, services served;
nodes composed in one process get each other's topics in-process, once, as published."""

import time

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: these tests need the real rclpy')

from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from ergoskel_common.ros_executor import StreamExecutor  # noqa: E402
from ergoskel_common.ros_io import STREAM_QOS, StampedPublisher, stamp_ns, subscribe, \
    vector  # noqa: E402


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def spin_until(executor, done, timeout_s=10.0):
    end = time.monotonic() + timeout_s
    while not done():
        assert time.monotonic() < end, 'condition not met in time'
        executor.spin_once(timeout_sec=0.01)


def test_streams_come_whole_and_in_order_beside_timers_and_services(ros):
    node = rclpy.create_node('under_test')
    peer = rclpy.create_node('peer')
    batches, plain, with_info, ticks = [], [], [], []
    subscribe(node, Vector3Stamped, '/a', batches.append)
    node.create_subscription(Vector3Stamped, '/b', plain.append, STREAM_QOS)  # not a stream
    node.create_subscription(Vector3Stamped, '/b', lambda m, info: with_info.append(info),
                             STREAM_QOS)  # with message info: the stock path
    node.create_timer(0.005, lambda: ticks.append(1))
    node.create_service(Trigger, '/poke', lambda req, res: setattr(res, 'success', True) or res)
    pub_a = peer.create_publisher(Vector3Stamped, '/a', STREAM_QOS)
    pub_b = peer.create_publisher(Vector3Stamped, '/b', STREAM_QOS)
    client = peer.create_client(Trigger, '/poke')
    executor = StreamExecutor()
    executor.add_node(node)
    executor.add_node(peer)
    try:
        spin_until(executor, lambda: pub_a.get_subscription_count() and
                   pub_b.get_subscription_count() and client.service_is_ready())
        for k in range(300):  # queued before the node runs: more than one take per wake-up
            pub_a.publish(vector(k, 'f', x=float(k)))
        pub_b.publish(vector(7, 'f'))
        spin_until(executor, lambda: sum(map(len, batches)) == 300 and plain and with_info)
        got = [stamp_ns(m) for batch in batches for m in batch]
        assert got == list(range(300))                  # every message once, in order
        assert max(map(len, batches)) > 1               # taken together, not one wake-up each
        assert stamp_ns(plain[0]) == 7                  # a plain subscription, once
        assert len(plain) == 1 and 'source_timestamp' in with_info[0]
        future = client.call_async(Trigger.Request())
        spin_until(executor, future.done)
        assert future.result().success
        n = len(ticks)
        spin_until(executor, lambda: len(ticks) >= n + 3)  # the timer keeps firing
    finally:
        executor.shutdown()
        node.destroy_node()
        peer.destroy_node()


def test_composed_nodes_get_each_others_stream_in_process_once_each_as_published(ros):
    maker = rclpy.create_node('maker')
    user = rclpy.create_node('user')
    watcher = rclpy.create_node('watcher')  # stands for another process: a DDS subscriber
    out = StampedPublisher(maker, Vector3Stamped, '/made', 'hip')
    batches, watched, heard = [], [], []
    subscribe(user, Vector3Stamped, '/made', batches.append)
    subscribe(user, Vector3Stamped, '/outside', heard.extend)  # no publisher in the process
    watcher.create_subscription(Vector3Stamped, '/made', watched.append, STREAM_QOS)
    outside = watcher.create_publisher(Vector3Stamped, '/outside', STREAM_QOS)
    executor = StreamExecutor()
    for node in (maker, user, watcher):
        executor.add_node(node)
    try:
        assert executor.compose() == ['/made']
        assert executor.compose() == []  # once is all
        assert [s.topic_name for s in user.subscriptions] == ['/outside']  # no second copy
        spin_until(executor, lambda: out._pub.get_subscription_count() == 1 and
                   outside.get_subscription_count() == 1)
        for k in range(300):  # one message object, refilled: each must arrive as it was
            out.msg.vector.x = float(k)
            out.publish(k)
        outside.publish(vector(5, 'f'))
        spin_until(executor, lambda: sum(map(len, batches)) >= 300 and len(watched) == 300
                   and heard)
        for _ in range(20):  # a second copy would come now
            executor.spin_once(timeout_sec=0.01)
        got = [m for batch in batches for m in batch]
        assert [stamp_ns(m) for m in got] == list(range(300))
        assert [m.vector.x for m in got] == [float(k) for k in range(300)]
        assert {m.header.frame_id for m in got} == {'hip'}
        assert len(batches) < 300  # what queued between wake-ups comes whole
        assert [m.vector.x for m in watched] == [float(k) for k in range(300)]
        assert stamp_ns(heard[0]) == 5  # other topics still come over DDS
    finally:
        executor.shutdown()
        for node in (maker, user, watcher):
            node.destroy_node()
