import dataclasses

from ergoskel_common.params import build
from ergoskel_estimation.required_torque import TorqueParams
from ergoskel_cli.cli import main
from ergoskel_runtime.compare import compare
from ergoskel_runtime.graph import GraphParams
from ergoskel_runtime.replay import replay


def test_a_replay_agrees_with_itself_and_not_with_another_assist(stoop_replay, stoop_bag,
                                                                 tmp_path):
    out, _ = stoop_replay
    same = compare(out / 'bag', out / 'bag')
    assert all(d.missing == 0 and d.max_abs_diff == 0.0 and d.matched == d.samples
               for d in same)
    half = dataclasses.replace(GraphParams(), required_torque=build(
        TorqueParams, {'assist_percent': 50.0}))
    replay(stoop_bag, tmp_path / 'half', half)
    diffs = {d.topic: d for d in compare(tmp_path / 'half' / 'bag', out / 'bag')}
    assert diffs['/insole/right/cop'].max_abs_diff == 0.0       # upstream of the assist
    assert diffs['/control/torque_command'].max_abs_diff > 20.0  # half of a ~65 N.m command
    assert main(['compare', str(tmp_path / 'half' / 'bag'), str(out / 'bag')]) == 1
    assert main(['compare', str(out / 'bag'), str(out / 'bag')]) == 0
