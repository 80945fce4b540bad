"""Tests of engine.theory: closed forms vs quadrature, paper values, limits."""

import math

import numpy as np
import pytest
from scipy import special

from engine import theory as T

# parameters of the papers (paper I, thesis L6960-L6971; paper II L8064)
N0, DT, C = 20, 0.005, 0.01


# ---------------------------------------------------------------- traditional rules

def test_srd_hand_value():
    # n = 10, dt = 0.1, α = 130°, by hand from eq. (3.9):
    # cos130° = −0.6427876, cos260° = −0.1736482 → 4 − 2cos α − 2cos 2α = 5.6328716
    # n − 1 + e^−10 = 9.0000454
    # η_kin = 10·0.1·(50/(9.0000454·5.6328716) − 0.5) = 0.486269
    # η_coll = 9.0000454·1.6427876/1.8 = 8.213979
    eta = T.srd_viscosity(10, 0.1, 130.0)
    assert eta["kinetic"] == pytest.approx(0.486269, abs=2e-6)
    assert eta["collisional"] == pytest.approx(8.213979, abs=2e-6)
    assert eta["total"] == pytest.approx(8.700249, abs=4e-6)


def test_at_hand_value():
    # η_kin = 1·(10/9.0000454 − 0.5) = 0.611106, η_coll = 9.0000454/1.2 = 7.500038
    eta = T.at_viscosity(10, 0.1)
    assert eta["kinetic"] == pytest.approx(0.611106, abs=2e-6)
    assert eta["collisional"] == pytest.approx(7.500038, abs=2e-6)


def test_at_a_large_n_form_exceeds_measured():
    # η_kin = 0.2·(10/8.75 − 0.5) = 9/70, η_coll = 8.6/0.48 = 17.91667
    eta = T.at_a_viscosity(10, 0.02)
    assert eta["kinetic"] == pytest.approx(9.0 / 70.0, rel=1e-12)
    assert eta["collisional"] == pytest.approx(8.6 / 0.48, rel=1e-12)
    assert eta["total"] > 16.05  # measured value quoted by the papers, thesis L4462
    assert eta["total"] == pytest.approx(18.0452, abs=1e-4)


def test_kT_scaling_of_traditional_rules():
    for f in (lambda kT: T.srd_viscosity(10, 0.1, 130, kT=kT), lambda kT: T.at_viscosity(10, 0.1, kT=kT),
              lambda kT: T.at_a_viscosity(10, 0.02, kT=kT)):
        a, b = f(1.0), f(2.0)
        assert b["kinetic"] == pytest.approx(2 * a["kinetic"])
        assert b["collisional"] == pytest.approx(a["collisional"])


# ---------------------------------------------------------------- geometry

def test_alpha_p_from_geometry():
    # eq. (15): α_P = <(ŷ·n̂) ∫dy0 ∫dV sign(x·n̂) Θ(y − y0)>_n̂, with ∫dy0 Θ(y−y0) = y + 1/2,
    # midpoint grid over the unit cell, averaged over the 13 collision vectors.
    k = 64
    g = (np.arange(k) + 0.5) / k - 0.5
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    dirs = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1),
            (0, 1, 1), (0, 1, -1), (1, 1, 1), (1, 1, -1), (1, -1, 1), (1, -1, -1)]
    tot = 0.0
    ya = {}
    for d in dirs:
        nv = np.array(d, float) / np.linalg.norm(d)
        proj = nv[0] * x + nv[1] * y + nv[2] * z
        tot += nv[1] * np.mean(np.sign(proj) * (y + 0.5))
        # |y_A| = <y>_A = <y sign(x·n̂)> (points on the plane count half to each side)
        ya[d] = abs(np.mean(y * np.sign(proj)))
    assert tot / 13 == pytest.approx(T.ALPHA_P, abs=2e-4)
    assert T.ALPHA_P == pytest.approx(0.0796, abs=1e-4)
    # Table I of paper I: |y_A| = 1/4, 1/6, 13/96
    assert ya[(0, 1, 0)] == pytest.approx(1 / 4, abs=1e-3)
    assert ya[(1, 1, 0)] == pytest.approx(1 / 6, abs=1e-3)
    assert ya[(1, 1, 1)] == pytest.approx(13 / 96, abs=1e-3)
    # 78 <(x̂·n̂)² α_η y_A> from Table I (α_η = 2|y_A|) = 361/576 of eq. (32)
    s = 4 * (0.5 * (1 / 3) * (1 / 6)) / 2 + 4 * ((1 / 3) * (13 / 48) * (13 / 96))
    assert 78 * s / 13 == pytest.approx(T.ALPHA_ETA_YA, rel=1e-12)


