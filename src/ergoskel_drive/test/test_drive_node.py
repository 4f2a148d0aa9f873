"""The drive node under real rclpy, against the simulated drive on python-can's virtual bus:
its lifecycle through the same services `ros2 lifecycle set` calls, zero current whenever it
is not active, the drive's answers on the motor's topics, and a drive fault on /diagnostics."""

import itertools
import os

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: node tests need the real rclpy')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common.ros_io import stamp_ns, vector  # noqa: E402
from ergoskel_common.ros_testing import Probe  # noqa: E402
from ergoskel_drive import cia402 as S  # noqa: E402
from ergoskel_drive.drive_node import DriveNode  # noqa: E402

CHANNELS = itertools.count()
OWN_DOMAIN = 150 + os.getpid() % 80
OUTPUTS = {C.MOTOR_JOINT: JointState, C.MOTOR_ELECTRICAL: Vector3Stamped,
           C.DIAGNOSTICS: DiagnosticArray}


class Lifecycle:
    """Calls the node's lifecycle services, as `ros2 lifecycle set` and `get` do."""

    def __init__(self, probe: Probe) -> None:
        self.probe = probe
        self.change = probe.probe.create_client(ChangeState, f'/{DriveNode.NODE_NAME}/change_state')
        self.get = probe.probe.create_client(GetState, f'/{DriveNode.NODE_NAME}/get_state')
        probe.spin_until(lambda: self.change.service_is_ready() and self.get.service_is_ready())

    def call(self, client, request):
        future = client.call_async(request)
        self.probe.spin_until(future.done)
        return future.result()

    def set(self, transition: int) -> bool:
        return self.call(self.change, ChangeState.Request(
            transition=Transition(id=transition))).success

    def state(self) -> str:
        return self.call(self.get, GetState.Request()).current_state.label


@pytest.fixture
def graph():
    """make(**params): (node, probe, lifecycle), the parameters set on the command line."""
    made = []

    def make(**params):
        values = {'channel': f'ergoskel_node_test_{next(CHANNELS)}',
                  'heartbeat_timeout_s': 0.2, 'rpdo_timeout_s': 0.2, 'sync_window_s': 0.05,
                  'stop_ramp_s': 0.01, **params}
        args = ['--ros-args'] + [a for k, v in values.items() for a in ('-p', f'{k}:={v}')]
        # A domain of its own: the launch tests' graphs, run beside it by colcon test,
        # publish the motor's topics and the supervisor's command too.
        rclpy.init(args=args, domain_id=OWN_DOMAIN)
        node = DriveNode()
        probe = Probe(node, OUTPUTS, {C.SAFETY_COMMAND: Vector3Stamped})
        made.append(probe)
        return node, probe, Lifecycle(probe)

    yield make
    for probe in made:
        probe.close()
    rclpy.try_shutdown()


def answer_at(probe, topic, t):
    """The node's message on ``topic`` stamped ``t`` (another graph on the same domain may
    publish there too, at other stamps)."""
    probe.spin_until(lambda: any(stamp_ns(m) == t for m in probe.got[topic]))
    return next(m for m in probe.got[topic] if stamp_ns(m) == t)


def command(probe, t, current_a, hip=0.2, rate=0.0):
    """One supervisor command; the drive's answer on both topics, at its stamp."""
    probe.publish(C.SAFETY_COMMAND, vector(t, C.HIP_FRAME, x=current_a, y=rate, z=hip))
    el = answer_at(probe, C.MOTOR_ELECTRICAL, t)
    return el.vector.x, answer_at(probe, C.MOTOR_JOINT, t)


def off(current_a):
    """No current: the armature's, decaying through its inductance, or the one published."""
    return abs(current_a) < 1e-9


def statuses(probe):
    return [s for a in probe.got[C.DIAGNOSTICS] for s in a.status
            if s.name == C.DRIVE_STATUS_NAME]


