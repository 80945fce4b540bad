import numpy as np
import pytest

from analysis.order import OrderParameters
from rod_configurations import axes


def test_polar_and_nematic_order():
    aligned = OrderParameters().compute(axes(np.full(50, 0.7)))
    assert aligned.polar == pytest.approx(1.0) and aligned.nematic == pytest.approx(1.0)
    assert aligned.polar_direction == pytest.approx(0.7)
    head_tail = OrderParameters().compute(axes(np.r_[np.zeros(25), np.full(25, np.pi)]))
    assert head_tail.polar == pytest.approx(0.0, abs=1e-12)
    assert head_tail.nematic == pytest.approx(1.0)
    assert head_tail.director == pytest.approx(0.0, abs=1e-12)
    isotropic = OrderParameters().compute(axes(np.linspace(0, 2 * np.pi, 120, endpoint=False)))
    assert isotropic.polar == pytest.approx(0.0, abs=1e-12)
    assert isotropic.nematic == pytest.approx(0.0, abs=1e-12)


def test_out_of_plane_axis_is_refused():
    with pytest.raises(ValueError, match="midplane"):
        OrderParameters().compute(np.array([[0.0, 0.0, 1.0]]))