# ---------------------------------------------------------------- Γ, Ξ, Ω

@pytest.mark.parametrize("probability", T.PROBABILITIES)
@pytest.mark.parametrize("n", [3.0, 7.0, 20.0, 35.0])
@pytest.mark.parametrize("c", [0.01, 0.05])
def test_closed_form_equals_quadrature(probability, n, c):
    closed = T.collision_coefficients(n, c, probability=probability)
    quad = T.collision_coefficients(n, c, probability=probability, method="quad")
    for key in ("Gamma", "Xi", "Omega"):
        assert closed[key] == pytest.approx(quad[key], rel=1e-8, abs=1e-12), key


@pytest.mark.parametrize("probability", T.PROBABILITIES)
def test_omega_is_mu_derivative(probability):
    n, kT, m = 20.0, 1.3, 0.7
    sigma = math.sqrt(4 * kT / (m * n))
    h = 1e-3 * sigma
    up = T.conditional_averages(n, C, h, kT, m, probability)[1]
    dn = T.conditional_averages(n, C, -h, kT, m, probability)[1]
    co = T.collision_coefficients(n, C, kT=kT, m=m, probability=probability)
    assert (up - dn) / (2 * h) == pytest.approx(co["Omega"], rel=1e-6)
    chi, chi_du = T.conditional_averages(n, C, 0.0, kT, m, probability)
    assert chi == pytest.approx(co["Gamma"], rel=1e-9)
    assert chi_du == pytest.approx(co["Xi"], rel=1e-9)


def test_bounded_explicit_formulas():
    # Γ = ½[1 − exp(x²) erfc(x)], x = c n^{3/2} √(kT/(8m)) (eq. (C5)/(C6) with the ½)
    for n, kT, m in [(20, 1, 1), (10, 2.0, 0.5), (35, 0.5, 3.0)]:
        x = C * n ** 1.5 * math.sqrt(kT / (8 * m))
        g = math.exp(x * x) * math.erfc(x)
        co = T.collision_coefficients(n, C, kT=kT, m=m, probability="bounded", method="quad")
        assert co["Gamma"] == pytest.approx(0.5 * (1 - g), rel=1e-9)
        # eq. (C7): Ω = ½{1 + c√(kT n³/(2π m)) − (1 + c² kT n³/(4m)) exp(x²) erfc(x)}
        om = 0.5 * (1 + C * math.sqrt(kT * n ** 3 / (2 * math.pi * m))
                    - (1 + C ** 2 * kT * n ** 3 / (4 * m)) * g)
        assert co["Omega"] == pytest.approx(om, rel=1e-9)


def test_unbounded_explicit_formulas():
    # eq. (27): Γ = c √(kT n³/(8π m)); eq. (28): Ξ = c n kT/(2m), Ω = c √(kT n³/(2π m))
    n, kT, m = 20, 1.5, 0.8
    co = T.collision_coefficients(n, C, kT=kT, m=m, probability="unbounded")
    assert co["Gamma"] == pytest.approx(C * math.sqrt(kT * n ** 3 / (8 * math.pi * m)))
    assert co["Xi"] == pytest.approx(C * n * kT / (2 * m))
    assert co["Omega"] == pytest.approx(C * math.sqrt(kT * n ** 3 / (2 * math.pi * m)))
    # paper I L6659: Ω ≈ 5/14 and Γ = Ω/2 at c = 0.01, n = 20 (kT = m = 1)
    co = T.collision_coefficients(20, C, probability="unbounded")
    assert co["Omega"] == pytest.approx(5 / 14, abs=2e-3)


def test_paper_values_bounded():
    co = T.collision_coefficients(N0, C, probability="bounded")
    assert co["Gamma"] == pytest.approx(9 / 65, abs=2e-3)   # L6665, "<χ> ≈ 0.14" L6963
    assert co["Omega"] == pytest.approx(0.25, abs=0.01)     # L6665
    assert T.extended_collision_rate(N0, C) == co["Gamma"]
    eta = T.extended_viscosity(N0, DT, C)
    assert eta["total"] == pytest.approx(16.0, abs=0.5)    # L6971
    assert eta["total"] == pytest.approx(eta["kinetic"] + eta["collisional"])


def test_extended_viscosity_formula():
    n, dt, kT = 15.0, 0.01, 1.7
    co = T.collision_coefficients(n, C, kT=kT)
    g, o = co["Gamma"], co["Omega"]
    eta = T.extended_viscosity(n, dt, C, kT=kT)
    assert eta["collisional"] == pytest.approx(
        (13 / 6 * (g / 2 * (n - 1) + o) + o / 2 * (n - 1)) / (78 * dt))
    assert eta["kinetic"] == pytest.approx(n * kT * dt * (18 * n * n / ((14 - 13 * n + 8 * n * n) * g) - 0.5))


