"""A hobby/digital servo as the simulator sees it: a saturated PD loop behind a DC motor's torque-speed line.

tau = clip(kp·(q_target - q) - kd·qdot, -tau_avail, +tau_avail), where the torque available in the direction of
motion falls linearly from the stall torque at rest to zero at the no-load speed (a DC motor's line). So the
joint can never exceed 461 deg/s however hard it is driven, and near full speed it has little torque left,
as a real servo. Gains [A]: full stall torque at about 6 deg of error (a stiff digital servo), damping chosen
for a settling time of a few tens of ms on the unloaded leg. This runs every physics substep.
"""

from __future__ import annotations

from dataclasses import dataclass

from stoch_pi import robot


def _per_joint(value) -> tuple[float, ...]:
    return tuple(float(v) for v in value) if isinstance(value, (tuple, list)) else (float(value),) * robot.N_JOINTS


@dataclass(frozen=True)
class ServoModel:
    """One model for every joint; each field may also be one value per joint (robot.JOINTS order: a robot
    profile's servos differ)."""

    kp: float | tuple[float, ...] = 30.0  # N·m/rad: 3.14 N·m at 6 deg of error
    kd: float | tuple[float, ...] = 0.12  # N·m·s/rad
    stall_torque: float | tuple[float, ...] = robot.MAX_JOINT_TORQUE_NM
    no_load_speed: float | tuple[float, ...] = robot.MAX_JOINT_SPEED_RAD_S

    def __post_init__(self) -> None:
        columns = [_per_joint(getattr(self, f)) for f in ("kp", "kd", "stall_torque", "no_load_speed")]
        object.__setattr__(self, "_joints", tuple(zip(*columns, strict=True)))

    def torque(self, q_target, q, qdot) -> list[float]:
        """Joint torques for 8 joints. Plain floats: 4x faster than numpy for 8 values, and it runs 500x/s."""
        out = []
        for (kp, kd, stall, no_load), target, angle, rate in zip(self._joints, q_target, q, qdot, strict=True):
            tau = kp * (target - angle) - kd * rate
            along = rate if tau >= 0.0 else -rate  # speed in the direction the torque pushes
            avail = stall * (1.0 - along / no_load) if along > 0.0 else stall
            if avail < 0.0:
                avail = 0.0
            out.append(min(max(tau, -avail), avail))
        return out
