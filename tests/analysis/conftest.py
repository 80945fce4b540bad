import pytest

from rod_configurations import PAPER_ROD


@pytest.fixture
def geometry():
    """α = 3.25 rods of the papers: N_sq = 10, R = 3, d = R/2."""
    return PAPER_ROD
