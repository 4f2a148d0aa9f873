from pathlib import Path

import pytest


@pytest.fixture(scope='session')
def stoop_bag():
    """The bundled stoop lift (bags/stoop_10kg)."""
    return Path(__file__).resolve().parents[3] / 'bags' / 'stoop_10kg'
