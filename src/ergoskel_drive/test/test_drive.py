"""The CiA 402 master (ergoskel_drive.drive) against the simulated drive, on python-can's
virtual bus: the state machine there and back, torque mode, and each fault ending at zero
current. No ROS."""

import itertools
import math
import time

import canopen
import pytest
from canopen.profiles.p402 import State402

from ergoskel_drive import cia402 as S
from ergoskel_drive.drive import Drive, DriveFault, DriveParams
from ergoskel_drive.sim_drive import EDS, SimulatedDrive
from ergoskel_motor_sim.dc_motor import DcMotor

CHANNELS = itertools.count()
# Deadlines short enough for a test to see them run out, long enough that a loaded test
# machine does not trip them by itself.
FAST = dict(heartbeat_period_s=0.01, heartbeat_timeout_s=0.15, rpdo_timeout_s=0.15,
            sync_window_s=0.05)


def wait_until(condition, timeout_s=3.0):
    """Poll ``condition`` until true; whether it came true within ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.002)
    return condition()


@pytest.fixture
def bus():
    """A fresh virtual bus: (master params, simulated drive)."""
    channel = f'ergoskel_test_{next(CHANNELS)}'
    net = canopen.Network()
    net.connect(interface='virtual', channel=channel)
    sim = SimulatedDrive(net)
    drives = []

    def drive(**overrides):
        d = Drive(DriveParams(channel=channel, **{**FAST, **overrides}))
        drives.append(d)
        return d

    yield drive, sim
    for d in drives:
        d.close()
    sim.close()
    net.disconnect()


def enabled(drive_of, sim):
    d = drive_of()
    d.configure()
    d.enable()
    return d


def test_eds_is_a_cia402_servo_with_every_object_the_master_maps():
    od = canopen.import_od(EDS, 2)
    assert od[0x1000].default & 0xFFFF == 0x0192  # CiA 402 device profile
    assert od[0x6502].default & 0x0200  # cyclic synchronous torque supported
    for name in ('Controlword', 'Modes of operation', 'Target torque', 'Statusword',
                 'Modes of operation display', 'Torque actual value', 'Current actual value',
                 'Position actual value', 'Velocity actual value', 'Joint torque actual value',
                 'Motor voltage actual value'):
        assert od[name].pdo_mappable, name
    assert od[0x1400][1].default == 0x202 and od[0x1800][1].default == 0x182


# The transitions a master commands (the others the drive makes by itself).
COMMANDED = sorted(pair for pair in State402.TRANSITIONTABLE
                   if pair[0] not in ('START', 'NOT READY TO SWITCH ON', 'FAULT REACTION ACTIVE'))


@pytest.mark.parametrize('pair', COMMANDED)
def test_the_drive_follows_every_transition_the_master_library_commands(pair):
    start, target = pair
    assert S.next_state(start, State402.TRANSITIONTABLE[pair], 0) == target


def test_fault_reset_needs_a_rising_edge():
    assert S.next_state(S.FAULT, 0x80, 0x80) == S.FAULT
    assert S.next_state(S.FAULT, 0x80, 0x00) == S.DISABLED
    assert S.state_of(S.statusword(S.ENABLED)) == S.ENABLED


def test_switch_on_disabled_to_operation_enabled_and_back(bus):
    drive_of, sim = bus
    d = drive_of()
    d.configure()
    assert d.rated_torque_nm == pytest.approx(0.463) and d.rated_current_a == pytest.approx(4.0)
    assert sim.state == S.DISABLED
    d.enable()
    assert sim.state == S.ENABLED
    assert d.cycle(3.0).current_a == pytest.approx(3.0, abs=0.004)
    d.disable()
    assert sim.state == S.READY and sim.current_a == pytest.approx(0.0, abs=1e-9)
    d.enable()
    assert d.cycle(1.0).current_a == pytest.approx(1.0, abs=0.004)


def test_configure_sets_the_cycle_the_mode_and_the_deadlines_in_the_drive(bus):
    drive_of, sim = bus
    d = drive_of()
    d.configure()
    od = sim.node.sdo
    assert od['Communication cycle period'].raw == 1000          # us: one SYNC a sample
    assert od['Synchronous window length'].raw == 50000          # us
    assert od['Modes of operation'].raw == S.CST
    assert od['Producer heartbeat time'].raw == 10                # ms
    assert od[0x1016][1].raw == (1 << 16) | 150                   # master node 1, 150 ms
    assert od[0x1400][5].raw == 150                               # RPDO deadline, ms
    assert d.rated_torque_nm == pytest.approx(0.463) and d.rated_current_a == 4.0
    assert d.node.nmt.state == 'OPERATIONAL'


def test_torque_mode_moves_the_motor_model_one_step_a_sync(bus):
    """The answer is the project's DC motor stepped on the current the target torque
    stands for: the only difference is the per-mille quantisation of 0x6071."""
    drive_of, sim = bus
    d = enabled(drive_of, sim)
    sim.motor.reset()
    model = DcMotor(sim.motor.params)
    worst_nm = 0.0
    step_a = d.rated_torque_nm * 1e-3 / d.motor.kt_nm_per_a  # one per mille, in amperes
    for k in range(300):
        hip, rate = 0.5 * math.sin(2e-3 * k), 1e-3 * math.cos(2e-3 * k)
        current = 6.0 * math.sin(0.03 * k)
        sim.move(hip, rate)
        answer = d.cycle(current)
        sent = round(current / step_a) * step_a
        out = model.step(sent, rate)
        assert answer.joint_torque_nm == pytest.approx(out.joint_torque_nm, abs=1e-3)
        assert answer.hip_rad == pytest.approx(hip, abs=1e-5)
        worst_nm = max(worst_nm, abs(answer.joint_torque_nm
                                     - current * d.motor.kt_nm_per_a * d.motor.gear_ratio))
    assert sim.syncs >= 300
    assert 0.0 < worst_nm  # the motor is a plant, not an echo: friction and inertia show


def stopped(sim, d):
    """The motor has no current, and the master commands none however asked."""
    assert wait_until(lambda: sim.current_a == pytest.approx(0.0, abs=1e-6))
    d.cycle(5.0)
    assert d.fault is not None
    assert sim.demand_a == 0.0 and sim.state != S.ENABLED


@pytest.mark.parametrize('fault,kind,code', [
    ('over_current', 'emcy', S.EMCY_OVER_CURRENT),
    ('following_error', 'emcy', S.EMCY_FOLLOWING_ERROR),
])
def test_an_emcy_trips_the_master_and_the_drive_holds_zero(bus, fault, kind, code):
    drive_of, sim = bus
    d = enabled(drive_of, sim)
    d.cycle(4.0)
    sim.inject(fault)
    assert wait_until(lambda: d.fault is not None)
    answer = d.cycle(4.0)
    assert d.fault.kind == kind and f'0x{code:04X}' in str(d.fault)
    assert answer.current_a == 0.0  # a faulted drive still answers: with no current
    assert sim.state == S.FAULT
    stopped(sim, d)
    d.enable()  # fault reset, then on again
    assert sim.state == S.ENABLED


def test_a_drive_that_drops_out_of_operation_enabled(bus):
    drive_of, sim = bus
    d = enabled(drive_of, sim)
    d.cycle(4.0)
    sim.inject('disable')
    d.cycle(4.0)
    assert d.fault.kind == 'left_enabled' and 'SWITCH ON DISABLED' in str(d.fault)
    stopped(sim, d)


def test_a_lost_heartbeat(bus):
    drive_of, sim = bus
    d = enabled(drive_of, sim)
    sim.inject('heartbeat')

    def tripped():
        d.cycle(2.0)
        return d.fault is not None and d.fault.kind == 'heartbeat'
    assert wait_until(tripped)
    assert 'lost heartbeat from drive node 2' in str(d.fault)
    stopped(sim, d)


def test_a_sync_overrun(bus):
    drive_of, sim = bus
    d = drive_of(sync_window_s=0.01)  # the simulated overrun answers 25 ms late
    d.configure()
    d.enable()
    d.cycle(2.0)
    sim.inject('overrun')
    assert d.cycle(2.0) is None
    assert d.fault.kind == 'sync_overrun' and 'within 10 ms' in str(d.fault)
    sim.answer_delay_s = 0.0
    assert wait_until(lambda: sim.demand_a == 0.0 and sim.syncs > 0)


def test_a_bus_that_goes_quiet(bus):
    """At the first unanswered SYNC a quiet bus looks like an overrun; once the heartbeat
    is late too, the master says the bus is quiet."""
    drive_of, sim = bus
    d = enabled(drive_of, sim)
    d.cycle(2.0)
    sim.inject('quiet')

    def quiet():
        assert d.cycle(2.0) is None
        return any(f.kind == 'bus_quiet' for f in d.faults)
    assert wait_until(quiet)
    assert d.fault.kind in ('sync_overrun', 'bus_quiet')


def test_a_bus_that_cannot_send(bus):
    drive_of, sim = bus
    d = enabled(drive_of, sim)
    d.network.bus.shutdown()
    assert d.cycle(2.0) is None
    assert d.fault.kind == 'bus_error'


def test_no_drive_on_the_bus():
    d = Drive(DriveParams(channel='ergoskel_test_empty', node_id=9, find_timeout_s=0.2, **FAST))
    with pytest.raises(DriveFault) as e:
        d.configure()
    d.disable()  # nothing to switch off, and no PDO map to send it with: a no-op
    d.close()
    assert e.value.kind == 'not_found' and 'drive node 9' in str(e.value)


@pytest.mark.parametrize('how,code', [('heartbeat', S.EMCY_HEARTBEAT),
                                      ('commands', S.EMCY_RPDO_TIMEOUT)])
def test_the_drive_quick_stops_when_its_commander_stops(bus, how, code):
    """The supervisor or the drive node dies: the drive's own heartbeat consumer (the master
    is gone) or RPDO deadline (the master lives, the commands stopped) takes the current to
    zero, where a drive without them would hold its last torque."""
    drive_of, sim = bus
    d = enabled(drive_of, sim)
    d.cycle(2.0)
    d.cycle(2.0)
    assert sim.current_a == pytest.approx(2.0, abs=0.01)
    if how == 'heartbeat':
        d.stop_heartbeat()
    assert wait_until(lambda: code in sim.emcys)
    assert sim.current_a == pytest.approx(0.0, abs=1e-6)
    assert sim.state == S.DISABLED
    assert wait_until(lambda: d.fault is not None and d.fault.kind == 'emcy')


def test_the_replay_knows_every_fault_the_simulated_drive_can_have():
    from ergoskel_drive.sim_drive import FAULTS
    from ergoskel_runtime.faults import DRIVE_FAULTS
    assert DRIVE_FAULTS == FAULTS
