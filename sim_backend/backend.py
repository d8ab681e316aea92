"""The ``sim`` backend: the PyBullet Stoch behind the same interface as the robot.

Each ``write`` holds the command for one control period and advances the physics by it (``physics_hz`` /
``rate_hz`` substeps, the servo model applied at every substep): the simulated clock advances in lockstep
with the loop. In real-time mode the loop paces itself on the wall clock and this backend does the same steps.
Joint angles are reported as the encoders would (1024 counts per turn, optional noise); the IMU from the base
state (orientation, body-frame gyro, body-frame specific force). Deterministic for a given seed.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
import os
from pathlib import Path

import numpy as np
import pybullet as pb
import pybullet_data

from sim_backend.model import URDF_PATH, StochSpec
from sim_backend.servo import ServoModel
from stoch_pi import robot
from stoch_pi.errors import InputError
from stoch_pi.hal.base import Backend, Command, GroundTruth, ImuSample, State
from stoch_pi.robot_profile import RobotProfile, load_profile

log = logging.getLogger("stoch_pi.sim")

GRAVITY = 9.80665
ENCODER_COUNTS = 1024
GROUND_TILE_M = 200.0  # plane.urdf's collision box: 200 x 200 m, so the world ended 100 m out (107 s of trotting)
GROUND_AHEAD_M = 20.0  # a tile's neighbours are laid when the robot comes this near its edge


def quat_xyzw_to_wxyz(q) -> np.ndarray:
    return np.array([q[3], q[0], q[1], q[2]])


def profile_options(profile: RobotProfile) -> dict:
    """The SimBackend options that build the robot a profile describes."""
    servo = ServoModel(kp=profile.kp, kd=profile.kd, no_load_speed=profile.no_load_speed)
    return dict(servo=servo, latency_s=profile.latency_s, servo_offset_rad=list(profile.offset_rad),
                payload_kg=profile.payload_kg,
                spec=dataclasses.replace(StochSpec(), foot_friction=profile.foot_friction))  # fmt: skip


class SimBackend(Backend):
    name = "sim"
    SOLVER_ITERATIONS = 20

    def __init__(
        self,
        rate_hz: float = 100.0,
        realtime: bool = False,
        gui: bool = False,
        seed: int = 0,
        physics_hz: float = 500.0,
        encoder_counts: int | None = ENCODER_COUNTS,
        encoder_noise_rad: float = 0.0,
        initial_q: np.ndarray | None = None,
        servo: ServoModel | None = None,
        spec: StochSpec | None = None,
        record: str | Path | None = None,
        payload_kg: float = 0.0,
        on_stand: bool = False,
        calibration_error_rad: np.ndarray | None = None,
        servo_offset_rad: np.ndarray | None = None,
        ground_slope_rad: float = 0.0,
        latency_s=None,
        robot_profile: str | Path | None = None,
        **_,
    ):
        if robot_profile is not None:  # the robot a profile describes, on these options
            made = profile_options(load_profile(robot_profile))
            servo, latency_s, spec = made["servo"], made["latency_s"], made["spec"]
            servo_offset_rad, payload_kg = made["servo_offset_rad"], made["payload_kg"]
        super().__init__(rate_hz)
        self._client = None
        self.simulated_clock = not realtime
        self.substeps = max(1, round(physics_hz / self.rate_hz))
        self.dt = self.period / self.substeps
        self.set_servos(servo or ServoModel(), latency_s, servo_offset_rad)
        self.spec = spec or StochSpec()
        built = dataclasses.replace(self.spec, foot_friction=StochSpec.foot_friction)
        if built != StochSpec():  # the committed URDF is the default spec; only the friction is set at load
            raise ValueError("a StochSpec other than the default needs its own URDF (stoch-pi write-urdf)")
        self.encoder_counts = encoder_counts
        self.encoder_noise_rad = encoder_noise_rad
        # a calibration that is off by δ per joint: the true joint sits at (what the runtime believes) + δ
        self.calibration_error = np.zeros(robot.N_JOINTS) if calibration_error_rad is None else np.asarray(
            calibration_error_rad, dtype=float)  # fmt: skip
        self._rng = np.random.default_rng(seed)
        if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise InputError("--gui needs a display (none here: no DISPLAY); use --record run.gif to watch headless")
        self._client = pb.connect(pb.GUI if gui else pb.DIRECT)
        c = self._client
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        pb.setTimeStep(self.dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(
            numSolverIterations=self.SOLVER_ITERATIONS, deterministicOverlappingPairs=1, physicsClientId=c
        )
        # the ground pitched about y: +slope rises ahead of the robot (which walks along +x)
        self._tilt = pb.getQuaternionFromEuler([0.0, -ground_slope_rad, 0.0])
        self._tilt_R = pb.getMatrixFromQuaternion(self._tilt)  # row-major: ground plane axes -> world
        self.ground: dict[tuple[int, int], int] = {}  # the ground's tiles by their index in its plane
        self._tile: tuple[int, int] | None = None  # the tile whose neighbours were laid last
        self.plane = self._lay_tile(0, 0)
        q0 = np.zeros(robot.N_JOINTS) if initial_q is None else np.asarray(initial_q, dtype=float)
        foot_r, _ = robot.joints_to_polar(q0[0::2], q0[1::2])
        z0 = float(np.max(foot_r)) + self.spec.foot_radius_m + 0.005
        if on_stand:  # the body held 40 cm up, legs free: how a robot is calibrated
            z0 = 0.4
        self.body = pb.loadURDF(str(URDF_PATH), [0, 0, z0], [0, 0, 0, 1], useFixedBase=on_stand, physicsClientId=c)
        if payload_kg and not on_stand:  # (a fixed base given mass is a free one: PyBullet lets it fall)
            mass = pb.getDynamicsInfo(self.body, -1, physicsClientId=c)[0]
            pb.changeDynamics(self.body, -1, mass=mass + payload_kg, physicsClientId=c)
        names = {
            pb.getJointInfo(self.body, i, physicsClientId=c)[1].decode(): i
            for i in range(pb.getNumJoints(self.body, physicsClientId=c))
        }
        self.joint_ids = [names[j] for j in robot.JOINTS]
        self.foot_ids = [names[f"{leg}_foot_fixed"] for leg in robot.LEGS]
        if self.spec.foot_friction != StochSpec.foot_friction:  # the URDF holds the default
            for foot in self.foot_ids:
                pb.changeDynamics(self.body, foot, lateralFriction=self.spec.foot_friction, physicsClientId=c)
        self.reset_joints(q0)
        # PyBullet's default velocity motors would fight the servo model: switch them off
        pb.setJointMotorControlArray(
            self.body, self.joint_ids, pb.VELOCITY_CONTROL, forces=[0.0] * robot.N_JOINTS, physicsClientId=c
        )
        self._target = q0.copy()
        self._enabled = True
        self._t = 0.0
        self._steps = 0
        self._v_prev = np.zeros(3)
        self._accel_world = np.zeros(3)
        self.last_torque = np.zeros(robot.N_JOINTS)
        self.energy_j = 0.0
        self._push: tuple[np.ndarray, int] | None = None
        self._recorder = None
        if record is not None:
            from sim_backend.recorder import GifRecorder

            self._recorder = GifRecorder(self, record)

    def set_servos(self, servo: ServoModel, latency_s=None, servo_offset_rad=None) -> None:
        """The servos: their model, latency and offset per joint (identification re-simulates one robot with
        many)."""
        self.servo = servo
        # per joint: substeps between a pulse and the servo answering it (a profile's latency; 0: at once), a
        # fraction between two substeps' pulses (identification fits the latency as a smooth parameter)
        delays = [max(0.0, round(float(s) / self.dt, 9)) for s in latency_s] if latency_s is not None else []
        self._delays = delays if any(delays) else []
        self._split = [(math.floor(d), d - math.floor(d)) for d in self._delays]
        self._sent: collections.deque[list[float]] = collections.deque(
            maxlen=2 + math.floor(max(self._delays, default=0.0))
        )
        # a servo that goes δ from where its pulse says (a profile's offset): the encoder reads where it went
        self.servo_offset = None if servo_offset_rad is None or not np.any(servo_offset_rad) else np.asarray(
            servo_offset_rad, dtype=float)  # fmt: skip

    def reset_joints(self, q) -> None:
        """Every joint to ``q`` (true angles), at rest."""
        for j, qj in zip(self.joint_ids, q, strict=True):
            pb.resetJointState(self.body, j, float(qj), 0.0, physicsClientId=self._client)

    def mark_points(self, points) -> None:
        """A red post at each ground point (x, y), for a recording to show (a course's waypoints): visual only,
        nothing collides with it."""
        c = self._client
        for x, y in points:
            post = pb.createVisualShape(pb.GEOM_CYLINDER, radius=0.02, length=0.3, rgbaColor=[0.85, 0.15, 0.1, 1],
                                        physicsClientId=c)  # fmt: skip
            pb.createMultiBody(baseMass=0, baseVisualShapeIndex=post, basePosition=[x, y, 0.15], physicsClientId=c)

    def label_recording(self, label) -> None:
        """What the recording's captions say the robot is doing (a callable returning a short text)."""
        if self._recorder is not None:
            self._recorder.label = label

    # ------------------------------------------------------------------------------------------ physics

    def _lay_tile(self, i: int, j: int) -> int:
        R, c = self._tilt_R, self._client
        x, y = i * GROUND_TILE_M, j * GROUND_TILE_M
        at = [R[0] * x + R[1] * y, R[3] * x + R[4] * y, R[6] * x + R[7] * y]
        tile = self.ground[i, j] = pb.loadURDF("plane.urdf", at, self._tilt, physicsClientId=c)
        pb.changeDynamics(tile, -1, lateralFriction=1.0, physicsClientId=c)
        return tile

    def _extend_ground(self) -> None:
        """Lay the eight tiles around the robot's before it nears that tile's edge: the ground goes on for as long
        as a run does. Within GROUND_TILE_M / 2 - GROUND_AHEAD_M of the start there is one tile, as there always
        was (another body in the world is another broadphase pair: the physics would not repeat to the bit)."""
        (px, py, pz), _ = pb.getBasePositionAndOrientation(self.body, physicsClientId=self._client)
        R = self._tilt_R
        x, y = R[0] * px + R[3] * py + R[6] * pz, R[1] * px + R[4] * py + R[7] * pz  # in the ground's plane
        i, j = round(x / GROUND_TILE_M), round(y / GROUND_TILE_M)
        edge = 0.5 * GROUND_TILE_M - GROUND_AHEAD_M
        if (i, j) != self._tile and (abs(x - i * GROUND_TILE_M) > edge or abs(y - j * GROUND_TILE_M) > edge):
            self._tile = i, j
            for a in (i - 1, i, i + 1):
                for b in (j - 1, j, j + 1):
                    if (a, b) not in self.ground:
                        self._lay_tile(a, b)

    def _joint_states(self) -> tuple[np.ndarray, np.ndarray]:
        states = pb.getJointStates(self.body, self.joint_ids, physicsClientId=self._client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def _apply_push(self) -> None:
        force, steps = self._push
        pos, _ = pb.getBasePositionAndOrientation(self.body, physicsClientId=self._client)
        pb.applyExternalForce(self.body, -1, force.tolist(), pos, pb.WORLD_FRAME, physicsClientId=self._client)
        self._push = (force, steps - 1) if steps > 1 else None

    def write(self, command: Command) -> None:
        self._target = np.asarray(command.q, dtype=float) + self.calibration_error
        if self.servo_offset is not None:
            self._target = self._target + self.servo_offset
        self._enabled = bool(command.enabled)
        target = self._target.tolist()
        c, body, ids, dt = self._client, self.body, self.joint_ids, self.dt
        energy = 0.0
        for _ in range(self.substeps):
            states = pb.getJointStates(body, ids, physicsClientId=c)
            q = [s[0] for s in states]
            qd = [s[1] for s in states]
            answered = self._answered(target) if self._delays else target
            tau = self.servo.torque(answered, q, qd) if self._enabled else [-0.02 * v for v in qd]  # limp: drag
            pb.setJointMotorControlArray(body, ids, pb.TORQUE_CONTROL, forces=tau, physicsClientId=c)
            if self._push is not None:
                self._apply_push()
            pb.stepSimulation(physicsClientId=c)
            energy += sum(abs(t * v) for t, v in zip(tau, qd, strict=True))
        self.energy_j += energy * dt
        self.last_torque = np.array(tau)
        self._extend_ground()
        self._steps += 1
        self._t = self._steps * self.period
        v = np.array(pb.getBaseVelocity(self.body, physicsClientId=c)[0])
        self._accel_world = (v - self._v_prev) / self.period
        self._v_prev = v

    def _answered(self, target: list[float]) -> list[float]:
        """The pulse each servo is answering this substep: the one sent its latency ago (the oldest kept, at
        first); a latency between two substeps answers between their pulses."""
        sent = self._sent
        sent.append(target)
        last = len(sent) - 1
        out = []
        for j, (d, a) in enumerate(self._split):
            newer = sent[max(0, last - d)][j]
            out.append(newer + a * (sent[max(0, last - d - 1)][j] - newer) if a else newer)
        return out

    def after_tick(self) -> None:
        """Outside the loop's timed part: a frame for the recording (rendering is not what the robot pays)."""
        if self._recorder is not None:
            self._recorder.tick()

    # ------------------------------------------------------------------------------------------ sensors

    def true_joint_angles(self) -> np.ndarray:
        return self._joint_states()[0]

    def joint_velocities(self) -> np.ndarray:
        return self._joint_states()[1]

    def read(self) -> State:
        q = self.true_joint_angles() - self.calibration_error
        if self.encoder_noise_rad:
            q = q + self._rng.normal(0.0, self.encoder_noise_rad, q.shape)
        if self.encoder_counts:
            step = 2.0 * math.pi / self.encoder_counts
            q = np.round(q / step) * step
        return State(t=self._t, q=q, q_valid=np.ones(robot.N_JOINTS, bool), imu=self.imu())

    def imu(self) -> ImuSample:
        c = self._client
        _, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        _, omega = pb.getBaseVelocity(self.body, physicsClientId=c)
        R = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)  # body -> world
        specific_force = self._accel_world + np.array([0.0, 0.0, GRAVITY])
        return ImuSample(
            quaternion=quat_xyzw_to_wxyz(orn),
            gyro=R.T @ np.array(omega),
            accel=R.T @ specific_force,
        )

    def ground_truth(self) -> GroundTruth:
        c = self._client
        pos, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        vel, _ = pb.getBaseVelocity(self.body, physicsClientId=c)
        R = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        yaw = math.atan2(R[1, 0], R[0, 0])
        return GroundTruth(position=np.array(pos), yaw=yaw, up_z=float(R[2, 2]), velocity=np.array(vel))

    def feet_in_contact(self) -> np.ndarray:
        """Per leg: is its foot touching the ground now."""
        c = self._client
        tiles = list(self.ground.values())
        return np.array([any(pb.getContactPoints(self.body, t, linkIndexA=f, physicsClientId=c) for t in tiles)
                         for f in self.foot_ids])  # fmt: skip

    def foot_slip_velocities(self) -> np.ndarray:
        """(4, 3) world velocity of the lowest point of each foot sphere: zero when it rolls without slipping."""
        states = pb.getLinkStates(self.body, self.foot_ids, computeLinkVelocity=1, physicsClientId=self._client)
        lever = np.array([0.0, 0.0, -self.spec.foot_radius_m])
        return np.array([np.add(s[6], np.cross(s[7], lever)) for s in states])

    def reset_base(self, position, yaw: float = 0.0) -> None:
        pb.resetBasePositionAndOrientation(
            self.body, position, pb.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=self._client
        )

    def push(self, force_world, duration_s: float) -> None:
        """Shove the base: apply a world-frame force at its centre during the next ``duration_s`` of physics."""
        self._push = (np.asarray(force_world, dtype=float), max(1, round(duration_s / self.dt)))

    @property
    def time(self) -> float:
        """Simulated time (s) since the start."""
        return self._t

    @property
    def client(self) -> int | None:
        return self._client

    def close(self) -> None:
        if self._recorder is not None:
            recorder, self._recorder = self._recorder, None
            path = recorder.save()
            if path is not None:
                log.info("recording written to %s", path.resolve())
        if self._client is not None:
            client, self._client = self._client, None
            pb.disconnect(physicsClientId=client)
