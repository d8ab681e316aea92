import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from stoch_pi import robot

radii = st.floats(0.05, 2 * robot.SEGMENT_M - 1e-6)
angles = st.floats(-1.5, 1.5)


def test_joint_order_is_the_house_convention():
    assert robot.JOINTS == (
        "LF_hip", "LF_knee", "RF_hip", "RF_knee", "LH_hip", "LH_knee", "RH_hip", "RH_knee"
    )  # fmt: skip
    assert math.degrees(robot.UPPER_LIMITS[0]) == 45.0 and math.degrees(robot.UPPER_LIMITS[1]) == 70.0
    assert abs(robot.MAX_JOINT_TORQUE_NM - 3.138) < 1e-3


def test_zero_pose_puts_the_foot_below_the_hip_at_the_zero_radius():
    r, alpha = robot.joints_to_polar(0.0, 0.0)
    assert abs(r - robot.ZERO_POSE_R) < 1e-12 and abs(alpha) < 1e-12


def test_signs_positive_hip_moves_the_foot_forward_positive_knee_shortens_the_leg():
    x0, _ = robot.joints_to_foot_xz(0.0, 0.0)
    x1, _ = robot.joints_to_foot_xz(0.1, 0.0)
    assert x1 > x0
    r0, _ = robot.joints_to_polar(0.0, 0.0)
    r1, _ = robot.joints_to_polar(0.0, 0.1)
    assert r1 < r0


@given(radii, angles)
def test_ik_then_fk_returns_the_point(r, alpha):
    hip, knee = robot.polar_to_joints(r, alpha)
    r2, a2 = robot.joints_to_polar(hip, knee)
    assert abs(r2 - r) < 1e-9 and abs(a2 - alpha) < 1e-9


@given(
    st.floats(-robot.HIP_LIMIT_RAD, robot.HIP_LIMIT_RAD),
    st.floats(-robot.KNEE_LIMIT_RAD, robot.KNEE_LIMIT_RAD),
)
def test_fk_then_ik_returns_the_joints_over_the_whole_joint_range(hip, knee):
    # kappa = knee + KNEE_ZERO stays in (0, pi) over the knee range, where the IK branch is unique; near the
    # straight leg (kappa -> 0) arccos loses half the digits, hence 1e-6
    r, alpha = robot.joints_to_polar(hip, knee)
    h2, k2 = robot.polar_to_joints(r, alpha)
    assert abs(h2 - hip) < 1e-6 and abs(k2 - knee) < 1e-6


def test_foot_xz_matches_the_chain_drawn_in_the_docstring():
    hip, knee = 0.3, -0.4
    th1 = hip + robot.HIP_ZERO
    th2 = th1 - (knee + robot.KNEE_ZERO)
    seg = robot.SEGMENT_M
    x = seg * math.sin(th1) + seg * math.sin(th2)
    z = -seg * math.cos(th1) - seg * math.cos(th2)
    assert np.allclose(robot.joints_to_foot_xz(hip, knee), (x, z))


def test_ik_rejects_unreachable_points():
    import pytest

    with pytest.raises(ValueError, match="out of reach"):
        robot.polar_to_joints(0.3, 0.0)


def test_the_action_space_centre_line_is_reachable_within_the_limits():
    # r = 24 cm is the straight leg (a singularity); the knee limit stops 1.3 deg short of it
    r = np.linspace(robot.R_RANGE_M[0], 0.2399, 20)
    hip, knee = robot.polar_to_joints(r, 0.0)
    q = np.zeros((r.size, 8))
    q[:, 0], q[:, 1] = hip, knee
    assert robot.within_limits(q).all()
