"""Shared fixtures of the analysis tests. The package is imported from
analysis/ whether or not PYTHONPATH names it."""

import shutil
import sys
from pathlib import Path

import pytest

ANALYSIS = Path(__file__).resolve().parents[1]
if str(ANALYSIS) not in sys.path:
    sys.path.insert(0, str(ANALYSIS))

FIXTURES = Path(__file__).resolve().parent / "fixtures"


@pytest.fixture
def run_dir(tmp_path):
    """A copy of fixtures/run (checks, cycle/sampled/functional replays, info,
    regs, index) that a test may write charts and a report into."""
    dst = tmp_path / "run"
    shutil.copytree(FIXTURES / "run", dst)
    return dst


@pytest.fixture
def dataset(run_dir):
    from trailsim_analysis import stats
    return stats.load_dataset(run_dir)
