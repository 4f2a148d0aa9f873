"""The live graph at 1 kHz under real ROS 2: drops, latency and CPU, beside a plain rclpy chain.

Run by hand where ROS 2 Jazzy and the built workspace are sourced:

    python bench/live_graph_bench.py [--seconds 10] [--bag bags/stoop_10kg] [--only LABEL]
                                     [--secure] [--realtime] [--load]

Measures, side by side in this one run, for each layout of the launch file
(``processes``: one process per node; ``split``: two processes; ``composed``: one):

* ``chain``: a source, five relays and a sink, plain rclpy, the relays grouped as the
  layout groups the graph's nodes (5 x 1, 3 + 2, 5), on EventsExecutor (``events``)
  and on SingleThreadedExecutor (``single``);
* ``graph``: the ergoskel graph as the launch file starts it (``ros2 run``, each
  process on ``make_executor``'s executor, ``ERGOSKEL_EXECUTOR`` set to each in turn);
* ``graph, composed, events, dds``: the eight nodes in one process on EventsExecutor
  without ``LocalDelivery``, every stream over DDS: what in-process delivery is for;
* ``graph, LAYOUT, events, rosidl``: the graph with its streams taken as rclpy's
  message objects (``ERGOSKEL_STREAMS=rosidl``) instead of CDR bytes read by
  ``ergoskel_common.wire``: what reading the bytes directly saves;
* with ``--secure``, each ``graph`` configuration again under SROS2 (``..., secure``):
  a keystore from ``ergoskel security init``, strategy Enforce, each process in its
  enclave, the source as ``/ergoskel/player`` and the sink as ``/ergoskel/observer``
  (docs/security.md): what authentication, encryption and access control cost;

``--realtime`` starts the graph's loop processes (those with the supervisor, the PID
and the motor) with ``--realtime``, as the launch file's ``realtime:=true`` does;
``--load`` keeps one core busy beside every configuration (a process spinning in
Python), as other work on a device would.

The managed nodes (supervisor, PID, motor) start unconfigured from ``ros2 run``; a
process of the operator's brings them to active through their change_state services
before the source plays, as the launch file does.

And then each node's per-message cost: the eight nodes composed in this one process
fed the bag's samples as fast as they go, the time spent in each node's callbacks per
sample (its Python, with the stage math and the publishes; the DDS take of an input
from another process comes on top, in the CPU column above), the median of five rounds
(``--only cost`` runs just that).

A source process offers samples at 1 kHz, pacing itself with sleeps as a driver
would (catching up on late ones, so the offered rate holds; ``on time`` is the share
of samples sent within a period of when they were due), each stamped with the wall
clock; a sink process listens. For the graph the samples are the bag's insole and
joint-state messages, and the sink listens to ``/safety/motor_command``, the graph's
last word. ``out`` counts the samples that got a command within a second of the last
one sent (the supervisor's watchdog ticks, half a period off the sample grid, are not
samples: ``wd`` counts those before the last sample, each one a moment the supervisor
found its inputs stale; after it, the supervisor rightly ramps the motor down, the
source having stopped). Latency is sink arrival minus the stamp the command carries
from its sample; ``lag+`` is the median latency of the last tenth of the run minus
that of the first (a graph that cannot keep up grows it without bound). CPU is each
process's user+system time from the first sample to a second after the last, its DDS
threads included, in us per sample offered (1000 us a sample is one core at 1 kHz);
``graph`` sums the graph's processes, without the source and the sink. ``load`` is the
machine's 1-minute load average when the configuration started; ``lost`` the UDP
datagrams the kernel dropped meanwhile at a full socket receive buffer (``RcvbufErrors``
of /proc/net/snmp, the whole machine's): each such sample then waits for the writer's
next heartbeat, up to 100 ms, to be sent again.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

try:
    import rclpy
except ImportError:
    rclpy = None

REPO = Path(__file__).resolve().parents[1]
GRAPH = (('ergoskel_sensing', 'insole'), ('ergoskel_sensing', 'cop'),
         ('ergoskel_estimation', 'hd'), ('ergoskel_estimation', 'required_torque'),
         ('ergoskel_control', 'pid'), ('ergoskel_control', 'safety'),
         ('ergoskel_motor_sim', 'motor'), ('ergoskel_view', 'view'))
# The launch file's layouts: the graph's processes (package, executable), and the chain's
# relays grouped alike.
GRAPH_LAYOUTS = {'processes': GRAPH,
                 'split': (('ergoskel_bringup', 'estimation'), ('ergoskel_bringup', 'loop')),
                 'composed': (('ergoskel_bringup', 'graph'),)}
CHAIN_LAYOUTS = {'processes': ((0,), (1,), (2,), (3,), (4,)), 'split': ((0, 1, 2), (3, 4)),
                 'composed': ((0, 1, 2, 3, 4),)}
# The stage nodes in each process of a layout, and those that take the source's two
# topics: a process takes a topic from DDS once for all its nodes (LocalDelivery), so
# the source waits for one subscriber per process that has such a node.
LAYOUT_NODES = {'processes': tuple((exe,) for _, exe in GRAPH),
                'split': (('insole', 'cop', 'hd', 'required_torque', 'view'),
                          ('pid', 'safety', 'motor')),
                'composed': (tuple(exe for _, exe in GRAPH),)}
# voltage, joints
SOURCE_TAKERS = (('insole', 'safety'), ('hd', 'required_torque', 'safety', 'view'))
CHAIN = 5  # relays
PERIOD_NS = 1_000_000
EXECUTORS = ('events', 'single')


# --- the roles, each run in its own process ---------------------------------------------------

def _now_ns(node) -> int:
    return node.get_clock().now().nanoseconds


# After every subscriber is matched, the wait before the first sample. A reliable Cyclone
# DDS reader drops a new writer's data until it has seen that writer's first heartbeat
# (q_receive.c, "no heartbeat seen yet"), then asks for it again: without the wait the first
# 50-240 samples of a run came 50-140 ms late (one such start made a 10 s run's p99), the
# graph's readers having matched the source's writers 0.5-43 ms before its first sample.
SETTLE_S = 1.0


class Source:
    """Publishes sample k when the wall clock says so, pacing itself with sleeps.

    Starts ``SETTLE_S`` after ``matched()`` (every subscriber discovered), so that no sample
    is sent to nobody and the run measures the graph, not the DDS connections' start.
    """

    def __init__(self, node, publish, count: int, matched):
        self.node, self.publish, self.count, self.matched = node, publish, count, matched
        self.sent = 0
        self.late = 0  # samples sent more than one period after they were due
        self.t0 = None
        self.on_start = None  # called once every subscriber is there, before the first sample

    def pace(self):
        while self.sent < self.count:
            now = _now_ns(self.node)
            if self.t0 is None:
                if not self.matched():
                    time.sleep(0.01)
                    continue
                time.sleep(SETTLE_S)
                if self.on_start is not None:
                    self.on_start()
                self.t0 = now = _now_ns(self.node)
            due = min((now - self.t0) // PERIOD_NS + 1, self.count)
            while self.sent < due:
                t = self.t0 + self.sent * PERIOD_NS
                self.late += now - t > PERIOD_NS
                self.publish(self.sent, t)
                self.sent += 1
            time.sleep(max(self.t0 + self.sent * PERIOD_NS - _now_ns(self.node), 0) * 1e-9)


def chain_source(seconds: float):
    from geometry_msgs.msg import Vector3Stamped

    from ergoskel_common.ros_io import STREAM_QOS
    node = rclpy.create_node('ergoskel_player')  # the player enclave's live source
    pub = node.create_publisher(Vector3Stamped, '/bench/c0', STREAM_QOS)
    msg = Vector3Stamped()

    def publish(k, t):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
        msg.vector.x = float(k)
        pub.publish(msg)
    return node, Source(node, publish, int(seconds * 1000),
                        lambda: pub.get_subscription_count() >= 1)


def chain_relays(relays):
    """Plain rclpy relays: a subscription whose callback republishes the message."""
    from geometry_msgs.msg import Vector3Stamped

    from ergoskel_common.ros_io import STREAM_QOS
    nodes = []
    for i in relays:
        node = rclpy.create_node(f'bench_relay{i}')
        pub = node.create_publisher(Vector3Stamped, f'/bench/c{i + 1}', STREAM_QOS)
        node.create_subscription(Vector3Stamped, f'/bench/c{i}', pub.publish, STREAM_QOS)
        nodes.append(node)
    return nodes


def source_subscribers(layout: str, dds: bool) -> tuple[int, int]:
    """DDS subscribers of the insole voltage and the joint states in ``layout`` (``dds``:
    the eight nodes in one process without LocalDelivery, each subscribed itself)."""
    groups = LAYOUT_NODES['processes' if dds else layout]
    return tuple(sum(any(n in g for n in takers) for g in groups) for takers in SOURCE_TAKERS)


def graph_source(seconds: float, bag: Path, subscribers: tuple[int, int]):
    """A node publishing the bag's insole and joint samples, restamped, at 1 kHz, once
    ``subscribers`` (of the voltage, of the joint states) are matched."""
    from sensor_msgs.msg import JointState, PointCloud2

    from ergoskel_common import contract as C
    from ergoskel_common.ros_io import STREAM_QOS
    node = rclpy.create_node('ergoskel_player')  # the player enclave's live source
    pv = node.create_publisher(PointCloud2, C.INSOLE_VOLTAGE, STREAM_QOS)
    pj = node.create_publisher(JointState, C.JOINT_STATES, STREAM_QOS)
    clouds, joints = bag_messages(bag)
    n = len(clouds)

    def publish(k, t):
        sec, nanosec = divmod(t, 1_000_000_000)
        for pub, msg in ((pj, joints[k % n]), (pv, clouds[k % n])):
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            pub.publish(msg)
    return node, Source(node, publish, int(seconds * 1000), lambda: (
        pv.get_subscription_count() >= subscribers[0]
        and pj.get_subscription_count() >= subscribers[1]))


def bag_messages(bag: Path):
    """The bag's insole-voltage clouds and joint states, built before the run: each sample
    then costs the source a new stamp and two publishes."""
    import numpy as np

    from ergoskel_common import contract as C
    from ergoskel_common.ros_io import cloud, joint_state
    from ergoskel_runtime import topics as T
    from ergoskel_runtime.bagio import read_topics

    cols = read_topics(bag, T.REQUIRED_INPUTS)
    v, j = cols[T.INSOLE_VOLTAGE.name], cols[T.JOINT_STATES.name]
    n = v['stamp_ns'].size
    clouds = [cloud(0, C.INSOLE_FRAME, C.VOLTAGE_POINT_FIELDS, np.column_stack(
        [[v[f'x{i}'][k] for i in range(4)], np.zeros(4), np.zeros(4),
         [v[f'voltage{i}'][k] for i in range(4)]])) for k in range(n)]
    joints = [joint_state(0, C.HIP_FRAME, C.DEVICE_JOINTS,
                          [j['hip_flexion_rad'][k], j['torso_flexion_rad'][k]],
                          [j['hip_velocity_rad_s'][k], j['torso_velocity_rad_s'][k]])
              for k in range(n)]
    return clouds, joints


def graph_nodes():
    """The eight nodes, made in this process and active (for the dds and the cost roles)."""
    from ergoskel_bringup.graph import process
    from ergoskel_common.ros_lifecycle import bring_up
    nodes = [cls() for cls in process('composed', 'graph')]
    bring_up(nodes)
    return nodes


def bring_up_remotely(names, timeout_s: float = 60.0) -> None:
    """Configure and activate the managed nodes ``names`` of the started graph through their
    change_state services, as ``ros2 lifecycle set`` does (as the launch file does, the
    ``ros2 run`` processes starting unconfigured, at zero current)."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    node = rclpy.create_node('ergoskel_operator')  # the operator enclave's node
    try:
        for name in names:
            client = node.create_client(ChangeState, f'/{name}/change_state')
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise RuntimeError(f'bench: no /{name}/change_state in {timeout_s} s')
            for t in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
                future = client.call_async(ChangeState.Request(transition=Transition(id=t)))
                rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
                if not (future.done() and future.result().success):
                    raise RuntimeError(f'bench: /{name} refused transition {t}')
    finally:
        node.destroy_node()


