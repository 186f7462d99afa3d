"""The arm and load equations (docs/model.md)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controller.trajectory import Trajectory, TrajectoryParameters
from plant.arm import TwoLinkArm
from plant.dynamics import (ForceSolveError, accelerations, arms, coriolis, inertia, interaction_forces,
                            jacobian_transpose, kinetic_energy, load_acceleration)
from plant.kinematics import arm_bases, tip_position
from plant.model import DualArmModel
from plant.parameters import PlantParameters

RNG = np.random.default_rng(12345)


def random_pose():
    return tuple(RNG.uniform(-math.pi, math.pi, 4))


def test_kinetic_energy_is_conserved_without_torque_friction_and_load():
    """u = 0, b = 0, no load, no noise: 0.5 w^T M w must stay constant.

    With the paper's printed Coriolis term, -A3 sin th2 (th2'^2 + th1' th2'), instead of
    Lagrange's factor 2, the same run drifts by 1.7 (170 %) relative in 2 s: the printed
    term is not the derivative of any energy-conserving M, so this test fails on it.
    """
    params = PlantParameters(b=(0.0,) * 4, noise_std=0.0,
                             omega_start=(1.5, -2.0, 0.7, 2.5))
    model = DualArmModel(params)
    x0 = np.array(model.initial_state().x)
    sol = solve_ivp(lambda t, x: model.derivative(x, (0.0,) * 4, 0.0)[0], (0.0, 2.0), x0,
                    method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
    e0 = kinetic_energy(params, x0[:4], x0[4:])
    energies = [kinetic_energy(params, sol.sol(t)[:4], sol.sol(t)[4:]) for t in np.linspace(0, 2, 201)]
    assert e0 > 1.0
    assert max(abs(e - e0) for e in energies) / e0 < 1e-8


def test_the_plant_step_conserves_energy_too():
    """The plant's own RK4 step (as the FMU runs it) over 2 s at h = 1 ms."""
    params = PlantParameters(b=(0.0,) * 4, noise_std=0.0, omega_start=(1.5, -2.0, 0.7, 2.5),
                             max_substep=1e-4)
    model = DualArmModel(params)
    state = model.initial_state()
    e0 = kinetic_energy(params, state.x[:4], state.x[4:])
    for k in range(2000):
        state = model.step(k * 1e-3, state, (0.0,) * 4, False, 1e-3)
    assert abs(kinetic_energy(params, state.x[:4], state.x[4:]) - e0) / e0 < 1e-8


def test_mass_matrix_is_symmetric_positive_definite():
    params = PlantParameters()
    for _ in range(200):
        M = np.array(inertia(params, random_pose()))
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_jacobian_transpose_columns_are_signed_tip_derivatives():
    """Columns: +d(tip1_x)/dth, -d(tip1_y)/dth, -d(tip2_x)/dth, -d(tip2_y)/dth (docs/model.md)."""
    params = PlantParameters()
    b1, b2 = arm_bases(params.d2)
    L = params.L

    def tips(q):
        return np.array([*tip_position(b1, L[0], L[1], q[0], q[1]), *tip_position(b2, L[2], L[3], q[2], q[3])])

    signs = np.array([1.0, -1.0, -1.0, -1.0])
    for _ in range(50):
        q = np.array(random_pose())
        eps = 1e-6
        fd = np.zeros((4, 4))   # fd[joint, tip coordinate]
        for j in range(4):
            dq = np.zeros(4)
            dq[j] = eps
            fd[j] = (tips(q + dq) - tips(q - dq)) / (2 * eps)
        np.testing.assert_allclose(np.array(jacobian_transpose(params, q)), fd * signs, atol=1e-8)


def test_coriolis_has_lagrange_factor_two():
    params = PlantParameters(b=(0.0,) * 4)
    K3 = params.m[1] * params.L[0] * params.k[1]
    th, w = (0.3, 0.9, 2.0, -1.1), (0.5, -0.7, 0.2, 0.4)
    c = coriolis(params, th, w)
    assert c[0] == pytest.approx(-K3 * math.sin(0.9) * (w[1] ** 2 + 2 * w[0] * w[1]), rel=1e-14)
    assert c[1] == pytest.approx(K3 * math.sin(0.9) * w[0] ** 2, rel=1e-14)


def _residual(model, theta, omega, tau, mass):
    """Residual of Eq. 3 with F evaluated at the grasp-midpoint acceleration of th''."""
    p = model.params
    alpha, F, _ = accelerations(model.arm1, model.arm2, theta, omega, tau, mass, p.mu, p.g)
    ax, ay = load_acceleration(model.arm1, model.arm2, theta, omega, alpha)
    f1, f2, fs = interaction_forces(mass, ax, ay, p.mu, p.g)
    np.testing.assert_allclose(F, (f1, fs, f2, fs), rtol=1e-12, atol=1e-12)
    M = np.array(inertia(p, theta))
    lhs = M @ np.array(alpha) + np.array(coriolis(p, theta, omega))
    rhs = np.array(tau) + np.array(jacobian_transpose(p, theta)) @ np.array(F)
    return np.abs(lhs - rhs).max() / (1.0 + np.abs(rhs).max())


