"""The live graph at 1 kHz under real ROS 2: drops, latency and CPU, beside a plain rclpy chain.

Run by hand where ROS 2 Jazzy and the built workspace are sourced:

    python bench/live_graph_bench.py [--seconds 10] [--bag bags/stoop_10kg]

Measures, side by side in this one run:

* ``chain, processes``: a source, five relays and a sink, one process each (the baseline);
* ``chain, one process``: the same seven nodes on one SingleThreadedExecutor;
* ``graph, processes``: the ergoskel graph with one process per node (``ros2 run``, each on
  ergoskel_common's StreamExecutor; what ``composed:=false`` launches);
* ``graph, one process``: the same nodes in one process (``ros2 run ergoskel_bringup graph``,
  what the launch file runs by default), their topics to each other delivered in-process.

A source offers samples at 1 kHz (catching up on late ones, so the offered rate holds;
``on time`` is the share of samples sent within a period of when they were due), each
stamped with the wall clock: alone in its process it paces itself with sleeps, as a
driver would; in the one-process chain it is a 1 ms timer. For the graph the samples are
the bag's insole and joint-state messages, and the sink listens to
``/safety/motor_command``, the graph's last word. ``out`` counts the samples that got a
command within a second of the last one sent (the supervisor's watchdog ticks, half a
period off the sample grid, are not samples: ``wd`` counts those before the last sample,
each one a moment the supervisor found its inputs stale; after it, the supervisor rightly
ramps the motor down, the source having stopped). Latency is sink arrival minus the stamp
the command carries from its sample; ``lag growth`` is the median latency of the last
tenth of the run minus that of the first (a graph that cannot keep up grows it without
bound). CPU is each process's user+system time over the run, its DDS threads included.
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
         ('ergoskel_motor_sim', 'motor'))
CHAIN = 5  # relays
PERIOD_NS = 1_000_000


# --- the roles, each run in its own process (or together in one) ------------------------------

def _now_ns(node) -> int:
    return node.get_clock().now().nanoseconds


class Source:
    """Publishes sample k when the wall clock says so.

    Starts once ``matched()`` (every subscriber discovered), so no sample is sent to nobody.
    Driven by :meth:`pace` when alone in its process, else by a 1 ms timer.
    """

    def __init__(self, node, publish, count: int, matched, timer: bool):
        self.node, self.publish, self.count, self.matched = node, publish, count, matched
        self.sent = 0
        self.late = 0  # samples sent more than one period after they were due
        self.t0 = None
        if timer:
            node.create_timer(PERIOD_NS * 1e-9, self.tick)

    def pace(self):
        while not self.done:
            self.tick()
            due = None if self.t0 is None else self.t0 + self.sent * PERIOD_NS
            time.sleep(0.01 if due is None else max(due - _now_ns(self.node), 0) * 1e-9)

    def tick(self):
        now = _now_ns(self.node)
        if self.t0 is None:
            if not self.matched():
                return
            self.t0 = now
        due = min((now - self.t0) // PERIOD_NS + 1, self.count)
        while self.sent < due:
            t = self.t0 + self.sent * PERIOD_NS
            self.late += now - t > PERIOD_NS
            self.publish(self.sent, t)
            self.sent += 1

    @property
    def done(self) -> bool:
        return self.sent >= self.count


class Sink:
    """(stamp, arrival) of every message on ``topic``; ``stream``: taken as the graph's nodes
    take them."""

    def __init__(self, node, msg_type, topic, stream: bool):
        from ergoskel_common.ros_io import STREAM_QOS, stamp_ns, subscribe
        self.node, self.got = node, []
        if stream:
            subscribe(node, msg_type, topic, lambda ms: self.got.extend(
                (stamp_ns(m), _now_ns(node)) for m in ms))
        else:
            node.create_subscription(msg_type, topic, lambda m: self.got.append(
                (stamp_ns(m), _now_ns(node))), STREAM_QOS)


def chain_nodes(seconds: float, roles: list[str]):
    """The baseline chain's nodes for ``roles`` (source, relay<i>, sink) on this context."""
    from geometry_msgs.msg import Vector3Stamped

    from ergoskel_common.ros_io import STREAM_QOS, vector
    made = {}
    for role in roles:
        node = rclpy.create_node(f'bench_{role}')
        if role == 'source':
            pub = node.create_publisher(Vector3Stamped, '/bench/c0', STREAM_QOS)
            made[role] = (node, Source(node, lambda k, t, pub=pub: pub.publish(
                vector(t, 'bench', x=float(k))), int(seconds * 1000),
                lambda pub=pub: pub.get_subscription_count() >= 1, timer=len(roles) > 1))
        elif role.startswith('relay'):
            i = int(role[5:])
            pub = node.create_publisher(Vector3Stamped, f'/bench/c{i + 1}', STREAM_QOS)
            node.create_subscription(Vector3Stamped, f'/bench/c{i}', pub.publish, STREAM_QOS)
            made[role] = (node, None)
        else:
            made[role] = (node, Sink(node, Vector3Stamped, f'/bench/c{CHAIN}', stream=False))
    return made


