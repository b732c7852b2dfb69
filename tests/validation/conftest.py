import pytest


@pytest.fixture(scope="module", autouse=True)
def _shared_single_runs(suite_stored_runs):
    """Every validation module reads the suite's stored single runs (tests/conftest.py)."""
    yield suite_stored_runs