def run_role(args) -> None:
    """One process of a configuration; writes what it measured to ``args.result``."""
    from geometry_msgs.msg import Vector3Stamped

    from ergoskel_common import contract as C
    from ergoskel_common.ros_executor import make_executor
    from ergoskel_common.ros_io import stamp_ns, subscribe

    if args.role == 'node-cost':
        Path(args.result).write_text(json.dumps(node_cost(args)))
        return
    rclpy.init(args=['--ros-args', '--params-file', args.params])
    if args.role.startswith('message-'):
        Path(args.result).write_text(json.dumps(message_role(args)))
        rclpy.try_shutdown()
        return
    if args.role.startswith('bring-up'):
        bring_up_remotely(args.role.split(':')[1].split(','))
        Path(args.ready).touch()
        Path(args.result).write_text('{}')
        rclpy.try_shutdown()
        return
    ex = make_executor()
    nodes, source, got = [], None, []
    if args.role == 'chain-source':
        node, source = chain_source(args.seconds)
        nodes.append(node)
    elif args.role.startswith('chain-relays'):
        nodes += chain_relays([int(i) for i in args.role.split(':')[1].split(',')])
    elif args.role in ('chain-sink', 'graph-sink'):
        node = rclpy.create_node('ergoskel_observer')  # the observer enclave's node
        subscribe(node, Vector3Stamped, C.SAFETY_COMMAND if args.role == 'graph-sink'
                  else f'/bench/c{CHAIN}',
                  lambda ms: got.extend((stamp_ns(m), _now_ns(node)) for m in ms))
        nodes.append(node)
    elif args.role.startswith('graph-source'):
        node, source = graph_source(args.seconds, Path(args.bag), tuple(
            int(n) for n in args.role.split(':')[1].split(',')))
        nodes.append(node)
    elif args.role == 'graph-dds':  # the composed graph without LocalDelivery
        nodes += graph_nodes()
    for node in nodes:
        ex.add_node(node)
    Path(args.ready).touch()
    cpu0 = 0.0
    if source is not None:
        def start():
            nonlocal cpu0
            cpu0 = sum(os.times()[:2])
            Path(args.ready + '.go').touch()
        source.on_start = start
        source.pace()
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
    else:
        while rclpy.ok() and not Path(args.stop).exists():
            ex.spin_once(timeout_sec=0.05)
    out = {'cpu_s': sum(os.times()[:2]) - cpu0}
    if source is not None:
        out.update(sent=source.sent, late=source.late, t0=source.t0)
    if args.role.endswith('sink'):
        out['got'] = got
    Path(args.result).write_text(json.dumps(out))
    ex.shutdown()
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()