def graph_source(seconds: float, bag: Path):
    """A node publishing the bag's insole and joint samples, restamped, at 1 kHz."""
    import numpy as np
    from sensor_msgs.msg import JointState, PointCloud2

    from ergoskel_common import contract as C
    from ergoskel_common.ros_io import STREAM_QOS, cloud, header, joint_state
    from ergoskel_runtime import topics as T
    from ergoskel_runtime.bagio import read_topics

    cols = read_topics(bag, T.REQUIRED_INPUTS)
    v, j = cols[T.INSOLE_VOLTAGE.name], cols[T.JOINT_STATES.name]
    n = v['stamp_ns'].size
    # Made before the run: each sample then costs the source a new stamp and two publishes.
    clouds = [cloud(0, C.INSOLE_FRAME, C.VOLTAGE_POINT_FIELDS, np.column_stack(
        [[v[f'x{i}'][k] for i in range(4)], np.zeros(4), np.zeros(4),
         [v[f'voltage{i}'][k] for i in range(4)]])) for k in range(n)]
    joints = [joint_state(0, C.HIP_FRAME, C.DEVICE_JOINTS,
                          [j['hip_flexion_rad'][k], j['torso_flexion_rad'][k]],
                          [j['hip_velocity_rad_s'][k], j['torso_velocity_rad_s'][k]])
              for k in range(n)]
    node = rclpy.create_node('bench_source')
    pv = node.create_publisher(PointCloud2, C.INSOLE_VOLTAGE, STREAM_QOS)
    pj = node.create_publisher(JointState, C.JOINT_STATES, STREAM_QOS)

    def publish(k, t):
        stamp = header(t, '').stamp
        for pub, msg in ((pj, joints[k % n]), (pv, clouds[k % n])):
            msg.header.stamp = stamp
            pub.publish(msg)

    # The insole voltages go to the insole and safety nodes, the angles to hd,
    # required_torque and safety.
    return node, Source(node, publish, int(seconds * 1000), lambda: (
        pv.get_subscription_count() >= 2 and pj.get_subscription_count() >= 3), timer=False)


def run_role(args) -> None:
    """One process of a configuration; writes what it measured to ``args.result``."""
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor

    from ergoskel_common import contract as C
    from ergoskel_common.ros_executor import StreamExecutor

    rclpy.init(args=['--ros-args', '--params-file', args.params] if args.params else None)
    # The baseline chain on rclpy's stock executor; ergoskel's side on the one its nodes use.
    ex = SingleThreadedExecutor() if args.role.startswith('chain') else StreamExecutor()
    nodes, source, sink = [], None, None
    if args.role.startswith('chain'):
        roles = (['source'] + [f'relay{i}' for i in range(CHAIN)] + ['sink']
                 if args.role == 'chain-all' else [args.role[6:]])
        for role, (node, part) in chain_nodes(args.seconds, roles).items():
            nodes.append(node)
            source = part if role == 'source' else source
            sink = part if role == 'sink' else sink
    elif args.role == 'graph-source':
        node, source = graph_source(args.seconds, Path(args.bag))
        nodes.append(node)
    elif args.role == 'graph-sink':
        node = rclpy.create_node('bench_sink')
        sink = Sink(node, Vector3Stamped, C.SAFETY_COMMAND, stream=True)
        nodes.append(node)
    for node in nodes:
        ex.add_node(node)
    Path(args.ready).touch()
    if args.role in ('graph-source', 'chain-source'):
        source.pace()
    end = None
    while rclpy.ok():
        if source is None and Path(args.stop).exists():
            break
        if source is not None and source.done and end is None:
            end = time.monotonic() + 1.0
        if end is not None and time.monotonic() > end:
            break
        ex.spin_once(timeout_sec=0.05 if source is None else 0.0005)
        if source is None and sink is None and Path(args.stop).exists():
            break
    out = {'cpu_s': sum(os.times()[:2])}
    if source is not None:
        out.update(sent=source.sent, late=source.late, t0=source.t0)
    if sink is not None:
        out['got'] = sink.got
    Path(args.result).write_text(json.dumps(out))
    ex.shutdown()
    rclpy.try_shutdown()


# --- the orchestra -------------------------------------------------------------------------