def test_configure_activate_deactivate_activate_and_zero_current_while_not_active(graph):
    node, probe, life = graph()
    assert life.state() == 'unconfigured'
    assert life.set(Transition.TRANSITION_CONFIGURE) and life.state() == 'inactive'
    sim = node.plant.sim
    t = itertools.count(1_000_000, 1_000_000)
    # Inactive: every command is answered, with no current, however large.
    for _ in range(5):
        current, js = command(probe, next(t), 6.0, hip=0.25)
        assert off(current) and off(sim.current_a)
    assert js.position[0] == pytest.approx(0.25, abs=1e-5)  # the drive's encoder
    assert sim.state != S.ENABLED

    assert life.set(Transition.TRANSITION_ACTIVATE) and life.state() == 'active'
    for _ in range(30):
        current, js = command(probe, next(t), 4.0)
    assert current == pytest.approx(4.0, abs=0.01) and sim.state == S.ENABLED
    assert js.effort[0] == pytest.approx(4.0 * 0.1157 * 60, abs=0.5)

    assert life.set(Transition.TRANSITION_DEACTIVATE) and life.state() == 'inactive'
    assert off(sim.current_a) and sim.state != S.ENABLED  # ramped down, power stage off
    for _ in range(5):
        current, _ = command(probe, next(t), 4.0)
        assert off(current)

    assert life.set(Transition.TRANSITION_ACTIVATE)  # mid-lift, on again
    for _ in range(30):
        current, _ = command(probe, next(t), 3.0)
    assert current == pytest.approx(3.0, abs=0.01)
    messages = [s.message for s in statuses(probe)]
    assert [m.split(':')[0] for m in messages] == ['configured', 'active', 'inactive', 'active']
    assert all(s.level != DiagnosticStatus.ERROR for s in statuses(probe))

    assert life.set(Transition.TRANSITION_ACTIVE_SHUTDOWN) and life.state() == 'finalized'
    assert off(sim.current_a)


def test_a_drive_fault_goes_to_diagnostics_and_the_current_to_zero(graph):
    node, probe, life = graph()
    assert life.set(Transition.TRANSITION_CONFIGURE) and life.set(Transition.TRANSITION_ACTIVATE)
    t = itertools.count(1_000_000, 1_000_000)
    for _ in range(20):
        command(probe, next(t), 4.0)
    node.plant.sim.inject('over_current')
    probe.spin_until(lambda: node.plant.fault is not None)
    current, _ = command(probe, next(t), 4.0)
    assert off(current)
    probe.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR for s in statuses(probe)))
    error = [s for s in statuses(probe) if s.level == DiagnosticStatus.ERROR][0]
    assert error.message.startswith('emcy: EMCY 0x2310') and 'over-current' in error.message
    assert {v.key: v.value for v in error.values} == {'fault': 'emcy'}
    for _ in range(5):
        assert off(command(probe, next(t), 4.0)[0])
    # Deactivate and activate again: a fault reset, and the drive follows once more.
    assert life.set(Transition.TRANSITION_DEACTIVATE) and life.set(Transition.TRANSITION_ACTIVATE)
    for _ in range(30):
        current, _ = command(probe, next(t), 2.0)
    assert current == pytest.approx(2.0, abs=0.01)


def test_when_the_commands_stop_the_drive_quick_stops_and_the_node_says_so(graph):
    """The supervisor died: no command comes, so none is answered, and the drive's RPDO
    deadline (0.2 s here) quick-stops the motor; its EMCY reaches /diagnostics all the same."""
    node, probe, life = graph()
    assert life.set(Transition.TRANSITION_CONFIGURE) and life.set(Transition.TRANSITION_ACTIVATE)
    t = itertools.count(1_000_000, 1_000_000)
    for _ in range(20):
        current, _ = command(probe, next(t), 4.0)
    assert current == pytest.approx(4.0, abs=0.01)
    probe.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR for s in statuses(probe)))
    error = [s for s in statuses(probe) if s.level == DiagnosticStatus.ERROR][0]
    assert error.message.startswith('emcy: EMCY 0x8250') and 'RPDO deadline' in error.message
    assert off(node.plant.sim.current_a) and node.plant.sim.state != S.ENABLED


def test_configure_fails_with_the_reason_when_no_drive_answers(graph):
    node, probe, life = graph(simulated=False, find_timeout_s=0.1)
    assert not life.set(Transition.TRANSITION_CONFIGURE)
    assert life.state() == 'unconfigured'
    probe.spin_until(lambda: statuses(probe))
    status = statuses(probe)[-1]
    assert status.level == DiagnosticStatus.ERROR
    assert status.message.startswith('not configured: not_found: no answer from drive node 2')


def test_parameters_are_described_and_the_bus_cannot_change_while_running(graph):
    node, probe, life = graph()
    desc = node.describe_parameter('heartbeat_timeout_s')
    assert desc.read_only and 's' in desc.description
    assert not node.set_parameters([Parameter('channel', value='can0')])[0].successful
    assert life.set(Transition.TRANSITION_CONFIGURE)
    assert node.set_parameters([Parameter('supply_voltage_v', value=24.0)])[0].successful
    assert node.plant.sim.motor.params.supply_voltage_v == 24.0
