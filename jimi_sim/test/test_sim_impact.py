"""Touch-down: root-found time, impact map (3.43), friction cone check (3.4.7)."""

import math

import numpy as np
import pinocchio as pin
import pytest

from jimi_description.model import build_model, thesis_to_model
from jimi_description.params import load_robot
from jimi_sim.physics import ContactEvent, EventKind, SimConfig, SimState, Simulator
from jimi_sim.physics.contact import foot_jacobian, impact_map


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


def _translating_state(robot, foot_z, vx, vz, posture=(0.3, -0.3, -0.12)):
    """Every point moves with (vx, vz): the foot follows z0 + vz t - g t^2 / 2 exactly."""
    q = thesis_to_model(*posture, 0.0, foot_z, robot)
    return SimState(q=tuple(q), v=(vx, vz, 0.0, 0.0, 0.0), contact='flight')


@pytest.mark.parametrize(
    ('foot_z', 'vx', 'vz'), [(0.2, 0.0, 0.0), (0.123, 0.7, 0.9), (0.05, -0.3, -1.2)]
)
def test_touchdown_time_matches_the_ballistic_solution(robot, foot_z, vx, vz):
    sim = Simulator(robot, SimConfig(dt=1e-3, joint_friction=False))
    sim.reset(_translating_state(robot, foot_z, vx, vz))
    g = robot.plane_gravity
    t_analytic = (vz + math.sqrt(vz**2 + 2 * g * foot_z)) / g
    while not sim.events:
        sim.step({'hip': 0.0, 'knee': 0.0})
    touchdown = sim.events[0]
    assert touchdown.kind == EventKind.TOUCHDOWN
    assert abs(touchdown.t - t_analytic) < 1e-10
    assert touchdown.foot_x == pytest.approx(vx * t_analytic, abs=1e-9)


def test_impact_map_stops_the_foot_and_never_adds_energy(robot):
    jm = build_model(robot)
    data = jm.new_data()
    rng = np.random.default_rng(42)
    ls, lt = robot.shank.length, robot.thigh.length
    for _ in range(200):
        q = np.concatenate([[0.0, 0.8], rng.uniform(-1.2, 1.2, 3)])
        v = rng.uniform(-4.0, 4.0, 5)
        J = foot_jacobian(q, ls, lt)
        v_plus, impulse = impact_map(jm.model, data, q, v, J)
        np.testing.assert_allclose(J @ v_plus, 0.0, atol=1e-12)
        M = pin.crba(jm.model, data, q)
        ke_minus, ke_plus = 0.5 * v @ M @ v, 0.5 * v_plus @ M @ v_plus
        assert ke_plus <= ke_minus + 1e-12
        # (3.43) written out with a dense inverse: the same velocity.
        Minv = np.linalg.inv(M)
        expected = v - Minv @ J.T @ np.linalg.inv(J @ Minv @ J.T) @ J @ v
        np.testing.assert_allclose(v_plus, expected, atol=1e-10)
        # The impulse changes the momentum of the whole robot: M dv = J^T impulse.
        np.testing.assert_allclose(M @ (v_plus - v), J.T @ impulse, atol=1e-10)


def test_jacobian_matches_finite_differences_of_the_foot(robot):
    jm = build_model(robot)
    data = jm.new_data()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-1, 1, 5)
        J = foot_jacobian(q, robot.shank.length, robot.thigh.length)

        def foot(qq):
            pin.framesForwardKinematics(jm.model, data, qq)
            p = data.oMf[jm.foot_frame].translation
            return np.array([p[0], p[2]])

        fd = np.column_stack([(foot(q + 1e-7 * e) - foot(q - 1e-7 * e)) / 2e-7 for e in np.eye(5)])
        np.testing.assert_allclose(J, fd, atol=1e-7)


def test_vertical_drop_impulse_is_inside_the_cone_and_loss_is_positive(robot):
    sim = Simulator(robot, SimConfig())
    sim.reset(_translating_state(robot, 0.2, 0.0, 0.0))
    while not sim.events:
        sim.step({'hip': 0.0, 'knee': 0.0})
    td = sim.events[0]
    assert td.kind == EventKind.TOUCHDOWN
    assert td.impulse_z > 0.0 and td.friction_ratio < 1.0
    assert td.energy_loss > 0.0
    assert not any(e.kind == EventKind.FRICTION_VIOLATION for e in sim.events)


