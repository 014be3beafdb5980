"""The unicycle model: physics known answers and exact RK4 Jacobians against finite differences."""

import numpy as np
import pytest

from taxitest.aircraft import load_aircraft
from taxitest.dynamics import (
    ModelParams,
    acceleration,
    derivative,
    derivative_jacobians,
    model_bounds,
    rk4_step,
    rk4_step_floats,
    rk4_step_jacobians,
    state_from_pose,
)

PARAMS = ModelParams(mass=2.0, yaw_inertia=0.5, friction=0.3)


def _fd_jacobian(fn, z, eps=1e-6):
    cols = []
    for i in range(len(z)):
        dz = np.zeros_like(z)
        dz[i] = eps
        cols.append((fn(z + dz) - fn(z - dz)) / (2 * eps))
    return np.stack(cols, axis=-1)


def test_derivative_is_the_paper_model():
    x = np.array([1.0, 2.0, 3.0, -1.0, np.pi / 6, 0.2])
    u = np.array([4.0, -1.0])
    d = np.array([0.5, -1.5])
    f = derivative(x, u, PARAMS, d)
    k = 0.3 / 2.0
    expected_accel = -k * x[2:4] + 2.0 * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)]) + d / 2.0
    np.testing.assert_allclose(f, [3.0, -1.0, *expected_accel, 0.2, -2.0])


def test_terminal_speed_under_constant_force_is_force_over_friction():
    x = state_from_pose(0.0, 0.0, 0.3, 0.0)
    for _ in range(3000):
        x = rk4_step(x, [1.5, 0.0], 0.05, PARAMS)
    np.testing.assert_allclose(np.hypot(x[2], x[3]), 1.5 / 0.3, rtol=1e-6)
    np.testing.assert_allclose(np.arctan2(x[3], x[2]), 0.3, atol=1e-9)


def test_rk4_is_fourth_order_on_a_turning_trajectory():
    x0 = state_from_pose(0.0, 0.0, 0.0, 2.0)
    x0[5] = 0.4
    u = np.array([1.0, 0.3])

    def run(dt, total=2.0):
        x = x0
        for _ in range(int(round(total / dt))):
            x = rk4_step(x, u, dt, PARAMS)
        return x

    exact = run(0.001)
    err_coarse = np.linalg.norm(run(0.1) - exact)
    err_fine = np.linalg.norm(run(0.05) - exact)
    assert 12.0 < err_coarse / err_fine < 20.0  # 2⁴ = 16


def test_derivative_jacobians_match_finite_differences():
    x = np.array([1.0, 2.0, 3.0, -1.0, 0.7, 0.2])
    u = np.array([2.5, -1.0])
    fx, fu = derivative_jacobians(x, u, PARAMS)
    np.testing.assert_allclose(fx, _fd_jacobian(lambda z: derivative(z, u, PARAMS), x), atol=1e-8)
    np.testing.assert_allclose(fu, _fd_jacobian(lambda z: derivative(x, z, PARAMS), u), atol=1e-8)


@pytest.mark.parametrize("dt", [0.01, 0.1, 0.5])
def test_rk4_jacobians_match_finite_differences(dt):
    rng = np.random.default_rng(3)
    d = np.array([-1.5, 0.4])
    for _ in range(5):
        x = rng.normal(size=6) * [10, 10, 2, 2, 2, 0.5]
        u = rng.normal(size=2) * [2, 3]
        x_next, a, b = rk4_step_jacobians(x, u, dt, PARAMS, d)
        np.testing.assert_allclose(x_next, rk4_step(x, u, dt, PARAMS, d), atol=1e-12)
        np.testing.assert_allclose(a, _fd_jacobian(lambda z, u=u: rk4_step(z, u, dt, PARAMS, d), x), atol=1e-7)
        np.testing.assert_allclose(b, _fd_jacobian(lambda z, x=x: rk4_step(x, z, dt, PARAMS, d), u), atol=1e-7)


def test_rk4_jacobians_vectorise_over_a_horizon():
    rng = np.random.default_rng(4)
    xs = rng.normal(size=(7, 6))
    us = rng.normal(size=(7, 2))
    x_next, a, b = rk4_step_jacobians(xs, us, 0.1, PARAMS)
    assert a.shape == (7, 6, 6) and b.shape == (7, 6, 2)
    for k in range(7):
        xk, ak, bk = rk4_step_jacobians(xs[k], us[k], 0.1, PARAMS)
        np.testing.assert_allclose(x_next[k], xk)
        np.testing.assert_allclose(a[k], ak)
        np.testing.assert_allclose(b[k], bk)


