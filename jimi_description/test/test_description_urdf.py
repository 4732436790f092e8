"""The URDF export reloads in Pinocchio with the same kinematics and dynamics as build_model."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from jimi_description.model import build_model
from jimi_description.params import load_robot
from jimi_description.urdf import to_urdf, write_urdf


@pytest.mark.parametrize('name', ['design', 'as_built'])
def test_urdf_reloaded_in_pinocchio_has_the_same_mass_matrix_gravity_and_foot(name):
    robot = load_robot(name)
    ref = build_model(robot)
    model = pin.buildModelFromXML(to_urdf(robot))
    model.gravity = ref.model.gravity
    assert model.nq == ref.model.nq == 5
    d_ref, d = ref.model.createData(), model.createData()
    foot = model.getFrameId('foot')
    rng = np.random.default_rng(21)
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, 5)
        v = rng.uniform(-2.0, 2.0, 5)
        M_ref = pin.crba(ref.model, d_ref, q)
        M = pin.crba(model, d, q)
        np.testing.assert_allclose(np.triu(M), np.triu(M_ref), atol=1e-10)
        np.testing.assert_allclose(
            pin.nonLinearEffects(model, d, q, v),
            pin.nonLinearEffects(ref.model, d_ref, q, v),
            atol=1e-9,
        )
        pin.framesForwardKinematics(model, d, q)
        pin.framesForwardKinematics(ref.model, d_ref, q)
        np.testing.assert_allclose(
            d.oMf[foot].translation, d_ref.oMf[ref.foot_frame].translation, atol=1e-12
        )
    assert sum(i.mass for i in model.inertias) == pytest.approx(robot.total_mass)


def test_urdf_is_well_formed_and_written(tmp_path):
    robot = load_robot('design')
    path = write_urdf(robot, tmp_path / 'jimi.urdf')
    root = ET.parse(path).getroot()
    assert root.tag == 'robot' and root.get('name') == 'jimi_design'
    joints = {j.get('name'): j.get('type') for j in root.iter('joint')}
    assert joints['hip'] == joints['knee'] == 'revolute'
    assert {link.get('name') for link in root.iter('link')} >= {'body', 'thigh', 'shank', 'foot'}
