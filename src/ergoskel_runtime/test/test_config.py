from pathlib import Path

import pytest
import yaml

from ergoskel_common.params import infos
from ergoskel_runtime import topics as T
from ergoskel_runtime.config import default_yaml
from ergoskel_runtime.graph import NODE_PARAMS, GraphParams

CONFIG = Path(__file__).resolve().parents[2] / 'ergoskel_bringup' / 'config' / 'ergoskel.yaml'


def test_shipped_parameter_file_is_the_declared_defaults():
    assert CONFIG.read_text() == default_yaml(), 'regenerate with: ergoskel params > ' + str(CONFIG)
    assert GraphParams.from_yaml(CONFIG) == GraphParams()


def test_every_parameter_has_unit_and_doc():
    for klass in NODE_PARAMS.values():
        for i in infos(klass):
            assert i.unit and i.doc, i.name
            if isinstance(i.default, float):
                assert i.low is not None and i.high is not None, f'{i.name} has no range'
                assert i.low <= i.default <= i.high, i.name


def test_yaml_overrides_reach_the_stage(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('required_torque:\n  ros__parameters:\n    assist_percent: 5e1\n')
    p = GraphParams.from_yaml(f)
    assert p.required_torque.assist_percent == 50.0
    assert p.pid == GraphParams().pid


def test_bag_rate_sets_the_sample_period():
    p = GraphParams().with_sample_period(0.002)
    assert p.pid.sample_period_s == p.motor.sample_period_s == 0.002
    with pytest.raises(ValueError, match='antiwindup_tau_s'):
        GraphParams().with_sample_period(0.005)


def test_documented_parameter_tables_are_current():
    from ergoskel_runtime.config import default_markdown
    readme = (CONFIG.parents[3] / 'docs' / 'parameters.md').read_text()
    begin = readme.index('<!-- params:begin')
    table = readme[readme.index('\n', begin) + 1:readme.index('<!-- params:end -->')]
    assert table == default_markdown(), 'regenerate with: ergoskel params --markdown'


def test_launch_records_and_qos_cover_every_output_topic():
    import ast
    bringup = CONFIG.parents[1]
    tree = ast.parse((bringup / 'launch' / 'ergoskel.launch.py').read_text())
    outputs = next(ast.literal_eval(n.value) for n in ast.walk(tree) if isinstance(n, ast.Assign)
                   and getattr(n.targets[0], 'id', '') == 'OUTPUTS')
    names = {t.name for t in T.OUTPUT_TOPICS + T.VIEW_TOPICS}
    once = {T.TF_STATIC_TOPIC, T.ROBOT_DESCRIPTION_TOPIC}
    assert set(outputs) == names | once | {T.DIAGNOSTICS_TOPIC}
    qos = yaml.safe_load((bringup / 'config' / 'record_qos.yaml').read_text())
    assert set(qos) == names | once
    # The latched topics are recorded with their history, or a recorder started after
    # them would miss them.
    assert all(qos[t]['durability'] == 'transient_local' for t in once)