def node_cost(args, warm: int = 1000, rounds: int = 5, samples: int = 1000) -> dict:
    """µs per sample spent in each node's callbacks, the eight composed in this process and
    fed the bag's samples as fast as they go (no DDS between them): the median over
    ``rounds`` rounds of ``samples``, after ``warm`` samples (caches, the lift engaging),
    so that another process's burst on a shared machine moves one round, not the figure."""
    from sensor_msgs.msg import JointState, PointCloud2

    from ergoskel_common import contract as C
    from ergoskel_common.ros_executor import LocalDelivery, make_executor
    from ergoskel_common.ros_io import StampedPublisher, streams_of

    rclpy.init(args=['--ros-args', '--params-file', args.params])
    ex = make_executor()
    nodes = graph_nodes()
    feeder = rclpy.create_node('bench_feeder')
    volts = StampedPublisher(feeder, PointCloud2, C.INSOLE_VOLTAGE, C.INSOLE_FRAME)
    joints = StampedPublisher(feeder, JointState, C.JOINT_STATES, C.HIP_FRAME)
    spent = {node.get_name(): 0.0 for node in nodes}
    for node in nodes:
        for stream in streams_of(node):
            def timed(msgs, on_messages=stream.on_messages, name=node.get_name()):
                t0 = time.perf_counter()
                on_messages(msgs)
                spent[name] += time.perf_counter() - t0
            stream.on_messages = timed
    for node in nodes + [feeder]:
        ex.add_node(node)
    delivery = LocalDelivery(ex)
    delivery.compose(nodes + [feeder])
    clouds, states = bag_messages(Path(args.bag))
    t0 = time.time_ns()
    marks = []  # spent at the start of each round, and at the end
    for k in range(warm + rounds * samples + 1):
        if k >= warm and (k - warm) % samples == 0:
            marks.append(dict(spent))
            if len(marks) > rounds:
                break
        t = t0 + k * PERIOD_NS
        volts.msg, joints.msg = clouds[k % len(clouds)], states[k % len(states)]
        joints.publish(t)
        volts.publish(t)
        while delivery.pending:
            ex.spin_once(timeout_sec=0.0)
    import numpy as np
    out = {name: float(np.median([1e6 * (b[name] - a[name]) / samples
                                  for a, b in zip(marks, marks[1:])])) for name in spent}
    ex.shutdown()
    for node in nodes + [feeder]:
        node.destroy_node()
    rclpy.try_shutdown()
    return out