def test_implicit_force_solve_converges_to_machine_precision():
    """Around the transport poses, with torques up to the controller's 500 N m."""
    model = DualArmModel(PlantParameters())
    trajectory = Trajectory(TrajectoryParameters())
    for _ in range(300):
        ref = trajectory.evaluate(RNG.uniform(2.0, 6.0))
        theta = tuple(np.array(ref.theta) + RNG.normal(0, 0.01, 4))
        omega = tuple(np.array(ref.omega) + RNG.normal(0, 0.1, 4))
        tau = tuple(RNG.uniform(-500, 500, 4))
        assert _residual(model, theta, omega, tau, RNG.uniform(0.5, 3.0)) < 1e-10


def test_force_solve_fails_loudly_where_the_implicit_equation_has_no_solution():
    """Squeeze forces grow with |a_y| / mu; in some poses no load acceleration is consistent."""
    model = DualArmModel(PlantParameters())
    theta = (-0.0814, 2.5297, 3.2228, -2.5298)
    omega = (-0.087, -0.096, 0.086, 0.094)
    with pytest.raises(ForceSolveError, match="did not converge"):
        accelerations(model.arm1, model.arm2, theta, omega, (1.0,) * 4, 2.0, 0.35, 9.81)


def test_grip_forces_at_rest_balance_the_weight():
    """F1 + F2 = m g / mu at rest (the paper's residual check)."""
    for m in (0.5, 1.0, 2.0):
        f1, f2, fs = interaction_forces(m, 0.0, 0.0, 0.35, 9.81)
        assert f1 + f2 == pytest.approx(m * 9.81 / 0.35, rel=1e-15)
        assert fs == 0.0


def test_forces_are_continuous_across_ax_zero():
    for ay in (-3.0, 0.0, 2.0):
        left = np.array(interaction_forces(2.0, -1e-12, ay, 0.35, 9.81))
        right = np.array(interaction_forces(2.0, 1e-12, ay, 0.35, 9.81))
        at = np.array(interaction_forces(2.0, 0.0, ay, 0.35, 9.81))
        np.testing.assert_allclose(left, at, atol=1e-11)
        np.testing.assert_allclose(right, at, atol=1e-11)
        f1, f2, _ = interaction_forces(2.0, 0.7, ay, 0.35, 9.81)
        assert f2 - f1 == pytest.approx(2.0 * 0.7)          # Eq. 4
        f1, f2, _ = interaction_forces(2.0, -0.7, ay, 0.35, 9.81)
        assert f2 - f1 == pytest.approx(2.0 * -0.7)
        assert min(f1, f2) > 0


def test_no_load_means_no_force():
    model = DualArmModel(PlantParameters())
    alpha, F, _ = accelerations(model.arm1, model.arm2, (0.1, 2.0, 3.0, -2.0), (0.0,) * 4, (1.0,) * 4,
                             0.0, 0.35, 9.81)
    assert F == (0.0, 0.0, 0.0, 0.0)


def test_the_arm_model_is_appendix_ii_and_the_hot_path_agrees_with_it():
    """K1..K3 of appendix ii, M and C of one arm; the inlined hot path gives the same th''."""
    params = PlantParameters(m=(1.1, 1.7, 1.3, 1.9), I=(0.2, 0.15, 0.1, 0.25), k=(0.5, 0.4, 0.45, 0.6))
    arm1, arm2 = arms(params)
    assert arm1 == TwoLinkArm(K1=1.1 * 0.5 ** 2 + 1.7 * 1.2 ** 2 + 0.2, K2=1.7 * 0.4 ** 2 + 0.15, K3=1.7 * 1.2 * 0.4,
                              la=1.2, lb=1.2, ba=110.0, bb=110.0)
    for _ in range(50):
        theta, omega = random_pose(), tuple(RNG.normal(0, 1, 4))
        tau = tuple(RNG.uniform(-100, 100, 4))
        alpha, _, _ = accelerations(arm1, arm2, theta, omega, tau, 0.0, params.mu, params.g)
        M = np.array(inertia(params, theta))
        np.testing.assert_allclose(M @ np.array(alpha) + coriolis(params, theta, omega), tau, rtol=1e-12, atol=1e-10)


def test_a_derivative_has_no_side_effect_and_the_warm_start_is_an_argument():
    """Same arguments, same result, whatever was evaluated before; the solution it returns is
    what the next evaluation may start from."""
    model = DualArmModel(PlantParameters())
    ref = Trajectory(TrajectoryParameters()).evaluate(3.2)
    x, tau = (*ref.theta, *ref.omega), (40.0, -10.0, 30.0, 5.0)
    first, a = model.derivative(x, tau, 2.0)
    other = Trajectory(TrajectoryParameters()).evaluate(4.5)
    model.derivative((*other.theta, *other.omega), (-60.0, 20.0, 10.0, -5.0), 2.0)
    again, a_again = model.derivative(x, tau, 2.0)
    assert (first, a) == (again, a_again)
    warm, _ = model.derivative(x, tau, 2.0, a)
    np.testing.assert_allclose(warm, first, rtol=1e-13, atol=1e-13)
