"""The executor and in-process delivery under real rclpy, and what they rely on rclpy for.

LocalDelivery uses rclpy's public API only: ``Node.create_subscription``,
``Node.destroy_subscription``, ``Publisher.get_subscription_count`` and
``Executor.create_task`` running a plain function after the callback that asked for
it, with its exception raised out of the spin. These tests check each of those on the
executor the nodes spin on, so that an rclpy upgrade that changes one fails here, by
name, before a launched graph goes quiet.
"""

import time

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: these tests need the real rclpy')

from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from ergoskel_common import ros_executor  # noqa: E402
from ergoskel_common.ros_executor import EVENTS_SINCE, LocalDelivery, make_executor, \
    rclpy_version  # noqa: E402
from ergoskel_common.ros_io import STREAM_QOS, StampedPublisher, copy_message, stamp_ns, \
    streams_of, subscribe, vector  # noqa: E402


OTHER_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # not STREAM_QOS


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture(params=['events', 'single'])
def executor(ros, request, monkeypatch):
    """Each test on both executors make_executor gives."""
    monkeypatch.setenv(ros_executor.EXECUTOR_ENV, request.param)
    ex = make_executor()
    yield ex
    ex.shutdown()


def spin_until(executor, done, timeout_s=10.0):
    end = time.monotonic() + timeout_s
    while not done():
        assert time.monotonic() < end, 'condition not met in time'
        executor.spin_once(timeout_sec=0.01)


def test_events_executor_on_the_rclpy_it_needs(ros, monkeypatch, capfd):
    version = rclpy_version()
    assert len(version) == 3 and version >= (7, 0, 0)  # Jazzy's rclpy is 7.x
    monkeypatch.delenv(ros_executor.EXECUTOR_ENV, raising=False)
    ex = make_executor()
    try:
        if version >= EVENTS_SINCE:
            assert type(ex).__name__ == 'EventsExecutor'  # rclpy's is a factory, not a class
            assert capfd.readouterr().err == ''
        else:
            assert isinstance(ex, SingleThreadedExecutor)
            assert 'predates EventsExecutor' in capfd.readouterr().err
    finally:
        ex.shutdown()
    monkeypatch.setenv(ros_executor.EXECUTOR_ENV, 'single')
    assert isinstance(make_executor(), SingleThreadedExecutor)
    monkeypatch.setenv(ros_executor.EXECUTOR_ENV, 'fast')
    with pytest.raises(ValueError, match='ERGOSKEL_EXECUTOR'):
        make_executor()


def test_streams_in_order_beside_timers_and_services(executor):
    node = rclpy.create_node('under_test')
    peer = rclpy.create_node('peer')
    batches, ticks = [], []
    subscribe(node, Vector3Stamped, '/a', batches.append)
    node.create_timer(0.005, lambda: ticks.append(1))
    node.create_service(Trigger, '/poke', lambda req, res: setattr(res, 'success', True) or res)
    pub_a = peer.create_publisher(Vector3Stamped, '/a', STREAM_QOS)
    client = peer.create_client(Trigger, '/poke')
    executor.add_node(node)
    executor.add_node(peer)
    try:
        spin_until(executor, lambda: pub_a.get_subscription_count() and client.service_is_ready())
        for k in range(300):  # queued before the node runs
            pub_a.publish(vector(k, 'f', x=float(k)))
        spin_until(executor, lambda: sum(map(len, batches)) == 300)
        assert [stamp_ns(m) for batch in batches for m in batch] == list(range(300))
        future = client.call_async(Trigger.Request())
        spin_until(executor, future.done)
        assert future.result().success
        n = len(ticks)
        spin_until(executor, lambda: len(ticks) >= n + 3)  # the timer keeps firing
    finally:
        node.destroy_node()
        peer.destroy_node()