# --- what one message costs: its take and its publish, part by part -----------------------

# How a message is taken (a subscriber process) and published (a publisher process).
TAKES = ('dds', 'raw', 'stream', 'rosidl')
PUBLISHES = {'dds': 'bytes', 'raw': 'bytes', 'stream': 'bytes', 'rosidl': 'rosidl'}


def message_samples(kind: str, n: int = 100):
    """``n`` messages of a stream type as the graph's nodes fill them (the bag's shapes)."""
    import numpy as np

    from ergoskel_common import contract as C
    from ergoskel_common.ros_io import cloud, joint_state, wrench
    rows = np.arange(16.0).reshape(4, 4)
    make = {'PointCloud2': lambda k: cloud(k, C.INSOLE_FRAME, C.VOLTAGE_POINT_FIELDS, rows + k),
            'JointState': lambda k: joint_state(k, C.HIP_FRAME, C.DEVICE_JOINTS,
                                                [0.1 * k, 0.2], [0.3, 0.4 * k]),
            'WrenchStamped': lambda k: wrench(k, C.HIP_FRAME, 0.5 * k, 1.5)}[kind]
    return [make(k) for k in range(n)]


def message_role(args) -> dict:
    """``message-pub:KIND:HOW`` publishes the bench's seconds of KIND at 1 kHz, paced as
    the source is (HOW: ``rosidl`` rclpy's message, ``bytes`` through wire);
    ``message-sub:KIND:HOW`` takes them (``rosidl``; ``raw`` bytes, not
    decoded; ``stream`` ros_io.subscribe, bytes decoded by wire; ``dds`` subscribed but
    never spun: what DDS alone spends receiving). Each gives its CPU seconds over its
    messages."""
    from ergoskel_common.ros_executor import make_executor
    from ergoskel_common.ros_io import STREAM_QOS, StampedPublisher, subscribe
    side, kind, how = args.role.split(':')
    msgs = message_samples(kind)
    msg_type = type(msgs[0])
    node = rclpy.create_node('bench_message')
    count = int(args.seconds * 1000)
    if side == 'message-pub':
        from rclpy.serialization import serialize_message

        from ergoskel_common.ros_io import copy_message
        from ergoskel_common.wire import Wire
        out = StampedPublisher(node, msg_type, '/bench/message', msgs[0].header.frame_id)
        # 'bytes': wire's bytes, which ros_io's publishers do not send (docs/ros2.md)
        wire = Wire(serialize_message, copy_message) if how == 'bytes' else None
        call = [0.0]  # this thread's CPU inside publish: the conversion and DDS's write

        def publish(k, t):
            msg = out.msg = msgs[k % len(msgs)]
            t0 = time.thread_time()
            if wire is None:
                out.publish(t)
            else:
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
                out.publisher.publish(wire.encode(msg))
            call[0] += time.thread_time() - t0
        source = Source(node, publish, count,
                        lambda: out.publisher.get_subscription_count() >= 1)
        Path(args.ready).touch()
        cpu0 = []

        def start():
            cpu0.append(sum(os.times()[:2]))
            Path(args.stop).with_name('go').touch()  # the subscriber counts from here
        source.on_start = start
        source.pace()
        cpu = sum(os.times()[:2]) - cpu0[0]
        time.sleep(0.5)  # the last ones delivered before this publisher goes
        node.destroy_node()
        return {'cpu_s': cpu, 'call_s': call[0], 'count': count}
    got = [0]
    # 'dds': the subscription on a node the executor never spins, so DDS receives, no one takes.
    holder = rclpy.create_node('bench_message_unspun') if how == 'dds' else node
    if how == 'stream':
        subscribe(node, msg_type, '/bench/message',
                  lambda ms: got.__setitem__(0, got[0] + len(ms)))
    else:
        holder.create_subscription(msg_type, '/bench/message',
                                 lambda m: got.__setitem__(0, got[0] + 1), STREAM_QOS,
                                 raw=how in ('raw', 'dds'))
    # Spun as the nodes spin (Executor.spin: spin_once in a loop costs more per message); a
    # 20 Hz timer marks the start and ends the spin, the same for every way of taking.
    ex = make_executor()
    ex.add_node(node)
    marks = []
    go, stop = Path(args.stop).with_name('go'), Path(args.stop)

    def watch():
        if not marks and go.exists():
            marks.append(sum(os.times()[:2]))
        if stop.exists():
            marks.append(sum(os.times()[:2]))
            rclpy.try_shutdown()
    node.create_timer(0.05, watch)
    Path(args.ready).touch()
    try:
        ex.spin()
    except Exception:  # ExternalShutdownException: the watch ended it
        pass
    cpu = marks[-1] - marks[0]
    return {'cpu_s': cpu, 'got': got[0]}


