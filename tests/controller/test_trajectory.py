"""Tests of the reference trajectory and inverse kinematics (docs/model.md)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controller.inverse_kinematics import inverse_kinematics, inverse_velocity
from controller.trajectory import GRIP_TIME_TOLERANCE, ReferencePoint, Trajectory, TrajectoryParameters, forward
from plant.kinematics import tip_jacobian, tip_position

DEFAULTS = TrajectoryParameters()
THETA_START = (0.0, 5.0 * math.pi / 6.0, math.pi, -5.0 * math.pi / 6.0)
STEP = 1e-3
STOP = 6.0


@pytest.fixture(scope="module")
def trajectory() -> Trajectory:
    return Trajectory(DEFAULTS)


@pytest.fixture(scope="module")
def sampled(trajectory):
    """The reference on the co-simulation grid t = k * 1 ms, 0..6 s, as arrays."""
    times = np.arange(round(STOP / STEP) + 1) * STEP
    points = [trajectory.evaluate(float(t)) for t in times]
    return {
        "t": times,
        "theta": np.array([p.theta for p in points]),
        "omega": np.array([p.omega for p in points]),
        "tip1": np.array([p.tip1 for p in points]),
        "tip2": np.array([p.tip2 for p in points]),
        "load": np.array([p.load for p in points]),
        "grip": np.array([p.grip for p in points]),
    }


# --- inverse kinematics ------------------------------------------------------------------------

def test_forward_of_ik_is_the_reference_tip_along_the_whole_trajectory(sampled):
    tips = np.array([forward(tuple(th), DEFAULTS) for th in sampled["theta"]])
    np.testing.assert_allclose(tips[:, 0, :], sampled["tip1"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tips[:, 1, :], sampled["tip2"], rtol=0, atol=1e-12)


def test_forward_uses_the_plant_kinematics():
    theta = (0.3, 1.1, 2.9, -0.7)
    tip1, tip2 = forward(theta, DEFAULTS)
    assert tip1 == tip_position(0.6, 1.2, 1.2, 0.3, 1.1)
    assert tip2 == tip_position(-0.6, 1.2, 1.2, 2.9, -0.7)


@pytest.mark.parametrize("elbow_sign", [1.0, -1.0])
@pytest.mark.parametrize("la, lb", [(1.2, 1.2), (1.0, 0.6), (0.5, 0.9)])
def test_ik_round_trip_and_branch_on_random_reachable_targets(la, lb, elbow_sign):
    rng = np.random.default_rng(7)
    base_x = -0.4
    for _ in range(200):
        radius = rng.uniform(abs(la - lb) + 1e-3, la + lb - 1e-3)
        angle = rng.uniform(-math.pi, math.pi)
        x, y = base_x + radius * math.cos(angle), radius * math.sin(angle)
        qa, qb = inverse_kinematics(base_x, la, lb, x, y, elbow_sign)
        assert math.copysign(1.0, qb) == elbow_sign
        assert -math.pi <= qa <= math.pi
        px, py = tip_position(base_x, la, lb, qa, qb)
        assert abs(px - x) < 1e-12 and abs(py - y) < 1e-12


def test_ik_shoulder_window_follows_qa_centre():
    # Arm 2 at its start pose: the shoulder angle is near pi, reported near pi, not near -pi.
    x, y = tip_position(-0.6, 1.2, 1.2, math.pi + 0.01, -2.0)
    qa, qb = inverse_kinematics(-0.6, 1.2, 1.2, x, y, -1.0, qa_centre=math.pi)
    assert qa == pytest.approx(math.pi + 0.01, abs=1e-12)
    assert qb == pytest.approx(-2.0, abs=1e-12)
    qa0, _ = inverse_kinematics(-0.6, 1.2, 1.2, x, y, -1.0)
    assert qa0 == pytest.approx(-math.pi + 0.01, abs=1e-12)


def test_inverse_velocity_solves_the_tip_jacobian():
    qa, qb, vx, vy = 0.4, 1.3, 0.2, -0.7
    wa, wb = inverse_velocity(1.2, 0.8, qa, qb, vx, vy)
    j11, j12, j21, j22 = tip_jacobian(1.2, 0.8, qa, qb)
    assert j11 * wa + j12 * wb == pytest.approx(vx, abs=1e-14)
    assert j21 * wa + j22 * wb == pytest.approx(vy, abs=1e-14)


@pytest.mark.parametrize("x, y, kind", [
    (0.6 + 2.4, 0.0, "singular"),         # exactly stretched
    (0.6, 0.0, "singular"),               # folded onto the base (equal links)
    (0.6 + 2.5, 0.0, "cannot reach"),     # beyond La + Lb
    (float("nan"), 1.0, "not a number"),
])
def test_ik_rejects_unreachable_and_singular_targets(x, y, kind):
    with pytest.raises(ValueError, match=kind):
        inverse_kinematics(0.6, 1.2, 1.2, x, y, 1.0, arm=1, t=0.5)


def test_ik_rejects_target_inside_the_inner_boundary():
    with pytest.raises(ValueError, match="cannot reach"):
        inverse_kinematics(0.0, 1.0, 0.5, 0.2, 0.1, 1.0)


def test_inverse_velocity_rejects_singular_pose():
    with pytest.raises(ValueError, match="arm 2 .*singular"):
        inverse_velocity(1.2, 1.2, 0.3, 0.0, 0.1, 0.0, arm=2, t=1.0)


# --- the reference angles and rates ------------------------------------------------------------

def test_angles_are_continuous_on_the_1ms_grid(sampled):
    jumps = np.abs(np.diff(sampled["theta"], axis=0)).max(axis=0)
    assert np.all(jumps < 0.1), jumps


def test_theta3_starts_near_pi_and_never_wraps(sampled):
    theta3 = sampled["theta"][:, 2]
    assert abs(theta3[0] - math.pi) < 0.01
    assert np.all((theta3 > 0.0) & (theta3 < 2.0 * math.pi))


def test_theta3_above_pi_stays_continuous():
    # Start arm 2 with its shoulder just above pi: a (-pi, pi] window would wrap it to -pi.
    start = tip_position(-0.6, 1.2, 1.2, math.pi + 0.05, -5.0 * math.pi / 6.0)
    params = dataclasses.replace(DEFAULTS, tip2_start_x=start[0], tip2_start_y=start[1])
    trajectory = Trajectory(params)
    theta3 = np.array([trajectory.evaluate(k * STEP).theta[2] for k in range(2001)])
    assert theta3[0] == pytest.approx(math.pi + 0.05, abs=1e-12)
    assert np.abs(np.diff(theta3)).max() < 0.1


def test_elbow_branches(sampled):
    assert np.all(sampled["theta"][:, 1] > 0.0)
    assert np.all(sampled["theta"][:, 3] < 0.0)


def test_rates_equal_central_differences_of_angles(trajectory):
    h = 1e-6
    times = [t for t in np.arange(0.0, STOP, 0.013) + 0.005
             if abs(t - DEFAULTS.t_grasp) > 10 * h]
    for t in times:
        rate = np.array(trajectory.evaluate(t).omega)
        ahead = np.array(trajectory.evaluate(t + h).theta)
        behind = np.array(trajectory.evaluate(t - h).theta)
        difference = (ahead - behind) / (2.0 * h)
        np.testing.assert_allclose(rate, difference, rtol=1e-6, atol=1e-6, err_msg=f"t = {t}")


def test_rates_are_not_trivially_zero(sampled):
    # The finite-difference test would pass for a frozen reference; make sure it moves.
    assert np.abs(sampled["omega"]).max() > 0.5


# --- the two phases and the switch between them ------------------------------------------------

def test_tips_at_t0_are_the_start_points(trajectory):
    point = trajectory.evaluate(0.0)
    assert point.tip1 == pytest.approx((0.76, 0.6), abs=1e-12)
    assert point.tip2 == pytest.approx((-0.76, 0.6), abs=1e-12)
    assert point.omega == pytest.approx((0.0, 0.0, 0.0, 0.0), abs=1e-15)
    assert point.grip is False


def test_reference_is_continuous_through_t_grasp(trajectory):
    before = trajectory.evaluate(DEFAULTS.t_grasp - 1e-6)
    after = trajectory.evaluate(DEFAULTS.t_grasp)
    assert not before.grip and after.grip
    assert before.tip1 == pytest.approx(after.tip1, abs=1e-12)
    assert before.tip2 == pytest.approx(after.tip2, abs=1e-12)
    assert before.theta == pytest.approx(after.theta, abs=1e-11)
    assert before.omega == pytest.approx(after.omega, abs=1e-12)
    assert after.tip1 == pytest.approx((-0.275, 1.4), abs=1e-15)
    assert after.tip2 == pytest.approx((-0.525, 1.4), abs=1e-15)
    assert trajectory.grasp_mismatch() < 1e-12


def test_grip_switches_at_the_rounded_communication_point(trajectory):
    # A master that accumulates t += 0.001 reaches 1.9999999999998905 after 2000 steps,
    # just below t_grasp = 2: the grasp must not slip to the next communication point.
    t_accumulated = 0.0
    for _ in range(2000):
        t_accumulated += STEP
    assert t_accumulated < DEFAULTS.t_grasp
    assert trajectory.evaluate(t_accumulated).grip is True
    assert trajectory.evaluate(math.nextafter(DEFAULTS.t_grasp, 0.0)).grip is True
    assert trajectory.evaluate(2000 * STEP).grip is True
    assert trajectory.evaluate(DEFAULTS.t_grasp - 10 * GRIP_TIME_TOLERANCE).grip is False
    assert trajectory.evaluate(1999 * STEP).grip is False


def test_grip_flag_on_the_grid(sampled):
    np.testing.assert_array_equal(sampled["grip"], sampled["t"] >= DEFAULTS.t_grasp - 1e-9)


def test_tips_hold_the_load_during_transport(sampled):
    transport = sampled["grip"]
    assert transport.sum() == 4001
    offset = sampled["tip1"][transport] - sampled["tip2"][transport]
    np.testing.assert_allclose(offset, np.tile([DEFAULTS.d1, 0.0], (4001, 1)), rtol=0, atol=1e-14)
    centre = 0.5 * (sampled["tip1"][transport] + sampled["tip2"][transport])
    np.testing.assert_allclose(centre, sampled["load"][transport], rtol=0, atol=1e-14)
    radius = np.hypot(centre[:, 0] - DEFAULTS.circle_x, centre[:, 1] - DEFAULTS.circle_y)
    np.testing.assert_allclose(radius, DEFAULTS.circle_r, rtol=0, atol=1e-14)


def test_load_waits_at_the_transport_start_during_approach(sampled):
    approach = ~sampled["grip"]
    np.testing.assert_array_equal(sampled["load"][approach],
                                  np.tile([-0.4, 1.4], (int(approach.sum()), 1)))


def test_transport_ends_at_the_final_angle(trajectory):
    point = trajectory.evaluate(STOP)
    assert point.load == pytest.approx((0.4, 1.4), abs=1e-12)
    assert point.omega == pytest.approx((0.0,) * 4, abs=1e-12)


def test_approach_formula_at_one_instant(trajectory):
    t = 0.3
    decay = math.exp(-10 * t * t)
    point = trajectory.evaluate(t)
    assert point.tip1 == pytest.approx((-0.275 + (0.76 + 0.275) * decay,
                                        1.4 + (0.6 - 1.4) * decay), abs=1e-15)
    assert point.tip2 == pytest.approx((-0.525 + (-0.76 + 0.525) * decay,
                                        1.4 + (0.6 - 1.4) * decay), abs=1e-15)


# --- the initial pose --------------------------------------------------------------------------

def test_initial_pose_is_08mm_from_the_reference_start(trajectory):
    tip1, tip2 = forward(THETA_START, DEFAULTS)
    for tip, start in ((tip1, (0.76, 0.6)), (tip2, (-0.76, 0.6))):
        distance = math.hypot(tip[0] - start[0], tip[1] - start[1])
        assert 0.7e-3 < distance < 0.9e-3, distance
    theta_ref = np.array(trajectory.evaluate(0.0).theta)
    difference = np.abs(theta_ref - np.array(THETA_START))
    assert difference.max() < 0.01
    assert difference.max() > 1e-4


# --- errors ------------------------------------------------------------------------------------

def test_unreachable_transport_circle_is_an_error_naming_arm_and_time():
    trajectory = Trajectory(dataclasses.replace(DEFAULTS, circle_r=5.0))
    trajectory.evaluate(1.0)  # the approach is still fine
    with pytest.raises(ValueError, match=r"arm [12] .*t = 2\.5 s") as info:
        trajectory.evaluate(2.5)
    assert "target" in str(info.value)


def test_unreachable_start_is_an_error_naming_arm_and_time():
    trajectory = Trajectory(dataclasses.replace(DEFAULTS, tip1_start_x=5.0))
    with pytest.raises(ValueError, match=r"arm 1 cannot reach target \(5\.0, 0\.6\) m at t = 0\.0 s"):
        trajectory.evaluate(0.0)


def test_check_reachable_passes_for_defaults_and_stops_at_first_bad_time():
    Trajectory(DEFAULTS).check_reachable(0.0, STOP, STEP)
    trajectory = Trajectory(dataclasses.replace(DEFAULTS, circle_r=5.0))
    with pytest.raises(ValueError, match=r"arm [12] .*at t = (\S+) s") as info:
        trajectory.check_reachable(0.0, STOP, STEP)
    bad_time = float(str(info.value).split("at t = ")[1].split(" s")[0])
    assert DEFAULTS.t_grasp - 1e-9 <= bad_time < 2.3
    # Every grid time before it is reachable.
    trajectory.check_reachable(0.0, bad_time - 0.5 * STEP, STEP)


@pytest.mark.parametrize("t", [-1e-3, float("nan"), float("inf")])
def test_evaluate_rejects_bad_time(trajectory, t):
    with pytest.raises(ValueError, match="t must be"):
        trajectory.evaluate(t)


@pytest.mark.parametrize("field, value", [
    ("circle_r", 0.0), ("circle_r", -0.4), ("d1", 0.0), ("d2", -1.2), ("t_grasp", -1.0),
    ("tip1_start_x", float("nan")), ("psi_start", float("inf")), ("circle_y", "high"),
    ("tip2_final_y", True),
])
def test_invalid_scalar_parameter_is_named(field, value):
    with pytest.raises(ValueError, match=rf"^{field} must be (positive|non-negative|finite|a number), got ") as info:
        TrajectoryParameters(**{field: value})
    assert repr(value) in str(info.value)


@pytest.mark.parametrize("lengths, pattern", [
    ((1.2, 1.2, 1.2), r"L must have 4"),
    ((1.2, 1.2, 0.0, 1.2), r"L\[3\] must be positive, got 0.0"),
    ((1.2, -1.0, 1.2, 1.2), r"L\[2\] must be positive, got -1.0"),
    ((1.2, 1.2, 1.2, float("nan")), r"L\[4\] must be finite"),
    (1.2, r"L must be a sequence"),
])
def test_invalid_link_lengths_are_named(lengths, pattern):
    with pytest.raises(ValueError, match=pattern):
        TrajectoryParameters(L=lengths)


def test_parameters_are_frozen_and_normalised():
    params = TrajectoryParameters(L=[1, 1.2, 1.2, 1.2], t_grasp=2)
    assert params.L == (1.0, 1.2, 1.2, 1.2) and isinstance(params.L, tuple)
    assert isinstance(params.t_grasp, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.d1 = 0.3  # type: ignore[misc]


def test_reference_point_is_frozen(trajectory):
    point = trajectory.evaluate(0.5)
    assert isinstance(point, ReferencePoint)
    with pytest.raises(dataclasses.FrozenInstanceError):
        point.grip = True  # type: ignore[misc]


def test_trajectory_requires_parameter_object():
    with pytest.raises(ValueError, match="TrajectoryParameters"):
        Trajectory({"circle_r": 0.4})  # type: ignore[arg-type]