def test_impulse_outside_the_cone_is_reported_and_optionally_slides(robot):
    # Skidding in fast and low: the horizontal impulse needed to stop the foot exceeds mu.
    state = _translating_state(robot, 0.002, 4.0, -0.05, posture=(0.0, 0.0, 0.0))
    sim = Simulator(robot, SimConfig())
    sim.reset(state)
    while not sim.events:
        sim.step({'hip': 0.0, 'knee': 0.0})
    kinds = [e.kind for e in sim.events]
    assert EventKind.FRICTION_VIOLATION in kinds and EventKind.TOUCHDOWN in kinds
    violation = next(e for e in sim.events if e.kind == EventKind.FRICTION_VIOLATION)
    assert violation.friction_ratio > 1.0
    assert violation.impulse_z > 0.0
    # With slip simulated the foot keeps sliding forward instead of stopping.
    slip = Simulator(robot, SimConfig(friction_slip=True))
    slip.reset(state)
    while not slip.events:
        slip.step({'hip': 0.0, 'knee': 0.0})
    assert EventKind.SLIP_START in [e.kind for e in slip.events]
    td = next(e for e in slip.events if e.kind == EventKind.TOUCHDOWN)
    assert abs(td.impulse_x) == pytest.approx(robot.ground.friction * td.impulse_z, rel=1e-9)
    assert slip.foot_velocity()[0] > 0.1
    assert slip.foot_velocity()[1] >= -1e-9  # the normal velocity was stopped, not reversed
    assert slip.foot_position()[1] >= -1e-9


def test_a_slide_is_one_slip_episode_as_long_and_as_far_as_the_foot_went(robot):
    """physics.slips pairs the impact's SLIP_START with the event that ends the slide, and its
    distance is the foot's travel along the ground meanwhile (the knee pushes the landed foot
    down, so it slides a while before it lifts or sticks)."""
    state = _translating_state(robot, 0.002, 4.0, -0.05, posture=(0.0, 0.0, 0.0))
    sim = Simulator(robot, SimConfig(friction_slip=True))
    sim.reset(state)
    push_down = {'hip': 0.0, 'knee': 10.0}  # [N m]

    def ended() -> list[ContactEvent]:
        return [e for e in sim.events if e.kind in (EventKind.SLIP_STOP, EventKind.LIFTOFF)]

    while not ended() and sim.t < 1.0:
        sim.step(push_down)
    start = next(e for e in sim.events if e.kind == EventKind.SLIP_START)
    assert start.detail == 'impact'
    end = ended()[0]
    episode = sim.slips[0]
    assert episode.ended_by == ('stick' if end.kind == EventKind.SLIP_STOP else 'liftoff')
    assert episode.start == start.t
    assert episode.duration == pytest.approx(end.t - start.t, abs=1e-12)
    assert episode.distance == pytest.approx(abs(end.foot_x - start.foot_x), abs=1e-12)
    assert episode.duration > 5e-3 and episode.distance > 1e-2  # [s], [m]: it slid
    assert episode.normal_force == 0.0  # begun by the impact, not by a stance force


def test_slip_episodes_pair_each_start_with_its_end_and_keep_an_open_one():
    from jimi_sim.physics import slip_episodes

    def event(kind, t, x, fz=0.0, detail=''):
        return ContactEvent(kind, t, x, 0.0, 1.0, fz, detail=detail)

    events = [
        event(EventKind.TOUCHDOWN, 0.0, 0.0),
        event(EventKind.SLIP_START, 0.1, 0.00, fz=8.0),
        event(EventKind.LIFTOFF, 0.102, 0.003),
        event(EventKind.TOUCHDOWN, 0.4, 0.5),
        event(EventKind.SLIP_START, 0.4, 0.5, detail='impact'),
        event(EventKind.SLIP_STOP, 0.43, 0.49),
        event(EventKind.SLIP_START, 0.6, 0.49, fz=20.0),
    ]
    first, second, third = slip_episodes(events)
    assert (first.ended_by, first.normal_force) == ('liftoff', 8.0)
    assert first.duration == pytest.approx(0.002) and first.distance == pytest.approx(0.003)
    assert (second.ended_by, second.normal_force) == ('stick', 0.0)
    assert second.distance == pytest.approx(0.01)
    assert (third.ended_by, third.duration, third.distance) == ('open', 0.0, 0.0)