# ---------------------------------------------------------------- pressure, compressibility

@pytest.mark.parametrize("probability", T.PROBABILITIES)
def test_pressure_closed_equals_quadrature(probability):
    for n in (7.0, 20.0, 35.0):
        a = T.extended_pressure(n, DT, C, probability=probability)
        b = T.extended_pressure(n, DT, C, probability=probability, method="quad")
        assert a["collisional"] == pytest.approx(b["collisional"], rel=1e-8)
        assert a["ideal"] == n
        assert a["total"] == pytest.approx(a["ideal"] + a["collisional"])


def test_pressure_eq21_and_eq19():
    n, dt, kT, m = 20.0, 0.005, 1.2, 0.9
    x = C * n ** 1.5 * math.sqrt(kT / (8 * m))
    p21 = C * T.ALPHA_P * kT * n ** 2 / (2 * dt) * math.exp(x * x) * math.erfc(x)  # eq. (21)
    assert T.extended_pressure(n, dt, C, "bounded", kT, m, method="quad")["collisional"] == pytest.approx(p21, rel=1e-9)
    p19 = n * kT * (1 + C * T.ALPHA_P * n / (2 * dt))  # eq. (19)
    assert T.extended_pressure(n, dt, C, "unbounded", kT, m)["total"] == pytest.approx(p19, rel=1e-12)
    # eq. (20)
    assert T.extended_compressibility_ratio(n, dt, C, "unbounded", kT, m) == pytest.approx(
        1 / (1 + C * T.ALPHA_P * n / dt), rel=1e-7)
    # ordering of the three rules
    p = [T.extended_pressure(n, dt, C, pr)["collisional"] for pr in ("bounded", "linear", "unbounded")]
    assert p[0] < p[1] < p[2]


def test_compressibility_bounded_analytic_derivative():
    # f = K g(x), K = c α_P n/(2dt), x ∝ n^{3/2}, g = e^{x²}erfc(x), g' = 2xg − 2/√π:
    # 1 + f + n f' = 1 + 2f + K (3x/2) g'(x)
    for n in (7.0, 20.0, 35.0):
        x = C * n ** 1.5 / math.sqrt(8)
        g = special.erfcx(x)
        k = C * T.ALPHA_P * n / (2 * DT)
        ref = 1 / (1 + 2 * k * g + k * 1.5 * x * (2 * x * g - 2 / math.sqrt(math.pi)))
        assert T.extended_compressibility_ratio(n, DT, C, "bounded") == pytest.approx(ref, rel=1e-7)


def test_paper_compressibility_ratios():
    # paper I L7027-L7029: β ≈ 0.4 β_id (eq. 5) and ≈ 0.3 β_id (eq. 6) at n0 = 20, dt = 0.005
    b5 = T.extended_compressibility_ratio(N0, DT, C, "bounded")
    b6 = T.extended_compressibility_ratio(N0, DT, C, "linear")
    assert b5 == pytest.approx(0.4, abs=0.05)
    assert b6 == pytest.approx(0.3, abs=0.05)
    assert b6 < b5


# ---------------------------------------------------------------- limits, vectorisation

@pytest.mark.parametrize("probability", T.PROBABILITIES)
def test_c_to_zero_limit(probability):
    n = 20.0
    p = T.extended_pressure(n, DT, 1e-9, probability=probability)
    assert p["total"] == pytest.approx(n, rel=1e-6)
    assert T.extended_collision_rate(n, 1e-9, probability=probability) < 1e-7
    assert T.extended_compressibility_ratio(n, DT, 1e-9, probability) == pytest.approx(1.0, rel=1e-5)


@pytest.mark.parametrize("probability", ("bounded", "linear"))
def test_large_c_limit(probability):
    # collisions whenever Δu > 0: Γ → 1/2, Ξ → <Θ(Δu)Δu> = σ/√(2π), Ω → 1/2
    n = 20.0
    co = T.collision_coefficients(n, 1e4, probability=probability)
    sigma = math.sqrt(4 / n)
    assert co["Gamma"] == pytest.approx(0.5, rel=1e-3)
    assert co["Xi"] == pytest.approx(sigma / math.sqrt(2 * math.pi), rel=1e-3)
    assert co["Omega"] == pytest.approx(0.5, rel=1e-3)