def test_composed_nodes_get_each_others_stream_in_process_once_each_as_published(executor):
    maker = rclpy.create_node('maker')
    user = rclpy.create_node('user')
    watcher = rclpy.create_node('watcher')  # stands for another process: a DDS subscriber
    out = StampedPublisher(maker, Vector3Stamped, '/made', 'hip')
    batches, watched, heard, order = [], [], [], []
    subscribe(user, Vector3Stamped, '/made', lambda ms: (batches.append(ms), order.append('in')))
    subscribe(user, Vector3Stamped, '/outside', heard.extend)  # no publisher in the process
    watcher.create_subscription(Vector3Stamped, '/made', watched.append, STREAM_QOS)
    outside = watcher.create_publisher(Vector3Stamped, '/outside', STREAM_QOS)
    for node in (maker, user, watcher):
        executor.add_node(node)
    delivery = LocalDelivery(executor)
    try:
        assert delivery.compose([maker, user, watcher]) == ['/made']
        assert delivery.compose([maker, user, watcher]) == []  # once is all
        assert [s.topic_name for s in user.subscriptions] == ['/outside']  # no second copy
        assert [s.topic for s in streams_of(user)] == ['/outside']
        spin_until(executor, lambda: out.publisher.get_subscription_count() == 1 and
                   outside.get_subscription_count() == 1)

        def publish_all():  # one message object, refilled: each must arrive as it was
            if not order:
                for k in range(300):
                    out.msg.vector.x = float(k)
                    out.publish(k)
                order.append('published')
        maker.create_timer(0.01, publish_all)
        outside.publish(vector(5, 'f'))
        spin_until(executor, lambda: sum(map(len, batches)) >= 300 and len(watched) == 300
                   and heard)
        for _ in range(20):  # a second copy would come now
            executor.spin_once(timeout_sec=0.01)
        got = [m for batch in batches for m in batch]
        assert [stamp_ns(m) for m in got] == list(range(300))
        assert [m.vector.x for m in got] == [float(k) for k in range(300)]
        assert {m.header.frame_id for m in got} == {'hip'}
        # Delivered after the callback that published, in one hand-over: a task, not a call.
        assert order[0] == 'published' and len(batches) == 1
        assert [m.vector.x for m in watched] == [float(k) for k in range(300)]
        assert stamp_ns(heard[0]) == 5  # other topics still come over DDS
    finally:
        for node in (maker, user, watcher):
            node.destroy_node()


def test_a_topic_from_another_process_is_taken_once_for_all_composed_nodes(executor):
    """Each composed node still gets every message of a topic that another process
    publishes, in the order the nodes were made, from one DDS subscription: a take
    (its wake-up, its conversion to Python) a message instead of one a node."""
    first, second, third = (rclpy.create_node(n) for n in ('first', 'second', 'third'))
    outside = rclpy.create_node('outside')  # stands for another process
    got = []
    for node in (first, second):
        subscribe(node, Vector3Stamped, '/in', lambda ms, n=node.get_name():
                  got.extend((n, stamp_ns(m)) for m in ms))
    subscribe(third, Vector3Stamped, '/in', lambda ms: got.extend(('third', stamp_ns(m))
                                                                  for m in ms), OTHER_QOS)
    pub = outside.create_publisher(Vector3Stamped, '/in', STREAM_QOS)
    for node in (first, second, third, outside):
        executor.add_node(node)
    delivery = LocalDelivery(executor)
    try:
        assert delivery.compose([first, second, third]) == []
        assert delivery.shared == {'/in'}
        # second's subscription is gone, first's serves it; third's QoS differs: its own.
        assert [len(list(n.subscriptions)) for n in (first, second, third)] == [1, 0, 1]
        spin_until(executor, lambda: pub.get_subscription_count() == 2)
        for k in range(100):
            pub.publish(vector(k, 'f'))
        spin_until(executor, lambda: len(got) == 300)
        for _ in range(20):  # a second copy would come now
            executor.spin_once(timeout_sec=0.01)
        assert len(got) == 300
        mine = [k for n, k in got if n != 'third']
        assert mine == [k for k in range(100) for _ in range(2)]
        assert [n for n, _ in got if n != 'third'] == ['first', 'second'] * 100
        assert [k for n, k in got if n == 'third'] == list(range(100))
    finally:
        for node in (first, second, third, outside):
            node.destroy_node()


