import numpy as np
import pinocchio as pin
import pytest

from jimi_description.errors import DescriptionError
from jimi_description.hyposea import (
    SpringTable,
    joint_angle,
    rotor_angle,
    spring_energy,
    spring_stiffness,
    spring_torque,
)
from jimi_description.model import (
    build_model,
    model_to_thesis,
    thesis_to_model,
    thesis_velocity_map,
)
from jimi_description.params import load_robot, robot_from_dict


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


def test_shipped_descriptions_load_and_masses_match_the_thesis():
    design = load_robot('design')
    built = load_robot('as_built')
    assert design.total_mass == pytest.approx(0.8 + 2.5 + 7.4)  # Table 3.1
    assert built.total_mass == pytest.approx(10.9)  # chapter 8, with battery and laptop
    assert set(design.actuators) == {'hip', 'knee'}


def test_spring_energy_derivative_is_the_torque_and_torque_derivative_the_stiffness(robot):
    p = robot.actuators['knee']
    th = np.linspace(-1.8, 1.8, 37)
    h = 1e-6
    d_energy = (spring_energy(th + h, p) - spring_energy(th - h, p)) / (2 * h)
    np.testing.assert_allclose(d_energy, spring_torque(th, p), rtol=1e-6, atol=1e-6)
    d_torque = (spring_torque(th + h, p) - spring_torque(th - h, p)) / (2 * h)
    np.testing.assert_allclose(d_torque, spring_stiffness(th, p), rtol=1e-6, atol=1e-5)
    assert spring_energy(0.0, p) == 0.0
    # Incremental stiffness at zero deflection is 2 K_e l_p r (4.10): ~75 N m/rad for v2 (4.8.1).
    assert spring_stiffness(0.0, p) == pytest.approx(2 * p.K_e * p.l_p * p.r)


def test_spring_table_inverts_the_torque_curve(robot):
    p = robot.actuators['hip']
    table = SpringTable(p)
    th = np.linspace(-1.5, 1.5, 11)
    np.testing.assert_allclose(table.deflection(spring_torque(th, p)), th, atol=1e-4)


def test_spring_table_refuses_a_non_monotone_range(robot):
    with pytest.raises(ValueError, match='not monotone'):
        SpringTable(robot.actuators['hip'], theta_max=2.5)


def test_rotor_and_joint_angle_are_inverse(robot):
    p = robot.actuators['knee']
    rng = np.random.default_rng(1)
    th_j, th_e = rng.uniform(-2, 2, 10), rng.uniform(-1, 1, 10)
    np.testing.assert_allclose(joint_angle(rotor_angle(th_j, th_e, p), th_e, p), th_j)


def test_model_kinematics_match_the_thesis_coordinates(robot):
    jm = build_model(robot)
    data = jm.new_data()
    rng = np.random.default_rng(7)
    assert sum(i.mass for i in jm.model.inertias) == pytest.approx(robot.total_mass)
    for _ in range(20):
        th = np.array([*rng.uniform(-1.0, 1.0, 3), *rng.uniform(-1.0, 1.0, 2)])
        q = thesis_to_model(*th, params=robot)
        np.testing.assert_allclose(model_to_thesis(q, robot), th, atol=1e-12)
        pin.framesForwardKinematics(jm.model, data, q)
        foot = data.oMf[jm.foot_frame].translation
        np.testing.assert_allclose([foot[0], foot[2]], th[3:], atol=1e-12)
        # The shank CoM sits a_s from the foot along (-sin th_s, cos th_s) (Fig 3.1).
        pin.centerOfMass(jm.model, data, q)
        s = robot.shank
        expected_shank_com = th[3:] + s.a * np.array([-np.sin(th[0]), np.cos(th[0])])
        shank_com = data.oMf[jm.model.getFrameId('shank_com')].translation
        np.testing.assert_allclose([shank_com[0], shank_com[2]], expected_shank_com, atol=1e-12)


def test_thesis_velocity_map_matches_finite_differences(robot):
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = np.array([*rng.uniform(-1, 1, 2), *rng.uniform(-1, 1, 3)])
        T = thesis_velocity_map(robot, q)
        h = 1e-7
        fd = np.column_stack(
            [
                (model_to_thesis(q + h * e, robot) - model_to_thesis(q - h * e, robot)) / (2 * h)
                for e in np.eye(5)
            ]
        )
        np.testing.assert_allclose(T, fd, atol=1e-7)