def test_vectorised_n():
    ns = np.array([7.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0])
    for pr in T.PROBABILITIES:
        vec = T.collision_coefficients(ns, C, probability=pr)
        quad = T.collision_coefficients(ns, C, probability=pr, method="quad")
        np.testing.assert_allclose(vec["Gamma"], quad["Gamma"], rtol=1e-8)
        beta = T.extended_compressibility_ratio(ns, DT, C, pr)
        assert beta.shape == ns.shape
        assert beta[3] == pytest.approx(T.extended_compressibility_ratio(20.0, DT, C, pr))
        eta = T.extended_viscosity(ns, DT, C, pr)
        assert eta["total"][3] == pytest.approx(T.extended_viscosity(20.0, DT, C, pr)["total"])
    assert T.srd_viscosity(ns, 0.1, 130)["total"].shape == ns.shape
    assert T.ideal_gas_pressure(ns, 2.0)[0] == 14.0
    assert T.ideal_gas_compressibility(10.0, 2.0) == 0.05


def test_bad_probability():
    with pytest.raises(ValueError):
        T.collision_coefficients(20, C, probability="exp")


def test_at_a_poisson_average_of_molecular_chaos():
    """The exact Poisson average of the MPCD-AT+a molecular-chaos expressions: 16.97 at
    n0 = 10, dt = 0.02 (an independent evaluation), between the measured 16.2 +- 0.1 and the
    large-n form 18.05; the same code without the rotation gives MPCD-AT's exact eq. (3.10)."""
    a = T.at_a_viscosity_poisson(10, 0.02, samples=2000, seed=5)
    assert a["error"] < 0.05
    assert abs(a["total"] - 16.97) < 3 * a["error"] + 0.01
    assert T.AT_A_MEASURED["eta"] < a["total"] < T.at_a_viscosity(10, 0.02)["total"]
    b = T.at_a_viscosity_poisson(7.0, 0.05, angular_momentum=False)
    ref = T.at_viscosity(7.0, 0.05)
    assert math.isclose(b["total"], ref["total"], rel_tol=1e-9)
    assert math.isclose(b["kinetic"], ref["kinetic"], rel_tol=1e-9)


def test_viscosity_references_are_labelled():
    """Every viscosity reference names its kind; MPCD-AT+a at the papers' parameters compares
    with the measured reference, elsewhere with the (labelled) large-n approximation."""
    from engine.fluid import rules
    for rule in rules.names():
        f = dict(validate_params(rule), rule=rule)
        refs = rules.viscosity_references(f)
        assert refs and all(r["kind"] in T.REFERENCE_KINDS and r["name"] for r in refs)
    kinds = {r: rules.viscosity_references(dict(validate_params(r), rule=r))[0]["kind"] for r in rules.names()}
    assert kinds == {"srd": "exact theory", "at": "exact theory", "at_a": "measured reference",
                     "extended": "approximation"}
    other = rules.viscosity_references({"rule": "at_a", "n0": 8, "dt": 0.05})
    assert [r["kind"] for r in other] == ["approximation"]


def test_an_unknown_rule_is_an_error_everywhere_never_a_fallback():
    """theory by rule, validate's parameters, the bench's scene and the scene itself all refuse an
    unknown rule with the same line (before the registry, theory returned the extended rule's
    viscosity for any rule it did not know)."""
    from engine.bench import scene_for
    from engine.core.errors import InputError
    from engine.core.scene import Scene
    from engine.fluid import rules
    from engine.validate import fluid_params
    f = {"rule": "mpc", "n0": 10, "dt": 0.1}
    for call in (lambda: rules.viscosity(f), lambda: rules.viscosity_references(f), lambda: rules.pressure(f),
                 lambda: fluid_params("mpc"), lambda: scene_for("mpc", cells=4),
                 lambda: Scene.from_dict({"fluid": f})):
        with pytest.raises(InputError) as exc:
            call()
        assert str(exc.value) == "fluid.rule: must be one of srd, at, at_a, extended (got 'mpc')"


def test_schema_enums_are_the_registered_rules():
    """The workflow schema's rule enums (config/schema.yaml) list exactly the registered rules."""
    import pathlib

    import yaml
    from engine.fluid import rules
    schema = yaml.safe_load((pathlib.Path(__file__).parents[1] / "config" / "schema.yaml").read_text())
    found = []

    def walk(node):
        if isinstance(node, dict):
            if "rule" in node and isinstance(node["rule"], dict) and "enum" in node["rule"]:
                found.append(node["rule"]["enum"])
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
    walk(schema)
    assert found and all(list(e) == list(rules.names()) for e in found), found


def validate_params(rule):
    from engine.fluid import rules
    return rules.get(rule).paper_parameters
