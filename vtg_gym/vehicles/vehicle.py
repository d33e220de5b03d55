"""A physical vehicle in a PyBullet world: wheel motors and steering hinges, driven by
(steer, throttle, brake).

Actuation (applied once per control step, held through the physics substeps):

* steering: the two front hinges are position-controlled to Ackermann angles for the bicycle-model
  angle ``steer * max_steer``, at most ``steer_rate_deg_s`` fast;
* throttle: the rear wheels' motors are velocity-controlled towards top speed with a torque limit of
  ``throttle * mass * max_accel * r / 2`` each (equal torques: an open differential);
* brake: when ``brake > 0`` all four wheels are velocity-controlled to 0 with a torque limit of
  ``brake * mass * max_brake * r / 4`` each; brake wins over throttle;
* coasting (no throttle, no brake): rolling resistance of ``coast_decel_m_s2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vtg_gym.bullet import pybullet as p

from vtg_gym.geometry import yaw_to_quaternion
from vtg_gym.vehicles.spec import VehicleSpec
from vtg_gym.vehicles.urdf import urdf_path

GRAVITY = 9.81
SPAWN_HEIGHT_M = 0.02
TYRE_FRICTION = 1.1
# Tyre contact compliance: a spring-damper per wheel (N/m and N s/m per kg of vehicle), which shares the
# load between the four wheels as a suspension would (a rigid four-point support is indeterminate).
TYRE_STIFFNESS_PER_KG = 150.0
TYRE_DAMPING_PER_KG = 12.0


@dataclass(frozen=True)
class VehicleState:
    """Vehicle state in the world frame. ``position`` is the vehicle origin: the centre of the
    wheelbase on the ground (not the centre of mass)."""

    position: np.ndarray  # x, y, z [m]
    rotation: np.ndarray  # 3x3 body-to-world rotation
    yaw: float  # [rad]
    speed: float  # forward speed [m/s] (negative when reversing)
    velocity: np.ndarray  # world-frame linear velocity x, y, z [m/s]
    yaw_rate: float  # [rad/s]
    roll: float
    pitch: float


class Vehicle:
    def __init__(self, client: int, spec: VehicleSpec, xy: np.ndarray, yaw: float):
        self.client = client
        self.spec = spec
        self.body = p.loadURDF(str(urdf_path(spec)), basePosition=[xy[0], xy[1], SPAWN_HEIGHT_M],
                               baseOrientation=yaw_to_quaternion(yaw), flags=p.URDF_USE_INERTIA_FROM_FILE,
                               physicsClientId=client)
        names = {p.getJointInfo(self.body, j, physicsClientId=client)[1].decode(): j
                 for j in range(p.getNumJoints(self.body, physicsClientId=client))}
        self.rear = [names["left_rear_wheel_joint"], names["right_rear_wheel_joint"]]
        self.front = [names["left_front_wheel_joint"], names["right_front_wheel_joint"]]
        self.hinges = [names["left_steering_hinge_joint"], names["right_steering_hinge_joint"]]
        self.wheels = self.rear + self.front
        for link in self.wheels:
            # (pybullet 3.2.7 silently drops a changeDynamics call that mixes maxJointVelocity with
            # these arguments: keep them in separate calls.)
            p.changeDynamics(self.body, link, lateralFriction=TYRE_FRICTION, rollingFriction=0.0,
                             spinningFriction=0.0, contactStiffness=TYRE_STIFFNESS_PER_KG * spec.mass_kg,
                             contactDamping=TYRE_DAMPING_PER_KG * spec.mass_kg, physicsClientId=client)
            p.changeDynamics(self.body, link, maxJointVelocity=1000.0, physicsClientId=client)
        for link in [-1] + self.hinges:
            p.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
        r = spec.wheel_radius_m
        self._drive_torque = spec.mass_kg * spec.max_accel_m_s2 * r / 2
        self._brake_torque = spec.mass_kg * spec.max_brake_m_s2 * r / 4
        self._coast_torque = spec.mass_kg * spec.coast_decel_m_s2 * r / 4
        self._top_wheel_speed = spec.top_speed_m_s / r
        self._steer_rate = np.radians(spec.steer_rate_deg_s)
        self._com_offset = np.asarray(p.getDynamicsInfo(self.body, -1, physicsClientId=client)[3])
        self.steer_angle = 0.0  # current bicycle-model steering angle [rad]
        self.apply_control(0.0, 0.0, 1.0, dt=0.0)

    def reset(self, xy: np.ndarray, yaw: float) -> None:
        """Place the vehicle at rest (only between episodes: during one, it moves by physics alone)."""
        c = self.client
        # PyBullet places a multibody's base by its centre of mass, loadURDF by its link origin.
        rot = np.asarray(p.getMatrixFromQuaternion(yaw_to_quaternion(yaw))).reshape(3, 3)
        com = np.array([xy[0], xy[1], SPAWN_HEIGHT_M]) + rot @ self._com_offset
        p.resetBasePositionAndOrientation(self.body, com.tolist(), yaw_to_quaternion(yaw), physicsClientId=c)
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for j in self.wheels + self.hinges:
            p.resetJointState(self.body, j, 0.0, 0.0, physicsClientId=c)
        self.steer_angle = 0.0
        self.apply_control(0.0, 0.0, 1.0, dt=0.0)

    def apply_control(self, steer: float, throttle: float, brake: float, dt: float) -> None:
        """Set motors for the next ``dt`` seconds. Inputs must already be in range (steer -1..1, others 0..1)."""
        c, spec = self.client, self.spec
        target = steer * spec.max_steer_rad
        max_change = self._steer_rate * dt if dt > 0 else abs(target - self.steer_angle)
        self.steer_angle += float(np.clip(target - self.steer_angle, -max_change, max_change))
        left, right = self._ackermann(self.steer_angle)
        for j, angle in zip(self.hinges, (left, right)):
            p.setJointMotorControl2(self.body, j, p.POSITION_CONTROL, targetPosition=angle,
                                    force=spec.mass_kg * 2.0, maxVelocity=self._steer_rate * 1.5, physicsClientId=c)
        if brake > 0.0:
            for j in self.wheels:
                p.setJointMotorControl2(self.body, j, p.VELOCITY_CONTROL, targetVelocity=0.0,
                                        force=brake * self._brake_torque + self._coast_torque, physicsClientId=c)
            return
        for j in self.rear:
            if throttle > 0.0:
                p.setJointMotorControl2(self.body, j, p.VELOCITY_CONTROL, targetVelocity=self._top_wheel_speed,
                                        force=throttle * self._drive_torque, physicsClientId=c)
            else:
                p.setJointMotorControl2(self.body, j, p.VELOCITY_CONTROL, targetVelocity=0.0,
                                        force=self._coast_torque, physicsClientId=c)
        for j in self.front:
            p.setJointMotorControl2(self.body, j, p.VELOCITY_CONTROL, targetVelocity=0.0,
                                    force=self._coast_torque, physicsClientId=c)

    def _ackermann(self, delta: float) -> tuple[float, float]:
        """Left and right hinge angles for bicycle angle ``delta`` (left turn positive)."""
        if abs(delta) < 1e-4:
            return delta, delta
        radius = self.spec.wheelbase_m / np.tan(delta)  # signed, positive to the left
        half = self.spec.track_m / 2
        left = float(np.arctan(self.spec.wheelbase_m / (radius - half)))
        right = float(np.arctan(self.spec.wheelbase_m / (radius + half)))
        return left, right

    def state(self) -> VehicleState:
        c = self.client
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        lin, ang = p.getBaseVelocity(self.body, physicsClientId=c)
        roll, pitch, yaw = p.getEulerFromQuaternion(orn)
        rot = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        origin = np.asarray(pos) - rot @ self._com_offset
        lin = np.asarray(lin)
        forward = np.array([np.cos(yaw), np.sin(yaw)])
        return VehicleState(origin, rot, float(yaw), float(lin[:2] @ forward), lin, float(ang[2]),
                            float(roll), float(pitch))