def test_bad_descriptions_are_refused_with_the_key_and_range():
    raw = {
        'robot': {
            'name': 'x',
            'gravity': 9.81,
            'links': {
                'shank': {'mass': 0.8, 'inertia': 0.078, 'a': 0.21, 'b': 0.14},
                'thigh': {'mass': -2.5, 'inertia': 0.06, 'a': 0.18, 'b': 0.17},
                'body': {'mass': 7.4, 'inertia': 0.23, 'a': 0.19, 'b': 0.3},
            },
            'ground': {'friction': 0.8},
        }
    }
    with pytest.raises(DescriptionError, match=r'links\.thigh\.mass = -2\.5 is out of range'):
        robot_from_dict(raw)
    raw['robot']['links']['thigh']['mass'] = 2.5
    raw['robot']['links']['thigh']['colour'] = 'red'
    with pytest.raises(DescriptionError, match=r"unknown key\(s\) \['colour'\]"):
        robot_from_dict(raw)
    with pytest.raises(DescriptionError, match='unknown robot description'):
        load_robot('no_such_robot')


def test_the_as_built_planar_models_see_the_backboards_gravity_g_cos_theta_b():
    """The backboard leans by theta_B = pi/2 - acos(37/140) (7.2): every planar model of the
    as-built robot, Pinocchio's and the compiled one, has g cos(theta_B) as its gravity."""
    from jimi_description import planar

    built = load_robot('as_built')
    g_plane = 9.81 * np.cos(np.pi / 2 - np.arccos(37 / 140))
    assert built.plane_gravity == pytest.approx(g_plane, rel=1e-4)
    jimi = build_model(built)
    q = pin.neutral(jimi.model)
    gravity_force = pin.computeGeneralizedGravity(jimi.model, jimi.new_data(), q)
    assert gravity_force[1] == pytest.approx(built.total_mass * built.plane_gravity, rel=1e-12)
    fast = planar.Planar(built).evaluate(q, np.zeros(5))
    np.testing.assert_allclose(planar.block(fast, planar.O_NLE, 5), gravity_force, atol=1e-9)
    vertical = load_robot('design')
    assert vertical.plane_tilt == 0.0 and vertical.plane_gravity == vertical.gravity
    with pytest.raises(DescriptionError, match='plane_tilt'):
        robot_from_dict(
            {
                'robot': {
                    'name': 'x', 'gravity': 9.81, 'plane_tilt': 2.0,
                    'links': {n: {'mass': 1.0, 'inertia': 0.1, 'a': 0.2, 'b': 0.2}
                              for n in ('shank', 'thigh', 'body')},
                    'ground': {'friction': 0.8, 'stiffness': 1e4, 'damping': 1e3},
                }
            }
        )  # fmt: skip


def test_an_identified_actuator_yaml_is_merged_over_the_description(tmp_path):
    """`jimi sysid`'s YAML (params_file) overrides only the values it names, validated."""
    from jimi_description.params import actuator_summary

    base = load_robot('as_built')
    file = tmp_path / 'identified.yaml'
    file.write_text('actuators:\n  hip: {K_e: 12345.0, l_p: 0.0042}\n')
    merged = load_robot('as_built', file)
    hip, knee = merged.actuators['hip'], merged.actuators['knee']
    assert (hip.K_e, hip.l_p) == (12345.0, 0.0042)
    assert hip.R_m == base.actuators['hip'].R_m and knee == base.actuators['knee']
    assert (merged.shank, merged.thigh, merged.body) == (base.shank, base.thigh, base.body)
    assert 'K_e=12345 ' in actuator_summary(hip) and 'l_p=0.0042' in actuator_summary(hip)
    file.write_text('actuators:\n  hip: {K_e: -1.0}\n')
    with pytest.raises(DescriptionError, match='K_e'):
        load_robot('as_built', file)
    file.write_text('actuators:\n  ankle: {K_e: 100.0}\n')
    with pytest.raises(DescriptionError, match="actuator 'ankle' is not in the description"):
        load_robot('as_built', file)
    file.write_text('links: {}\n')
    with pytest.raises(DescriptionError, match='no "actuators:" mapping'):
        load_robot('as_built', file)
    with pytest.raises(DescriptionError, match=r'params_file .*missing\.yaml'):
        load_robot('as_built', tmp_path / 'missing.yaml')
