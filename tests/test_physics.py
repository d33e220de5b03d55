"""Physics sanity: top speed, turning circle, braking, and a lamp post that stops the car."""

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.vehicles.spec import VEHICLES
from vtg_gym.vehicles.vehicle import Vehicle

DT, SUBSTEPS = 1 / 15, 16


@pytest.fixture
def plane():
    c = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=c)
    p.setTimeStep(DT / SUBSTEPS, physicsClientId=c)
    ground = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
    p.changeDynamics(ground, -1, lateralFriction=1.0, physicsClientId=c)
    yield c
    p.disconnect(c)


def drive(c, vehicle, seconds, control):
    for _ in range(int(round(seconds / DT))):
        vehicle.apply_control(*control(vehicle.state()), DT)
        for _ in range(SUBSTEPS):
            p.stepSimulation(physicsClientId=c)
    return vehicle.state()


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_full_throttle_reaches_top_speed_and_accelerates_as_specified(plane, name):
    spec = VEHICLES[name]
    v = Vehicle(plane, spec, np.zeros(2), 0.0)
    s = drive(plane, v, 2.0, lambda st: (0.0, 1.0, 0.0))
    assert 0.7 * spec.max_accel_m_s2 <= s.speed / 2.0 <= 1.05 * spec.max_accel_m_s2
    s = drive(plane, v, 40.0, lambda st: (0.0, 1.0, 0.0))
    assert s.speed == pytest.approx(spec.top_speed_m_s, rel=0.05)
    assert abs(s.position[1]) < 2.0, "a straight full-throttle run must stay straight"


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_full_steer_circle_matches_turning_radius(plane, name):
    spec = VEHICLES[name]
    v = Vehicle(plane, spec, np.zeros(2), 0.0)
    drive(plane, v, 6.0, lambda st: (1.0, float(np.clip(0.5 * (2.0 - st.speed), 0, 1)), 0.0))
    rear = []
    for _ in range(int(8.0 / DT)):
        st = drive(plane, v, DT, lambda st: (1.0, float(np.clip(0.5 * (2.0 - st.speed), 0, 1)), 0.0))
        rear.append(st.position[:2] - spec.wheelbase_m / 2 * np.array([np.cos(st.yaw), np.sin(st.yaw)]))
    rear = np.array(rear)
    # Least-squares circle fit: x^2 + y^2 + D x + E y + F = 0.
    A = np.c_[rear, np.ones(len(rear))]
    D, E, F = np.linalg.lstsq(A, -(rear ** 2).sum(1), rcond=None)[0]
    radius = np.sqrt(D * D / 4 + E * E / 4 - F)
    assert radius == pytest.approx(spec.turning_radius_m, rel=0.03)  # measured within 0.1%


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_positive_steer_turns_left_with_a_positive_yaw_rate(plane, name):
    v = Vehicle(plane, VEHICLES[name], np.zeros(2), 0.0)  # facing +x: left is +y
    s = drive(plane, v, 3.0, lambda st: (0.5, float(np.clip(0.5 * (3.0 - st.speed), 0, 1)), 0.0))
    assert s.yaw_rate > 0.1 and s.yaw > 0.2 and s.position[1] > 0.5
    v2 = Vehicle(plane, VEHICLES[name], np.array([0.0, -40.0]), 0.0)
    s = drive(plane, v2, 3.0, lambda st: (-0.5, float(np.clip(0.5 * (3.0 - st.speed), 0, 1)), 0.0))
    assert s.yaw_rate < -0.1 and s.yaw < -0.2 and s.position[1] < -40.5


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_braking_stops_the_vehicle(plane, name):
    spec = VEHICLES[name]
    v = Vehicle(plane, spec, np.zeros(2), 0.0)
    s = drive(plane, v, 6.0, lambda st: (0.0, 1.0, 0.0))
    assert s.speed > 10.0
    v0, x0, t = s.speed, s.position[0], 0.0
    while s.speed > 0.05 and t < 3 * v0 / spec.max_brake_m_s2:
        s = drive(plane, v, DT, lambda st: (0.0, 0.0, 1.0))
        t += DT
    assert abs(s.speed) < 0.05
    # full brake decelerates at the specified rate (measured within 3%): stop time and distance
    assert v0 / t == pytest.approx(spec.max_brake_m_s2, rel=0.1)
    assert s.position[0] - x0 == pytest.approx(v0 ** 2 / (2 * spec.max_brake_m_s2), rel=0.1)


def test_motorcycle_differs_from_car_as_in_the_paper():
    car, moto = VEHICLES["car"], VEHICLES["motorcycle"]
    assert moto.length_m < car.length_m and moto.mass_kg < car.mass_kg
    assert moto.turning_radius_m < car.turning_radius_m
    assert moto.max_steer_deg != car.max_steer_deg
    assert moto.max_accel_m_s2 > car.max_accel_m_s2


def test_driving_into_a_lamp_post_is_a_static_collision():
    env = gym.make("vtg_gym/Drive-v0")
    try:
        env.reset(seed=0)
        base = env.unwrapped
        st = base.privileged().ego
        fwd = np.array([np.cos(st.yaw), np.sin(st.yaw)])
        lamps = [np.array(q.position) for q in base.town.props if q.kind == "lamp"]
        ahead = [q for q in lamps if 8.0 < (q - st.position[:2]) @ fwd < 40.0]
        target = min(ahead, key=lambda q: abs((q - st.position[:2]) @ np.array([-fwd[1], fwd[0]])))
        for _ in range(200):
            st = base.privileged().ego
            rel = target - st.position[:2]
            err = np.arctan2(rel[1], rel[0]) - st.yaw
            err = (err + np.pi) % (2 * np.pi) - np.pi
            _, _, term, trunc, info = env.step(np.array([np.clip(2.0 * err, -1, 1), 0.6, 0.0], np.float32))
            if term or trunc:
                break
        assert term and info["collision"] == "static" and info["outcome"] == "collision"
        assert np.linalg.norm(info["position"][:2] - target) < 4.0
    finally:
        env.close()
