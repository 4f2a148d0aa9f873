import shutil
from pathlib import Path

import pytest

from ergoskel_estimation.required_torque import SEED_MODEL
from ergoskel_runtime.graph import GraphParams
from ergoskel_runtime.replay import replay

REPO = Path(__file__).resolve().parents[3]
STOOP_BAG = REPO / 'bags' / 'stoop_10kg'


@pytest.fixture(scope='session')
def stoop_bag():
    return STOOP_BAG


@pytest.fixture(scope='session')
def stoop_replay(tmp_path_factory):
    """The bundled stoop bag replayed with the seed's tau_1 (static, fixed load), otherwise
    default parameters: (out dir, summary). The loop's figures are the seed's."""
    out = tmp_path_factory.mktemp('replay') / 'stoop'
    return out, replay(STOOP_BAG, out, GraphParams().updated('required_torque', SEED_MODEL))


@pytest.fixture
def bag_copy(tmp_path, stoop_bag):
    dst = tmp_path / 'copy'
    shutil.copytree(stoop_bag, dst)
    return dst