def message_costs(args, env: dict, rounds: int = 3) -> list[str]:
    """Rows of what a take and a publish cost, in us of CPU a message, for each stream type
    the source sends and one the stages send: the median of ``rounds`` runs of each way,
    the ways run in turn within a round (a burst elsewhere on the machine moves one run)."""
    import numpy as np

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for kind in ('PointCloud2', 'JointState', 'WrenchStamped'):
            runs = {how: [] for how in TAKES}
            for _ in range(rounds):
                for how in TAKES:
                    runs[how].append(_message_run(work, args, env, kind, PUBLISHES[how], how))

            def med(how, side):
                return float(np.median([r[side] for r in runs[how]]))
            take = {how: med(how, 'sub') for how in TAKES}
            rows.append(
                f'{kind:<14} take: DDS receiving {take["dds"]:.0f}, + executor and take '
                f'{take["raw"] - take["dds"]:.0f} (bytes {take["raw"]:.0f}), + wire decode '
                f'{take["stream"] - take["raw"]:.0f} (stream {take["stream"]:.0f}); rclpy '
                f'message {take["rosidl"]:.0f} (its conversion '
                f'{take["rosidl"] - take["raw"]:.0f}).'
                f' publish call: bytes through wire {med("stream", "call"):.0f}, rclpy message '
                f'{med("rosidl", "call"):.0f}')
    return rows