def test_the_scalar_rk4_step_is_the_vector_form():
    """rk4_step_floats (the plant's per-step code) against rk4 over derivative() on a batch of states: the same
    model, stage for stage (bitwise where numpy's cos and sin are libm's; 1e-12 leaves room where they are not)."""
    rng = np.random.default_rng(7)
    x = rng.normal(size=(200, 6)) * [100.0, 100.0, 3.0, 3.0, 3.0, 1.0]
    u, d = rng.normal(size=(200, 2)), rng.normal(size=(200, 2))
    batch = rk4_step(x, u, 0.01, PARAMS, d)  # (200, 6): the array form
    single = [rk4_step_floats(xi.tolist(), *ui.tolist(), 0.01, PARAMS, *di.tolist()) for xi, ui, di in zip(x, u, d)]
    assert all(type(v) is float for v in single[0])
    np.testing.assert_allclose(np.array(single), batch, rtol=1e-13, atol=1e-12)
    assert np.array_equal(rk4_step(x[0], u[0], 0.01, PARAMS, d[0]), np.array(single[0]))  # the one-state path


def test_the_scalar_rk4_takes_many_steps_as_one_step_at_a_time():
    x, args = (1.0, -2.0, 0.5, 0.3, 0.7, -0.2), (1.3, -0.4, 0.01, ModelParams(mass=2.0, friction=0.4), 0.2, -0.1)
    one_by_one = x
    for _ in range(7):
        one_by_one = rk4_step_floats(one_by_one, *args)
    assert rk4_step_floats(x, *args, steps=7) == one_by_one
    assert rk4_step_floats(x, *args, steps=0) == x


def test_acceleration_known_answer_on_arrays_and_per_component():
    v, theta, u_f, d = np.array([3.0, -1.0]), np.pi / 6, 4.0, np.array([0.5, -1.5])
    e = np.array([np.cos(theta), np.sin(theta)])
    expected = -(0.3 / 2.0) * v + (4.0 / 2.0) * e + d / 2.0  # −(f0/m) v + (u_F/m) e + d/m
    np.testing.assert_allclose(acceleration(v, e, np.array([u_f]), PARAMS, d), expected, rtol=1e-15)
    per_component = [acceleration(float(v[i]), float(e[i]), u_f, PARAMS, float(d[i])) for i in (0, 1)]
    assert per_component == acceleration(v, e, np.array([u_f]), PARAMS, d).tolist()  # the same floats
    assert acceleration(2.0, 1.0, 1.0, PARAMS) == pytest.approx((1.0 - 0.3 * 2.0) / 2.0)  # along the heading


def test_every_integrator_uses_the_one_acceleration(monkeypatch):
    """derivative, the single-state RK4 (rk4_step_floats, one step and several) and the Jacobians' x⁺ all follow
    acceleration()'s coefficients (acceleration_terms): changed coefficients change all of them (no private copy of v̇
    is left)."""
    import taxitest.dynamics as dynamics

    x = np.array([1.0, 2.0, 3.0, -1.0, 0.4, 0.2])
    u, d = np.array([1.0, 0.5]), np.array([0.2, -0.1])
    before = (derivative(x, u, PARAMS, d), rk4_step(x, u, 0.1, PARAMS, d),
              np.array(rk4_step_floats(x, *u, 0.1, PARAMS, *d, steps=3)),
              rk4_step_jacobians(x, u, 0.1, PARAMS, d)[0], np.array(rk4_step_floats(x, *u, 0.1, PARAMS, *d)))
    original = dynamics.acceleration_terms

    def shifted(*args):
        c_v, c_e, c_0 = original(*args)
        return c_v, c_e, c_0 + 1.0

    monkeypatch.setattr(dynamics, "acceleration_terms", shifted)
    after = (derivative(x, u, PARAMS, d), rk4_step(x, u, 0.1, PARAMS, d),
             np.array(rk4_step_floats(x, *u, 0.1, PARAMS, *d, steps=3)),
             rk4_step_jacobians(x, u, 0.1, PARAMS, d)[0], np.array(rk4_step_floats(x, *u, 0.1, PARAMS, *d)))
    for b, a in zip(before, after):
        assert np.all(np.abs(a[2:4] - b[2:4]) > 1e-3)


def test_model_defaults_are_the_paper_unicycle_and_the_bundled_descriptor_takes_them():
    paper = dict(mass=1.0, yaw_inertia=1.0, friction=0.3, force_min=0.0, force_max=4.0, torque_min=-10.0,
                 torque_max=10.0, max_yaw_rate=1.0, max_speed=10.0)
    assert ModelParams() == ModelParams(**paper)
    assert load_aircraft("unicycle").model == ModelParams()
    assert list(model_bounds()) == list(paper)  # every key has its range, in field order
    assert all(low <= paper[k] <= high for k, (low, high) in model_bounds().items())
    assert model_bounds()["mass"][0] > 0.0
