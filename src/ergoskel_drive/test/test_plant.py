"""The whole graph through the CiA 402 drive (ergoskel_drive.plant) against the graph through
the motor model, on the bundled stoop: equal within the drive's stated scaling tolerance,
and a drive fault mid-lift ends at zero current. No ROS."""

import math
from pathlib import Path

import pytest

from ergoskel_drive import cia402 as S
from ergoskel_drive.drive import DriveParams
from ergoskel_drive.plant import TOLERANCE, DrivePlant, replay_params
from ergoskel_motor_sim.dc_motor import MotorParams
from ergoskel_runtime.compare import compare
from ergoskel_runtime.replay import replay_signals

STOOP = Path(__file__).resolve().parents[3] / 'bags' / 'stoop_10kg'
CHANNEL = iter(f'ergoskel_plant_{k}' for k in range(100))


def drive_params(**overrides):
    """A bus of its own, with the replay's deadlines."""
    return replay_params(channel=next(CHANNEL), **overrides)


def drive_plant(motor):
    return DrivePlant(drive_params(), motor)


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp('plant')
    quick = dict(with_figures=False, with_view=False)
    motor = replay_signals(STOOP, out / 'motor', **quick)
    drive = replay_signals(STOOP, out / 'drive', plant=drive_plant, **quick)
    return out, motor, drive


def test_the_graph_through_the_drive_matches_the_motor_model_within_the_scaling(runs):
    out, _, (summary, _, _) = runs
    assert summary['drive_faults'] == []
    diffs = {d.topic: d for d in compare(out / 'drive' / 'bag', out / 'motor' / 'bag')}
    for d in diffs.values():
        assert d.missing == 0 and d.matched == d.samples == 7800, d.topic
        assert d.over(1e-9, TOLERANCE) == [], (d.topic, d.fields)
    # It went through the drive: its integer scaling shows, and is what the tolerance allows.
    assert diffs['/motor/electrical'].over(1e-9) == ['current_a', 'voltage_v',
                                                     'motor_speed_rad_s']
    step_a = 0.463 * 1e-3 / 0.1157  # one step of target torque 0x6071, A
    assert step_a / 2 < diffs['/motor/electrical'].fields['current_a'] < 2 * step_a
    assert diffs['/estimation/required_torque'].max_abs_diff == 0.0  # upstream of the motor


def test_a_drive_fault_mid_lift_zeroes_the_current_and_the_summary_says_why(tmp_path):
    at = 3000  # mid-lift: the motor is delivering torque here

    class FailingAt(DrivePlant):
        k = 0

        def step(self, current_cmd_a, hip_velocity_rad_s, hip_rad=0.0):
            self.k += 1
            if self.k == at:
                self.sim.inject('over_current')
            return super().step(current_cmd_a, hip_velocity_rad_s, hip_rad)

    summary, sig, _ = replay_signals(
        STOOP, tmp_path / 'out', with_figures=False, with_view=False,
        plant=lambda motor: FailingAt(drive_params(), motor))
    assert summary['drive_faults'][0].startswith('emcy: EMCY 0x2310')
    assert 'over-current' in summary['drive_faults'][0]
    current = sig['current_a']
    assert abs(current[at - 2]) > 1.0  # it was assisting
    # Once the EMCY is in (the sample it came, or the next), the drive delivers nothing.
    assert all(c == 0.0 for c in current[at + 1:]), 'current after the fault'
    # What is left at the hip is the unpowered motor's drag (rotor inertia and damping
    # through the gear): small beside the assist it gave.
    torque = sig['joint_torque_nm']
    assert max(abs(t) for t in torque[at + 1:]) < 0.1 * max(abs(t) for t in torque[:at])
    assert not math.isnan(current[at])
    # The supervisor trips on it too, with the reason, and holds its command at zero.
    from ergoskel_control.safety import Fault
    assert not sig['fault_bits'][at - 1] & Fault.DRIVE
    assert all(b & Fault.DRIVE for b in sig['fault_bits'][at + 2:])
    trip = [e for e in sig['safety_events'] if e.kind == 'trip'][0]
    assert trip.faults == Fault.DRIVE and 'the motor drive reported a fault' in trip.message
    assert sig['safe_current_a'][-1] == 0.0


class Recording(DrivePlant):
    """The plant, keeping the current of every sample it stepped."""

    def __init__(self, *args):
        super().__init__(*args)
        self.currents = []

    def step(self, current_cmd_a, hip_velocity_rad_s, hip_rad=0.0):
        out = super().step(current_cmd_a, hip_velocity_rad_s, hip_rad)
        self.currents.append(out.current_a)
        return out


def test_deactivate_ramps_the_current_to_zero_then_switches_the_drive_off():
    with Recording(drive_params(), MotorParams(stop_ramp_s=0.02)) as plant:
        plant.configure()
        plant.activate()
        for _ in range(10):
            plant.step(5.0, 0.0)
        assert plant.currents[-1] == pytest.approx(5.0, abs=0.01)
        plant.deactivate()
        ramp = plant.currents[10:]
        assert len(ramp) == 19  # 20 samples of 1 ms down to zero, the last one the disable
        assert all(b < a for a, b in zip([plant.currents[9]] + ramp, ramp))
        assert ramp[0] == pytest.approx(5.0 * 19 / 20, abs=0.01)
        assert plant.sim.current_a == 0.0 and plant.sim.state != S.ENABLED
        plant.step(5.0, 0.0)  # inactive: commands are answered with no current
        assert plant.sim.current_a == 0.0 and plant.fault is None
        plant.activate()  # and on again, at the next command
        for _ in range(10):
            plant.step(5.0, 0.0)
        assert plant.sim.current_a == pytest.approx(5.0, abs=0.01)



def test_the_documented_parameter_table_is_current():
    from ergoskel_runtime.config import node_markdown

    doc = (STOOP.parents[1] / 'docs' / 'drive.md').read_text()
    begin = doc.index('<!-- drive-params:begin')
    table = doc[doc.index('\n', begin) + 1:doc.index('<!-- drive-params:end -->')]
    assert table == node_markdown('drive', DriveParams) + '\n'