def _message_run(work: Path, args, env: dict, kind: str, put: str, take: str) -> dict:
    """One publisher and one subscriber: us of CPU a message, the subscriber's process
    (``sub``) and the publisher's thread inside its publish calls (``call``)."""
    for f in work.glob('*'):
        f.unlink()
    sub = _spawn(f'message-sub:{kind}:{take}', work, args, env)
    while not sub[1]['ready'].exists():
        time.sleep(0.02)
    pub = _spawn(f'message-pub:{kind}:{put}', work, args, env)
    pub[0].wait()
    (work / 'stop').touch()
    sub[0].wait()
    sent = json.loads(pub[1]['result'].read_text())
    got = json.loads(sub[1]['result'].read_text())
    if take != 'dds' and got['got'] != sent['count']:
        raise RuntimeError(f'message bench: {got["got"]} of {sent["count"]} taken')
    return {'sub': 1e6 * got['cpu_s'] / sent['count'],
            'call': 1e6 * sent['call_s'] / sent['count']}


# --- the orchestra -------------------------------------------------------------------------

def _spawn(role, work, args, env):
    files = {k: work / f'{role}.{k}'.replace(':', '_') for k in ('ready', 'result')}
    cmd = [sys.executable, __file__, '--role', role, '--seconds', str(args.seconds),
           '--bag', str(args.bag), '--ready', str(files['ready']), '--result',
           str(files['result']), '--stop', str(work / 'stop'), '--params', str(args.params)]
    return subprocess.Popen(cmd, env=env, start_new_session=True), files


LOOP_PROCESSES = ('loop', 'graph', 'pid', 'safety', 'motor')  # with a managed node


def _ros2_run(pkg, exe, args, env, secure=False):
    realtime = ['--realtime'] if args.realtime and exe in LOOP_PROCESSES else []
    cmd = ['ros2', 'run', pkg, exe, *realtime, '--ros-args', '--params-file', str(args.params)]
    if secure:  # each process of a layout is the enclave of its name
        cmd += ['--enclave', f'/ergoskel/{exe}']
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def _cpu_s(proc) -> float:
    """User + system time of a process and its children (``ros2 run`` forks the node)."""
    total = 0.0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += sum(p.cpu_times()[:2])
        except Exception:  # psutil.NoSuchProcess: it ended meanwhile
            pass
    return total


def _stop(popen):
    """SIGINT to the whole session, as Ctrl-C would; SIGKILL if it does not go."""
    try:
        os.killpg(popen.pid, signal.SIGINT)
        popen.wait(timeout=10)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        os.killpg(popen.pid, signal.SIGKILL)
        popen.wait()


def udp_rcvbuf_errors() -> int:
    """The machine's count of UDP datagrams dropped at a full receive buffer (Linux)."""
    rows = [line.split() for line in Path('/proc/net/snmp').read_text().splitlines()
            if line.startswith('Udp:')]
    return int(rows[1][rows[0].index('RcvbufErrors')])


