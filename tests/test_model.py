"""Structure of the paper model (spec sections 1-3), each test against a named oracle."""

import numpy as np
import pytest

from mobman import model
from mobman.params import TABLE1_NOMINAL, RobotParams, table1_actual


def random_params(rng) -> RobotParams:
    return RobotParams(
        m0=rng.uniform(20, 60), m1=rng.uniform(1, 10), m2=rng.uniform(1, 6),
        l2=rng.uniform(0.5, 1.5), r=rng.uniform(0.05, 0.2), R=rng.uniform(0.1, 0.4),
        d=rng.uniform(0.0, 0.5), Iw=rng.uniform(0.1, 3),
        I0=rng.uniform(0.5, 3), I1=rng.uniform(0.2, 2), I2=rng.uniform(0.2, 2),
    )


def test_constraint_annihilates_S(rng):
    """Oracle: identity A_v(q_v) S(q_v) = 0 (Eq. 3 and Eq. 12)."""
    p = random_params(rng)
    phi = rng.uniform(-np.pi, np.pi, 50)
    np.testing.assert_allclose(model.A_v(phi, p) @ model.S(phi, p), 0.0, atol=1e-15)


def test_M11bar_is_independent_of_phi(rng):
    """Oracle: S^T M11 S evaluated at many headings is one constant matrix, diag(m012, J33)."""
    p = random_params(rng)
    phi = rng.uniform(-np.pi, np.pi, 50)
    Mb = model.M11bar(phi, p)
    np.testing.assert_allclose(Mb, np.broadcast_to(Mb[0], Mb.shape), rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(Mb[0, 0, 0], p.m0 + p.m1 + p.m2, rtol=1e-14)
    np.testing.assert_allclose(Mb[0, 0, 1], 0.0, atol=1e-12)


def test_C11bar_is_skew_property_1(rng):
    """Oracle: Property 1 — d/dt M11bar - 2 C11bar is skew; with M11bar constant, C11bar is skew."""
    p = random_params(rng)
    phi, w = rng.uniform(-np.pi, np.pi, 50), rng.normal(size=50)
    C = model.C11bar(phi, w, p)
    np.testing.assert_allclose(C + np.swapaxes(C, 1, 2), 0.0, atol=1e-12)


def test_C11_is_christoffel_consistent_with_M11(rng):
    """Oracle: M11_dot = C11 + C11^T for Section 6's C11 with the [reading] m12 d (finite
    differences of M11)."""
    p = random_params(rng)
    phi, w = rng.uniform(-np.pi, np.pi, 20), rng.normal(size=20)
    h = 1e-6
    Mdot = (model.M11(phi + h * w, p) - model.M11(phi - h * w, p)) / (2 * h)
    C = model.C11(phi, w, p)
    # only the x-y block and the phi column are velocity-dependent in the printed C11
    np.testing.assert_allclose(Mdot, C + np.swapaxes(C, 1, 2), atol=1e-7)


def test_closed_form_reduced_terms_match_the_definitions(rng):
    """Oracle: the definitions of Eq. (9) — S^T M11 S, S^T(M11 S_dot + C11 S), S^T M12,
    S^T B, S^T tau_d1."""
    for _ in range(5):
        p = random_params(rng)
        n = 30
        q = rng.normal(size=(n, 5)) * 2
        nu, qr_dot = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
        u = rng.normal(size=(n, 4)) * 10
        td1, td2 = rng.normal(size=(n, 3)), rng.normal(size=(n, 2))
        Sm = model.S(q[:, 2], p)
        M = np.zeros((n, 4, 4))
        M[:, :2, :2] = model.M11bar(q[:, 2], p)
        M[:, :2, 2:] = np.einsum("nji,njk->nik", Sm, model.M12(p, n))
        M[:, 2:, :2] = np.swapaxes(M[:, :2, 2:], 1, 2)
        M[:, 2:, 2:] = model.M22(p, n)
        np.testing.assert_allclose(model.reduced_mass_matrix(q, p), M, rtol=1e-13, atol=1e-12)
        h = np.concatenate([
            np.einsum("nij,nj->ni", model.C11bar(q[:, 2], nu[:, 1], p), nu),
            np.einsum("nji,njk,nk->ni", model.M12(p, n), model.S_dot(q[:, 2], nu[:, 1], p), nu)
            + model.F2(q[:, 4], p),
        ], axis=1)
        np.testing.assert_allclose(model.reduced_bias(q, nu, qr_dot, p), h, rtol=1e-12, atol=1e-10)
        f = np.concatenate([
            np.einsum("nji,njk,nk->ni", Sm, model.B(q[:, 2], p), u[:, :2])
            - np.einsum("nji,nj->ni", Sm, td1),
            u[:, 2:] - td2,
        ], axis=1)
        np.testing.assert_allclose(model.generalized_inputs(q, u, td1, td2, p), f, rtol=1e-12,
                                   atol=1e-10)
        np.testing.assert_allclose(np.einsum("nji,njk->nik", Sm, model.B(q[:, 2], p)),
                                   model.STB(p, n), atol=1e-13)


def test_wheel_torque_maps_are_inverse(rng):
    """Oracle: tau_v = (S^T B)^-1 tau_bar_v composed with S^T B is the identity."""
    p = random_params(rng)
    tb = rng.normal(size=(10, 2))
    np.testing.assert_allclose(model.reduced_wheel_torques(model.wheel_torques(tb, p), p), tb,
                               rtol=1e-13)


@pytest.mark.parametrize("t", [0.0, 2.0, 5.0, 8.0])
def test_coupled_mass_matrix_spd(rng, t):
    """Oracle: M = M^T > 0 (Property 1) for the nominal set and the actual set away from
    t = 3 pi."""
    q = rng.normal(size=(20, 5))
    for p in (TABLE1_NOMINAL, table1_actual()(t)):
        M = model.reduced_mass_matrix(q, p)
        np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), atol=0)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_actual_mass_matrix_singular_at_three_pi():
    """Oracle: Table 1, I2(3 pi) = 1 + sin(1.5 pi) = 0 — the known problem of spec section 3."""
    p = table1_actual()(3 * np.pi)
    eig = np.linalg.eigvalsh(model.reduced_mass_matrix(np.zeros((1, 5)), p))
    assert eig[0, 0] < 1e-12


def test_S_dot_matches_finite_differences(rng):
    """Oracle: central finite differences of S(phi(t)) with phi_dot = omega."""
    p = random_params(rng)
    phi, w = rng.uniform(-np.pi, np.pi, 20), rng.normal(size=20)
    h = 1e-6
    fd = (model.S(phi + h * w, p) - model.S(phi - h * w, p)) / (2 * h)
    np.testing.assert_allclose(model.S_dot(phi, w, p), fd, atol=1e-8)


def test_batch_parameters_broadcast(rng):
    """Oracle: a batch of parameter arrays gives, row by row, the scalar-parameter result."""
    ps = [random_params(rng) for _ in range(3)]
    batch = RobotParams(**{k: np.array([getattr(p, k) for p in ps]) for k in ps[0].as_dict()})
    q = rng.normal(size=(3, 5))
    M = model.reduced_mass_matrix(q, batch)
    for i, p in enumerate(ps):
        np.testing.assert_array_equal(M[i], model.reduced_mass_matrix(q[i:i + 1], p)[0])
