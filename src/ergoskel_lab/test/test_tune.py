"""The linearised torque loop, its margins, and ``ergoskel tune`` on a short trial."""

import dataclasses
import json
import math

import control
import numpy as np
import pytest

from ergoskel_cli.cli import main
from ergoskel_control.pid import Pid, PidParams
from ergoskel_lab.loop import controller, margins, plant
from ergoskel_motor_sim.dc_motor import DcMotor, MotorParams
from ergoskel_runtime.graph import GraphParams, run
from ergoskel_runtime.replay import at_bag_rate
from ergoskel_runtime.report import summarize
from ergoskel_runtime.sweep import trial_inputs
from ergoskel_trials.synth import LiftSpec, write_trial

N_KT = 60.0 * 0.1157   # gear ratio x torque constant, N.m/A at the joint


def test_the_linear_loop_is_the_simulated_loop():
    # A 2 N.m setpoint step, hip still: Pid and DcMotor stepped in the graph's order against
    # the closed loop built from loop.controller and loop.plant (derivative on the
    # measurement, so the setpoint path has only the PI part).
    p = dataclasses.replace(PidParams(), kp=0.12, ki=90.0, kd=0.0001)
    m = MotorParams()
    pid, motor = Pid(p), DcMotor(m)
    tau, applied, sim = 0.0, None, []
    for _ in range(60):
        applied = pid.step(2.0, tau, applied)
        tau = motor.step(applied, 0.0).joint_torque_nm
        sim.append(tau)
    P = control.ss2tf(plant(m))
    pi = controller(dataclasses.replace(p, kd=0.0))
    closed = P * pi / (1 + P * controller(p))
    _, y = control.forced_response(closed, T=np.arange(61) * p.sample_period_s,
                                   U=np.full(61, 2.0))
    # The torque measured at the end of tick k is what the PID sees as y[k+1].
    np.testing.assert_allclose(sim, y[1:], rtol=0, atol=1e-9)
    assert abs(sim[-1] - 2.0) < 1e-3   # the integrator removes the step's error


def test_plant_is_one_sample_of_delay_at_the_joint():
    P = control.ss2tf(plant(MotorParams()))
    assert complex(P(1.0)) == pytest.approx(N_KT, rel=1e-9)         # DC gain N Kt
    assert complex(P(-1.0)) == pytest.approx(-N_KT, rel=1e-9)       # N Kt / z at z = -1
    assert complex(P(1j)) == pytest.approx(N_KT / 1j, rel=1e-9)


def _phase_margin_by_grid(kp, ki, dt):
    # Independent of python-control: L(e^jwT) on a dense grid, phase where |L| crosses 1.
    w = np.linspace(1.0, math.pi / dt, 2_000_000)
    z = np.exp(1j * w * dt)
    L = (kp + ki * dt / (z - 1)) * N_KT / z
    k = int(np.argmin(np.abs(np.abs(L) - 1.0)))
    return 180.0 + math.degrees(np.angle(L[k]))


def test_margins_of_the_defaults_hand_worked():
    m = margins(PidParams(), MotorParams())
    # The phase crosses -180 deg at the Nyquist frequency, where z = -1:
    # L(-1) = -N Kt (Kp - Ki T / 2) = -6.942 x 0.06.
    assert m.gain_margin_db == pytest.approx(-20 * math.log10(N_KT * (0.1 - 80 * 0.0005)),
                                             abs=1e-9)
    assert m.gain_margin_db == pytest.approx(7.607, abs=1e-3)
    assert m.phase_margin_deg == pytest.approx(_phase_margin_by_grid(0.1, 80.0, 0.001), abs=0.05)
    assert m.stable and m.meets(45.0, 6.0)


def test_a_loop_that_fails_its_margins_is_seen_to():
    # Kp 0.2, Ki 80: |L(-1)| = 6.942 x 0.16 = 1.11 > 1, so the loop is unstable.
    m = margins(dataclasses.replace(PidParams(), kp=0.2, ki=80.0), MotorParams())
    assert m.gain_margin_db == pytest.approx(-20 * math.log10(N_KT * 0.16), abs=1e-9)
    assert not m.stable and not m.meets(45.0, 6.0)