def run_config(label: str, args, env: dict) -> dict:
    """Start one configuration, let the source play, collect the numbers."""
    import psutil

    kind, layout, executor, *rest = label.split(', ')
    dds, secure = 'dds' in rest, 'secure' in rest
    # The source and the sink on EventsExecutor always: the executor compared is the one
    # of the processes between them; and so with the streams' messages.
    ends = dict(env, ERGOSKEL_EXECUTOR='events')
    env = dict(env, ERGOSKEL_EXECUTOR=executor,
               ERGOSKEL_STREAMS='rosidl' if 'rosidl' in rest else 'cdr')
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if secure:  # a keystore of this domain (permissions name it), made as a user would
            keys = work / 'keys'
            subprocess.run([sys.executable, '-m', 'ergoskel_cli.cli', 'security', 'init',
                            str(keys), '--layout', layout], env=env, check=True,
                           stdout=subprocess.DEVNULL)
            on = dict(ROS_SECURITY_ENABLE='true', ROS_SECURITY_STRATEGY='Enforce',
                      ROS_SECURITY_KEYSTORE=str(keys))
            env = dict(env, **on)
            sink_env = dict(ends, **on, ROS_SECURITY_ENCLAVE_OVERRIDE='/ergoskel/observer')
            ends = dict(ends, **on, ROS_SECURITY_ENCLAVE_OVERRIDE='/ergoskel/player')
        else:
            sink_env = ends
        load = os.getloadavg()[0]
        lost0 = udp_rcvbuf_errors()
        procs = []      # (Popen, files or None, name)
        burner = subprocess.Popen([sys.executable, '-c', 'while True: pass'],
                                  start_new_session=True) if args.load else None
        if kind == 'chain':
            for group in CHAIN_LAYOUTS[layout]:
                role = 'chain-relays:' + ','.join(map(str, group))
                procs.append((*_spawn(role, work, args, env), 'relays ' + role[13:]))
        elif dds:
            procs.append((*_spawn('graph-dds', work, args, env), 'graph'))
        else:
            procs += [(_ros2_run(pkg, exe, args, env, secure), None, exe)
                      for pkg, exe in GRAPH_LAYOUTS[layout]]
            operator = dict(env, ROS_SECURITY_ENCLAVE_OVERRIDE='/ergoskel/operator') \
                if secure else env
            up, files = _spawn('bring-up:pid,safety,motor', work, args, operator)
            up.wait()
            if not files['ready'].exists():
                raise RuntimeError(f'{label}: the loop\'s managed nodes were not brought up')
        procs.append((*_spawn(f'{kind}-sink', work, args, sink_env), 'sink'))
        for _, files, _ in procs:
            while files is not None and not files['ready'].exists():
                time.sleep(0.05)
        ps = {name: psutil.Process(p.pid) for p, _, name in procs}
        role = f'{kind}-source'
        if kind == 'graph':
            role += ':' + ','.join(map(str, source_subscribers(layout, bool(dds))))
        source = (*_spawn(role, work, args, ends), 'source')
        go = Path(str(source[1]['ready']) + '.go')
        while not go.exists():  # every node up (their imports done) and matched
            time.sleep(0.02)
        cpu0 = {name: _cpu_s(p) for name, p in ps.items()}
        source[0].wait()
        cpu = {name: _cpu_s(p) - cpu0[name] for name, p in ps.items()}
        (work / 'stop').touch()
        time.sleep(0.5)
        for p, _, _ in procs:
            _stop(p)
        if burner is not None:
            _stop(burner)
        results = {name: json.loads(files['result'].read_text())
                   for _, files, name in procs + [source]
                   if files is not None and files['result'].exists()}
    src, sink = results['source'], results['sink']
    cpu['source'] = src['cpu_s']
    return {'label': label, 'sent': src['sent'], 'late': src['late'], 't0': src['t0'],
            'got': sink['got'], 'cpu_s': cpu, 'load': load,
            'lost': udp_rcvbuf_errors() - lost0}


def labels(secure: bool = True) -> list[str]:
    """Every configuration, in the order run; ``secure``: with the secured twins."""
    out = []
    for layout in GRAPH_LAYOUTS:
        out += [f'chain, {layout}, {ex}' for ex in EXECUTORS]
        for ex in EXECUTORS:
            out += [f'graph, {layout}, {ex}'] + ([f'graph, {layout}, {ex}, secure']
                                                 if secure else [])
        out.append(f'graph, {layout}, events, rosidl')
    return out + ['graph, composed, events, dds']


def _graph_cpu(row) -> float:
    """CPU seconds of the graph's processes, without the source and the sink."""
    return sum(v for k, v in row['cpu_s'].items() if k not in ('source', 'sink'))