def test_what_a_dds_callback_publishes_in_process_is_delivered_when_it_returns(executor):
    """The 1 kHz path: a stream from DDS whose callback publishes to a composed node; that
    node's callback runs once it has returned, before the next message from DDS (all 50
    are queued before the first is taken: a task would run behind them)."""
    source, relay, user = (rclpy.create_node(n) for n in ('source', 'relay', 'user'))
    out = StampedPublisher(relay, Vector3Stamped, '/relayed', 'f')
    events = []

    def on_input(msgs):
        for m in msgs:
            events.append(('dds', stamp_ns(m)))
            out.publish(stamp_ns(m))
            events.append(('published', stamp_ns(m)))
    subscribe(relay, Vector3Stamped, '/input', on_input)
    subscribe(user, Vector3Stamped, '/relayed',
              lambda ms: events.extend(('local', stamp_ns(m)) for m in ms))
    pub = source.create_publisher(Vector3Stamped, '/input', STREAM_QOS)
    for node in (source, relay, user):
        executor.add_node(node)
    delivery = LocalDelivery(executor)
    try:
        assert delivery.compose([relay, user]) == ['/relayed']
        spin_until(executor, lambda: pub.get_subscription_count() == 1)
        for k in range(50):
            pub.publish(vector(k, 'f'))
        spin_until(executor, lambda: len(events) == 150)
        assert events == [e for k in range(50)
                          for e in (('dds', k), ('published', k), ('local', k))]
        assert not delivery.pending
    finally:
        for node in (source, relay, user):
            node.destroy_node()


def test_what_composed_nodes_publish_to_each_other_settles_in_one_task(executor):
    a, b = rclpy.create_node('a'), rclpy.create_node('b')
    ping = StampedPublisher(a, Vector3Stamped, '/ping', 'f')
    pong = StampedPublisher(b, Vector3Stamped, '/pong', 'f')
    seen = []

    def on_ping(msgs):
        for m in msgs:
            seen.append(('ping', stamp_ns(m)))
            if stamp_ns(m) < 250:  # past ROUNDS of hand-over: another task
                pong.publish(stamp_ns(m) + 1)

    def on_pong(msgs):
        for m in msgs:
            seen.append(('pong', stamp_ns(m)))
            ping.publish(stamp_ns(m) + 1)
    subscribe(b, Vector3Stamped, '/ping', on_ping)
    subscribe(a, Vector3Stamped, '/pong', on_pong)
    executor.add_node(a)
    executor.add_node(b)
    delivery = LocalDelivery(executor)
    try:
        assert delivery.compose([a, b]) == ['/ping', '/pong']
        a.create_timer(0.01, lambda: ping.publish(0) if not seen else None)
        spin_until(executor, lambda: seen and seen[-1] == ('ping', 250))
        assert seen == [('ping' if k % 2 == 0 else 'pong', k) for k in range(251)]
        assert not delivery.pending
    finally:
        a.destroy_node()
        b.destroy_node()


def test_a_failing_callback_in_delivery_stops_the_spin(executor):
    """A stage that raises must stop its process, as a DDS callback's exception does: the
    launch file then sees a process die, and the supervisor's watchdog a stale input."""
    a, b = rclpy.create_node('a'), rclpy.create_node('b')
    out = StampedPublisher(a, Vector3Stamped, '/x', 'f')

    def broken(msgs):
        raise ZeroDivisionError('stage bug')
    subscribe(b, Vector3Stamped, '/x', broken)
    executor.add_node(a)
    executor.add_node(b)
    LocalDelivery(executor).compose([a, b])
    a.create_timer(0.01, lambda: out.publish(1))
    try:
        with pytest.raises(ZeroDivisionError, match='stage bug'):
            spin_until(executor, lambda: False, timeout_s=5.0)
    finally:
        a.destroy_node()
        b.destroy_node()



