import shutil
from pathlib import Path

import pytest

from ergoskel_runtime.replay import replay

REPO = Path(__file__).resolve().parents[3]
STOOP_BAG = REPO / 'bags' / 'stoop_10kg'


@pytest.fixture(scope='session')
def stoop_bag():
    return STOOP_BAG


@pytest.fixture(scope='session')
def stoop_replay(tmp_path_factory):
    """The bundled stoop bag replayed with default parameters: (out dir, summary)."""
    out = tmp_path_factory.mktemp('replay') / 'stoop'
    return out, replay(STOOP_BAG, out)


@pytest.fixture
def bag_copy(tmp_path, stoop_bag):
    dst = tmp_path / 'copy'
    shutil.copytree(stoop_bag, dst)
    return dst