def report(rows, seconds):
    import numpy as np

    print(f'{"configuration":<30} {"offered":>8} {"on time":>7} {"in":>6} {"out":>6} '
          f'{"dropped":>7} {"p50 ms":>7} {"p99 ms":>7} {"max ms":>7} {"lag+ ms":>8} '
          f'{"wd":>5} {"load":>5} {"lost":>5} {"graph":>6}  CPU us per sample per process')
    base, plain = {}, {}
    for r in rows:
        # Commands of the samples sent, once each; the supervisor's watchdog ticks (half a
        # period off the grid) are not samples.
        got = np.asarray(r['got'], dtype=np.int64).reshape(-1, 2)
        idx, off = np.divmod(got[:, 0] - r['t0'], PERIOD_NS)
        ticks = int(np.count_nonzero((off != 0) & (idx < r['sent'] - 1)))  # not the final ramp
        got = got[(off == 0) & (idx >= 0) & (idx < r['sent'])]
        _, first = np.unique(got[:, 0], return_index=True)
        lat = (got[np.sort(first), 1] - got[np.sort(first), 0]) * 1e-6
        n = lat.size
        p50, p99, mx = (np.percentile(lat, q) if n else float('nan') for q in (50, 99, 100))
        tenth = max(n // 10, 1)
        growth = (np.median(lat[-tenth:]) - np.median(lat[:tenth])) if n else float('nan')
        per = 1e6 / max(r['sent'], 1)  # CPU seconds to us per sample offered
        cpu = ', '.join(f'{k} {v * per:.0f}' for k, v in r['cpu_s'].items())
        print(f'{r["label"]:<30} {r["sent"] / seconds:7.0f}Hz '
              f'{100 * (1 - r["late"] / max(r["sent"], 1)):6.0f}% {r["sent"]:6d} {n:6d} '
              f'{r["sent"] - n:7d} {p50:7.2f} {p99:7.2f} {mx:7.1f} {growth:8.2f} {ticks:5d} '
              f'{r["load"]:5.1f} {r["lost"]:5d} {_graph_cpu(r) * per:6.0f}  {cpu}')
        kind, layout, executor, *rest = r['label'].split(', ')
        if kind == 'chain':
            base[layout, executor] = p99
        elif 'rosidl' in rest and (layout, executor) in plain:
            print(f'{"":<30} CDR streams (wire) / rclpy messages ({layout}): p99 '
                  f'{plain[layout, executor][1] / p99:.2f}, graph CPU per sample '
                  f'{plain[layout, executor][2] / _graph_cpu(r):.2f}')
        elif 'secure' in rest and (layout, executor) in plain:
            print(f'{"":<30} secured / plain ({layout}, {executor}): p50 '
                  f'{p50 / plain[layout, executor][0]:.2f}, p99 '
                  f'{p99 / plain[layout, executor][1]:.2f}, graph CPU '
                  f'{_graph_cpu(r) / plain[layout, executor][2]:.2f}')
        elif (layout, executor) in base:
            print(f'{"":<30} p99 / chain p99 ({layout}, {executor}): '
                  f'{p99 / base[layout, executor]:.2f}')
        if kind == 'graph' and not rest:
            plain[layout, executor] = (p50, p99, _graph_cpu(r))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--bag', default=str(REPO / 'bags' / 'stoop_10kg'))
    ap.add_argument('--params', default=str(REPO / 'src' / 'ergoskel_bringup' / 'config' /
                                            'ergoskel.yaml'))
    ap.add_argument('--only', action='append',
                    help='a configuration label, e.g. "graph, split, events", "cost" for the '
                    'node costs or "message" for the parts of a message\'s cost (repeatable; '
                    'default: all, then the node costs and the message parts)')
    ap.add_argument('--secure', action='store_true',
                    help='run each graph configuration secured too (SROS2), beside the plain')
    ap.add_argument('--realtime', action='store_true',
                    help="the graph's loop processes at real-time priority (--realtime)")
    ap.add_argument('--load', action='store_true',
                    help='keep one core busy beside every configuration')
    ap.add_argument('--role', help=argparse.SUPPRESS)
    for hidden in ('--ready', '--result', '--stop'):
        ap.add_argument(hidden, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if rclpy is None:
        print('live_graph_bench: skipped: rclpy (ROS 2 Jazzy) is not installed here; source '
              'a Jazzy environment and the built workspace (docs/ros2.md).')
        return
    if args.role:
        run_role(args)
        return
    rows = []
    only = args.only or labels(args.secure) + ['cost', 'message']
    for label in only:
        if label not in labels() + ['cost', 'message']:
            raise SystemExit(f'live_graph_bench: no configuration {label!r}; one of: '
                             + '; '.join(labels() + ['cost']))
    for k, label in enumerate(only):  # a DDS domain each: no cross-talk
        if label not in ('cost', 'message'):
            rows.append(run_config(label, args, dict(os.environ, ROS_DOMAIN_ID=str(100 + k))))
    if rows:
        print(f'loop processes at real-time priority: {"yes" if args.realtime else "no"}; '
              f'one core kept busy beside: {"yes" if args.load else "no"}')
        report(rows, args.seconds)
    if 'cost' in only:
        with tempfile.TemporaryDirectory() as tmp:
            proc, files = _spawn('node-cost', Path(tmp), args,
                                 dict(os.environ, ROS_DOMAIN_ID='99'))
            proc.wait()
            cost = json.loads(files['result'].read_text())
        print('per-message cost, us per sample (median of 5 rounds of 1000), composed on '
              'EventsExecutor without DDS between the nodes: ' + ', '.join(f'{k} {v:.0f}' for k, v in cost.items())
              + f'; all {sum(cost.values()):.0f}')
    if 'message' in only:
        print('a message between two processes, us of CPU (EventsExecutor, 1 kHz, '
              f'{args.seconds:g} s each way):')
        for line in message_costs(args, dict(os.environ, ROS_DOMAIN_ID='98')):
            print('  ' + line)


if __name__ == '__main__':
    main()
