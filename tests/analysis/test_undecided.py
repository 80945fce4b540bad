"""The classifier says `undecided`, with the reason, when the data cannot support a label; the
E(k) slopes on a prescribed two-power-law spectrum; degenerate inputs are one line, exit 2."""
import numpy as np
import pytest
from scipy.special import j0

from analysis.io import TrajectoryError, write_rod_trajectory
from analysis.spectrum import PowerSpectrum
from analysis.states import DISORDERED, JAMMED_CLUSTER, TURBULENT, UNDECIDED
from analysis.summary import RunAnalysis
from analysis.synthetic import GEOMETRY, synthetic_trajectory


def test_big_cluster_is_decided_only_against_a_dilute_reference():
    """The mobility of a big cluster has no absolute scale: without the free rods of the same α
    the run is undecided; with them, a slow cluster whose rods reorient like free rods is not
    jammed (dense disorder), one whose orientations persist is."""
    from analysis.synthetic import reference
    dense = synthetic_trajectory("dense disordered")
    alone = RunAnalysis().compute(dense)
    assert alone.state == UNDECIDED and "reference" in alone.decision.undecided_reason
    ref = reference()
    assert RunAnalysis(reference=ref).compute(dense).state == DISORDERED
    assert RunAnalysis(reference=ref).compute(synthetic_trajectory("jammed cluster")).state == JAMMED_CLUSTER


def test_few_rods_are_undecided_and_one_rod_is_an_error(tmp_path, capsys):
    from analysis.__main__ import main
    rng = np.random.default_rng(1)
    T = 12
    for n in (1, 2, 3):
        pos = np.zeros((T, n, 3))
        pos[..., :2] = rng.uniform(0, 100, (T, n, 2))
        e = np.zeros((T, n, 3))
        e[..., 0] = 1.0
        path = tmp_path / f"rods{n}.h5"
        write_rod_trajectory(path, [100.0, 100.0, 18.0], pos, e, 0.05 * e,
                             parameters={"radius": 3.0, "spacing": 0.5, "n_spheres": 10, "B1": 0.1,
                                         "phi": n * GEOMETRY.area / 1e4, "dz": 18.0})
        if n == 1:
            with pytest.raises(TrajectoryError, match="at least 2"):
                RunAnalysis().compute(path)
            assert main(["summarise", str(path), "--out", str(tmp_path / "t")]) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and "rods1.h5" in err[0]
        else:
            run = RunAnalysis().compute(path)
            assert run.state == UNDECIDED and f"only {n} rods" in run.decision.undecided_reason


def test_sign_changing_cv_in_a_small_box_is_undecided():
    """The turbulent construction in a box of 6 rod lengths: E(k) cannot resolve 0.2 k_c."""
    tr = synthetic_trajectory("turbulent", box=64.0, phi=0.4)
    run = RunAnalysis().compute(tr)
    if run.features.cv_zero_crossings >= 1:
        assert run.state == UNDECIDED and "L/l_S" in run.decision.undecided_reason
    else:
        assert run.state != TURBULENT


def test_turbulent_confidence_is_not_biased_against_long_blocks():
    run = RunAnalysis().compute(synthetic_trajectory("turbulent"))      # no big cluster: no reference needed
    assert run.state == TURBULENT
    assert run.confidence >= 0.6          # the 5-block agreement rated it 0.1-0.4
    assert run.confidence > run.block_agreement


def _inverse_hankel_cv(e_of_k, k_max, r, shift):
    """C_v(r) whose shifted correlation C(R) = C_v(R + shift) has the spectrum E(k):
    C(R) = ∫ E(k) J0(kR) dk (the inverse of eq. (4), thesis L9828)."""
    k = np.geomspace(1e-5, k_max, 60000)
    R = np.maximum(r - shift, 0.0)
    ek = e_of_k(k)
    return np.array([np.trapezoid(ek * j0(k * x), k) for x in R])


@pytest.mark.parametrize("low, high", [(1.9, -1.2), (1.0, -1.3)])
def test_power_law_slopes_of_a_prescribed_two_power_law_spectrum(low, high):
    """Known answer: E(k) = (k/k_p)^low below k_p = 0.2 k_c and (k/k_p)^high above, cut at
    k_c; C_v from the inverse transform on the bins of a box L = 300 (r <= L/2). The estimator
    returns both exponents within 0.1, and the maximum at 0.2 k_c."""
    l_s = GEOMETRY.length
    kc = 2 * np.pi / l_s
    kp = 0.2 * kc

    def spectrum(k):
        x = k / kp
        return np.where(k <= kc, np.where(x < 1, x ** low, x ** high), 0.0)
    r = np.arange(0.5, 150.0, 1.0)
    ps = PowerSpectrum(l_s).compute(r, _inverse_hankel_cv(spectrum, kc, r, 0.5 * l_s))
    assert ps.k_peak / ps.k_c == pytest.approx(0.2, abs=0.02)
    assert ps.low_k_fit.exponent == pytest.approx(low, abs=0.1)
    assert ps.high_k_fit.exponent == pytest.approx(high, abs=0.1)
