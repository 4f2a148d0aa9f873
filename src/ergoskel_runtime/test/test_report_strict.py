"""strict_numbers: NaN and infinities become null with the reason beside them."""

import json
import math
import warnings

import numpy as np

from ergoskel_runtime.report import _rms, strict_numbers


def test_undefined_numbers_become_null_with_the_signal_that_made_them():
    nan = math.nan
    sig = {'stamp_ns': np.array([5, 1_000_005, 2_000_005, 3_000_005]),
           'body_torque_nm': np.array([1.0, nan, 3.0, nan]),
           'command_torque_nm': np.array([1.0, 2.0, 3.0, 4.0]),
           'joint_torque_nm': np.array([1.0, 2.0, np.inf, 4.0])}
    summary = {'samples': 4, 'peak_required_torque_nm': nan, 'tracking_rmse_nm': math.inf,
               'peak_command_torque_nm': 4.0, 'sample_rate_hz': nan}
    out = strict_numbers(summary, sig)
    assert list(out) == ['samples', 'peak_required_torque_nm', 'peak_required_torque_nm_why',
                         'tracking_rmse_nm', 'tracking_rmse_nm_why', 'peak_command_torque_nm',
                         'sample_rate_hz', 'sample_rate_hz_why']
    assert out['peak_required_torque_nm'] is None and out['tracking_rmse_nm'] is None
    assert out['peak_required_torque_nm_why'] == ('body_torque_nm is not finite at 2 of 4 '
                                                  'samples (first at t = 0.001 s)')
    assert out['tracking_rmse_nm_why'] == ('joint_torque_nm is not finite at 1 of 4 samples '
                                           '(first at t = 0.002 s)')
    assert out['sample_rate_hz_why'] == 'fewer than two samples: no sample period'
    assert out['samples'] == 4 and out['peak_command_torque_nm'] == 4.0
    json.dumps(out, allow_nan=False)  # strict JSON: raises on any NaN left


def test_a_number_that_overflows_says_so_without_a_warning():
    """A damaged bag without CRCs can give finite but huge commands: the RMSE overflows to
    inf quietly, and summary.json's reason names the size, not a missing reading."""
    sig = {'stamp_ns': np.array([5, 1_000_005, 2_000_005]),
           'command_torque_nm': np.array([1.0, 3e200, 2.0]),
           'joint_torque_nm': np.array([1.0, 2.0, 2.0]), 'real': np.ones(3, dtype=bool)}
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        rmse = _rms(sig['command_torque_nm'] - sig['joint_torque_nm'])
    assert rmse == math.inf
    out = strict_numbers({'tracking_rmse_nm': rmse}, sig)
    assert out['tracking_rmse_nm'] is None
    assert out['tracking_rmse_nm_why'] == ('it comes out inf: command_torque_nm and '
                                           'joint_torque_nm are finite but reach 3e+200, past '
                                           'what the number can hold')
    assert _rms(np.array([3.0, 4.0])) == math.sqrt(12.5) and math.isnan(_rms(np.zeros(0)))