@pytest.mark.parametrize('streams', ['cdr', 'rosidl'])
def test_streams_taken_as_bytes_read_as_any_subscriber_reads_them(executor, monkeypatch,
                                                                     streams):
    """A stream subscribed raw (create_subscription(raw=True)) and read by wire gets what a
    plain typed subscriber, as ``ros2 topic echo`` is, gets: each message as filled, and a
    message of another frame and names through rclpy's deserializer. With
    ERGOSKEL_STREAMS=rosidl, the same from rclpy's messages."""
    from sensor_msgs.msg import JointState

    from ergoskel_common.ros_io import joint_state
    monkeypatch.setenv('ERGOSKEL_STREAMS', streams)
    maker, user = rclpy.create_node('maker'), rclpy.create_node('user')
    out = StampedPublisher(maker, JointState, '/joints', 'hip')
    typed = maker.create_publisher(JointState, '/joints', STREAM_QOS)
    echoed, streamed = [], []
    user.create_subscription(JointState, '/joints', echoed.append, STREAM_QOS)
    subscribe(user, JointState, '/joints', streamed.extend)
    assert (streams_of(user)[0].subscription.raw) == (streams == 'cdr')
    for node in (maker, user):
        executor.add_node(node)
    try:
        spin_until(executor, lambda: out.publisher.get_subscription_count() == 2)
        sent = []
        for k in range(5):
            out.msg.name = ['hip_flexion', 'torso_flexion']
            out.msg.position, out.msg.velocity = [0.5 * k, -1.0], [float(k), float('inf')]
            out.publish(1_000_000 * k)
            sent.append(copy_message(out.msg))
        other = joint_state(99, 'elsewhere', ('a', 'b', 'c'), [1.0, 2.0, 3.0], [0.0] * 3)
        typed.publish(other)
        sent.append(other)
        spin_until(executor, lambda: len(echoed) == len(streamed) == 6)
        assert echoed == sent and streamed == sent
    finally:
        maker.destroy_node()
        user.destroy_node()


def test_a_delivered_message_nobody_kept_is_refilled_and_a_kept_one_is_not(executor,
                                                                            monkeypatch):
    """StampedPublisher.msg: the same object again once its in-process readers are done
    with it (no copy made); a copy while a reader keeps it, so that what it kept stays as
    sent."""
    from ergoskel_common import ros_io
    copies = []
    monkeypatch.setattr(ros_io, 'copy_message',
                        lambda m, copy=ros_io.copy_message: copies.append(type(m)) or copy(m))
    maker, user = rclpy.create_node('maker'), rclpy.create_node('user')
    out = StampedPublisher(maker, Vector3Stamped, '/made', 'hip')
    kept, seen = [], []
    keep = [False]
    subscribe(user, Vector3Stamped, '/made',
              lambda ms: (seen.extend(m.vector.x for m in ms), keep[0] and kept.extend(ms)))
    for node in (maker, user):
        executor.add_node(node)
    LocalDelivery(executor).compose([maker, user])

    def publish_one(x):
        out.msg.vector.x = x
        out.publish(int(x))
        spin_until(executor, lambda: seen and seen[-1] == x)
    try:
        for x in (1.0, 2.0):
            publish_one(x)
        assert not copies  # delivered, read, let go: refilled in place
        keep[0] = True
        for x in (3.0, 4.0, 5.0):
            publish_one(x)
        # Before the refills for 4 and 5 (3 and 4 were kept); nested messages copied along.
        assert copies.count(Vector3Stamped) == 2
        assert [m.vector.x for m in kept] == [3.0, 4.0, 5.0]
        assert [stamp_ns(m) for m in kept] == [3, 4, 5]
    finally:
        maker.destroy_node()
        user.destroy_node()
