import numpy as np
import pytest
from scipy.special import eval_legendre

from analysis.multipoles import BulkMultipoles, SlitMultipoles


def test_bulk_legendre_projection_recovers_force_and_source_multipoles():
    # u_r = Σ (A_n r^-n + B_n r^-n-2) P_n(cos θ), eq. (7) of paper II
    A = {1: 0.0, 2: -0.8, 3: 0.3}
    B = {1: 2.0, 2: 0.5, 3: -1.5}
    r = np.linspace(8, 60, 40)
    theta = np.linspace(0, np.pi, 181)
    u = sum((A[n] * r[:, None] ** -n + B[n] * r[:, None] ** (-n - 2)) * eval_legendre(n, np.cos(theta))[None, :]
            for n in A)
    m = BulkMultipoles(n_max=4).compute(r, theta, u)
    for n in A:
        np.testing.assert_allclose(m.modes[n], A[n] * r ** -n + B[n] * r ** (-n - 2), atol=2e-7)
        fit = m.fit(n)
        assert fit.coefficients[0] == pytest.approx(A[n], abs=1e-5)
        assert fit.coefficients[1] == pytest.approx(B[n], rel=1e-3)
    np.testing.assert_allclose(m.modes[4], 0.0, atol=1e-7)
    # force dipole alone decays as r^-2
    assert m.power_law(2, r_min=40).exponent == pytest.approx(-2.0, abs=0.02)


def test_slit_cosine_projection():
    # ũ_ρ = Σ (𝒜_n + ℬ_n) ρ^-(n+1) cos(nφ), eq. (8) of paper II
    c = {1: 3.0, 2: -2.0, 3: 0.7}
    rho = np.linspace(10, 80, 30)
    phi = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    u = sum(c[n] * rho[:, None] ** -(n + 1) * np.cos(n * phi)[None, :] for n in c)
    m = SlitMultipoles(n_max=4).compute(rho, phi, u)
    for n in c:
        np.testing.assert_allclose(m.modes[n], c[n] * rho ** -(n + 1), rtol=1e-10)
        assert m.fit(n).coefficients[0] == pytest.approx(c[n], rel=1e-10)
        assert m.power_law(n).exponent == pytest.approx(-(n + 1), abs=1e-9)
    np.testing.assert_allclose(m.modes[0], 0.0, atol=1e-14)


def test_bad_flow_grids():
    with pytest.raises(ValueError, match="shape"):
        BulkMultipoles().compute(np.arange(3) + 1.0, np.linspace(0, np.pi, 5), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="one period"):
        SlitMultipoles().compute(np.arange(3) + 1.0, np.linspace(0, np.pi, 20), np.zeros((3, 20)))


def test_periodic_dipole_reference_flow():
    """analysis.periodic_stokes: spectral Stokes flow of a force dipole and potential flow of a
    source dipole in a periodic cube (L = 64). Where the images are still weak (r = 5-10) the
    source dipole decays as r^-3 and the force dipole has its unbounded amplitude F a/(4 pi eta r^2)
    (to 12 %: the Gaussian poles' near field and the first images); farther out the images cut the force dipole's mode well
    below r^-2, which is why fits in small boxes come out steeper."""
    import numpy as np
    from analysis.multipoles import BulkMultipoles
    from analysis.periodic_stokes import PeriodicDipoleFlow
    src = PeriodicDipoleFlow("source_dipole", 64).compute()
    p, pe = src.exponent(5, 10, bins_r=48)
    assert abs(p + 3.0) < 0.05
    fd = PeriodicDipoleFlow("force_dipole", 64).compute()
    r, a, u = fd.radial_field(32, 48, 36)
    m2 = BulkMultipoles(n_max=3).compute(r, a, np.nan_to_num(u)).modes[2] * r ** 2 / fd.unit_amplitude()
    near = (r > 6) & (r < 10)
    assert np.all(np.abs(m2[near] - 1) < 0.12)
    far = (r > 20) & (r < 28)
    assert np.all(m2[far] < 0.85)
    # the divergence-free field has no radial mode 0 (no net source)
    m0 = BulkMultipoles(n_max=3).compute(r, a, np.nan_to_num(u)).modes[0]
    assert np.abs(m0[near]).max() < 0.02 * np.abs(m2[near] * fd.unit_amplitude() / r[near] ** 2).max()


def test_periodic_hele_shaw_dipole_reference_flow():
    """Height-averaged Hele-Shaw flow (Darcy, periodic square L = 128): a source dipole decays as
    rho^-2 (mode 1) and a force dipole as rho^-3 (mode 2) where the images are weak (rho = 5-10),
    the exponents of paper 1 eq. (9); farther out the images flatten the source dipole."""
    from analysis.periodic_stokes import PeriodicDipoleFlow
    src = PeriodicDipoleFlow("source_dipole", 128, geometry="slit").compute()
    assert abs(src.exponent(5, 10, bins_r=48)[0] + 2.0) < 0.05
    assert src.exponent(20, 57, bins_r=48)[0] > -1.9
    fd = PeriodicDipoleFlow("force_dipole", 128, geometry="slit").compute()
    assert abs(fd.exponent(5, 10, bins_r=48)[0] + 3.0) < 0.08