@pytest.fixture(scope='module')
def short_trial(tmp_path_factory):
    bag = tmp_path_factory.mktemp('tune') / 'short_stoop'
    write_trial(bag, LiftSpec(lift_duration_s=1.0, seed=4))
    return bag


def test_tune_cli_finds_gains_no_worse_anywhere_and_writes_a_file_the_nodes_load(
        short_trial, tmp_path, capsys):
    out = tmp_path / 'tuned'
    assert main(['tune', str(short_trial), '--out', str(out), '--assist', '50', '100',
                 '--grid', '3', '--max-evals', '6', '--jobs', '2']) == 0
    printed = capsys.readouterr().out
    doc = json.loads((out / 'tune.json').read_text())
    before, tuned = doc['before'], doc['tuned']
    assert before['gains'] == {'kp': 0.1, 'ki': 80.0}
    # 1 + 9 + 6 gain sets at most (repeats are not rerun), 2 runs each when the margins hold.
    assert doc['runs'] <= 2 * 16 and doc['runs'] % 2 == 0
    for a in ('50', '100'):
        assert tuned['worst_rmse_by_assist_nm'][a] <= before['worst_rmse_by_assist_nm'][a]
    assert tuned['worst_rmse_nm'] < before['worst_rmse_nm']    # the search did find better

    # The written file, loaded as the nodes load it, reruns to the reported numbers.
    p = GraphParams.from_yaml(out / 'tuned.yaml')
    assert {'kp': p.pid.kp, 'ki': p.pid.ki} == tuned['gains']
    assert p.required_torque == GraphParams().required_torque     # nothing else changed
    inputs, dt = trial_inputs(short_trial)
    for a in (50.0, 100.0):
        q = at_bag_rate(p, short_trial, dt).updated('required_torque', {'assist_percent': a})
        s = summarize(run(inputs, q), q)
        assert s['tracking_rmse_nm'] == tuned['worst_rmse_by_assist_nm'][f'{a:g}']
        assert s['safety']['trips'] == 0
    # Margins, hand-worked for a PI at 1 kHz (phase crossover at Nyquist when Kp > Ki T / 2).
    c_nyq = p.pid.kp - p.pid.ki * 0.0005
    assert c_nyq > 0 and -20 * math.log10(N_KT * c_nyq) >= 6.0
    assert _phase_margin_by_grid(p.pid.kp, p.pid.ki, 0.001) >= 45.0 - 0.05

    md = (out / 'tune.md').read_text()
    wb, wt = before['worst_rmse_by_assist_nm'], tuned['worst_rmse_by_assist_nm']
    assert f'| 100 | {wb["100"]:.4f} | {wt["100"]:.4f} |' in md
    assert all((out / f).is_file() for f in ('rmse_by_assist.png', 'search.png',
                                              'error_worst_case.png'))
    assert f'{wt["100"]:.4f} N.m' in printed


def test_tune_refuses_an_existing_output_and_a_bad_job_count(short_trial, tmp_path, capsys):
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('keep')
    assert main(['tune', str(short_trial), '--out', str(tmp_path / 'full'), '--grid', '2',
                 '--max-evals', '0']) == 2
    assert 'full: exists; report folder must be a new path' in capsys.readouterr().err
    assert (tmp_path / 'full' / 'x').read_text() == 'keep'
    with pytest.raises(SystemExit) as done:
        main(['tune', str(short_trial), '--out', str(tmp_path / 'o'), '--jobs', '0'])
    assert done.value.code == 2
    assert "argument --jobs: must be in [1, 32], not '0'" in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()


def test_tune_writes_nothing_when_no_gains_are_safe(tmp_path, capsys):
    # A 0.5 s lift is faster than the drive follows at 48 V: the default gains trip, and
    # the two-point grid's corners fail their margins or trip too.
    bag = tmp_path / 'too_fast'
    write_trial(bag, LiftSpec(lift_duration_s=0.5, seed=4))
    assert main(['tune', str(bag), '--out', str(tmp_path / 'o'), '--assist', '100',
                 '--grid', '2', '--max-evals', '0', '--jobs', '1']) == 2
    assert 'no gain set tried met the margins' in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()