def _spawn(role, work, args):
    files = {k: work / f'{role}.{k}' for k in ('ready', 'result')}
    cmd = [sys.executable, __file__, '--role', role, '--seconds', str(args.seconds),
           '--bag', str(args.bag), '--ready', str(files['ready']), '--result',
           str(files['result']), '--stop', str(work / 'stop')]
    if args.params:
        cmd += ['--params', str(args.params)]
    return subprocess.Popen(cmd, env=args.env, start_new_session=True), files


def _ros2_run(pkg, exe, args):
    cmd = ['ros2', 'run', pkg, exe, '--ros-args', '--params-file', str(args.params)]
    return subprocess.Popen(cmd, env=args.env, stdout=subprocess.DEVNULL,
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


def run_config(label: str, args) -> dict:
    """Start one configuration, let the source play, collect the numbers."""
    import psutil

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        procs = []      # (Popen, files or None, name)
        if label == 'chain, processes':
            for role in [f'chain-relay{i}' for i in range(CHAIN)] + ['chain-sink']:
                procs.append((*_spawn(role, work, args), role))
            source_role = 'chain-source'
        elif label == 'chain, one process':
            procs.append((*_spawn('chain-all', work, args), 'chain-all'))
            source_role = None
        elif label == 'graph, processes':
            procs += [(_ros2_run(pkg, exe, args), None, exe) for pkg, exe in GRAPH]
            procs.append((*_spawn('graph-sink', work, args), 'sink'))
            source_role = 'graph-source'
        else:
            procs.append((_ros2_run('ergoskel_bringup', 'graph', args), None, 'graph'))
            procs.append((*_spawn('graph-sink', work, args), 'sink'))
            source_role = 'graph-source'
        for _, files, _ in procs:
            while files is not None and not files['ready'].exists():
                time.sleep(0.05)
        time.sleep(3.0)  # discovery, and every node's subscriptions matched
        ps = {name: psutil.Process(p.pid) for p, _, name in procs}
        cpu0 = {name: _cpu_s(p) for name, p in ps.items()}
        source = None
        if source_role:
            source = (*_spawn(source_role, work, args), 'source')
            source[0].wait()
        else:
            while not procs[0][1]['result'].exists():
                time.sleep(0.1)
        time.sleep(1.0)
        cpu = {name: _cpu_s(p) - cpu0[name] for name, p in ps.items()}
        (work / 'stop').touch()
        time.sleep(0.5)
        for p, _, _ in procs:
            _stop(p)
        results = {name: json.loads(files['result'].read_text())
                   for _, files, name in procs + ([source] if source else [])
                   if files is not None and files['result'].exists()}
    src = results.get('source') or results.get('chain-all')
    sink = results.get('sink') or results.get('chain-sink') or results.get('chain-all')
    if source:
        cpu['source'] = src['cpu_s']
    return {'label': label, 'sent': src['sent'], 'late': src['late'], 't0': src['t0'],
            'got': sink['got'], 'cpu_s': cpu}


def report(rows, seconds):
    import numpy as np

    print(f'{"configuration":<20} {"offered":>8} {"on time":>7} {"in":>6} {"out":>6} '
          f'{"dropped":>7} {"p50 ms":>7} {"p99 ms":>7} {"max ms":>7} {"lag+ ms":>8} '
          f'{"wd":>5}  CPU % per process')
    base = {}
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
        cpu = ', '.join(f'{k} {100 * v / seconds:.0f}' for k, v in r['cpu_s'].items())
        print(f'{r["label"]:<20} {r["sent"] / seconds:7.0f}Hz '
              f'{100 * (1 - r["late"] / max(r["sent"], 1)):6.0f}% {r["sent"]:6d} {n:6d} '
              f'{r["sent"] - n:7d} {p50:7.2f} {p99:7.2f} {mx:7.1f} {growth:8.2f} {ticks:5d}  '
              f'{cpu}')
        kind, layout = r['label'].split(', ')  # like against like: processes, one process
        if kind == 'chain':
            base[layout] = (p99, r['sent'] - n)
        elif layout in base:
            print(f'{"":<20} p99 / chain p99 ({layout}): {p99 / base[layout][0]:.2f}; '
                  f'drops {r["sent"] - n} (chain {base[layout][1]})')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--bag', default=str(REPO / 'bags' / 'stoop_10kg'))
    ap.add_argument('--params', default=str(REPO / 'src' / 'ergoskel_bringup' / 'config' /
                                            'ergoskel.yaml'))
    ap.add_argument('--only', help='one configuration label (default: all four)')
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
    labels = [args.only] if args.only else ['chain, processes', 'chain, one process',
                                            'graph, processes', 'graph, one process']
    rows = []
    for k, label in enumerate(labels):  # a DDS domain of its own each: no cross-talk
        args.env = dict(os.environ, ROS_DOMAIN_ID=str(100 + k))
        rows.append(run_config(label, args))
    report(rows, args.seconds)


if __name__ == '__main__':
    main()
