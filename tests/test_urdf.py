"""The project URDF: loads in Pinocchio and PyBullet, and both agree on mass and centre of mass."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest

from steadystep.kinematics.urdf_checks import check_link_inertias
from steadystep.urdf import BIPED_URDF


@pytest.fixture(scope="module")
def bullet():
    client = p.connect(p.DIRECT)
    body = p.loadURDF(str(BIPED_URDF), flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
    yield client, body
    p.disconnect(client)


def test_pinocchio_builds_a_free_flyer_model(biped):
    assert biped.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert (biped.model.nq, biped.model.nv) == (7 + 12, 6 + 12)


def test_every_link_has_positive_mass_and_physical_inertia():
    root = ET.parse(BIPED_URDF).getroot()
    masses = check_link_inertias(root, BIPED_URDF, strict=True)  # raises on the first bad link
    assert len(masses) == len(root.findall("link"))
    for link in root.findall("link"):
        inertia = link.find("inertial/inertia")
        m = {k: float(inertia.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        matrix = np.array(
            [[m["ixx"], m["ixy"], m["ixz"]], [m["ixy"], m["iyy"], m["iyz"]], [m["ixz"], m["iyz"], m["izz"]]]
        )
        eig = np.linalg.eigvalsh(matrix)
        name = link.get("name")
        assert masses[name] > 0, name
        assert eig[0] > 0, name
        assert eig[0] + eig[1] >= eig[2] * (1 - 1e-9), name


def _pybullet_joint_ids(client, body) -> dict[str, int]:
    return {
        p.getJointInfo(body, i, physicsClientId=client)[1].decode(): i
        for i in range(p.getNumJoints(body, physicsClientId=client))
    }


def test_pybullet_and_pinocchio_agree_on_total_mass(bullet, biped):
    client, body = bullet
    links = range(-1, p.getNumJoints(body, physicsClientId=client))
    total = sum(p.getDynamicsInfo(body, i, physicsClientId=client)[0] for i in links)
    assert total == pytest.approx(biped.mass, abs=1e-6)
    assert total == pytest.approx(sum(biped.link_masses.values()), abs=1e-6)


def test_pybullet_and_pinocchio_agree_on_the_com(bullet, biped):
    client, body = bullet
    ids = _pybullet_joint_ids(client, body)
    rng = np.random.default_rng(7)
    lower, upper = biped.model.lowerPositionLimit[7:], biped.model.upperPositionLimit[7:]
    # PyBullet's base pose is the base link's inertial frame; convert to the URDF link frame.
    local_pos, local_orn = p.getDynamicsInfo(body, -1, physicsClientId=client)[3:5]
    for _ in range(20):
        angles = rng.uniform(lower, upper)
        inertial_pos = rng.uniform(-0.5, 0.5, 3)
        inertial_orn = pin.Quaternion(pin.exp3(rng.normal(size=3) * 0.3)).coeffs()  # x, y, z, w
        p.resetBasePositionAndOrientation(body, inertial_pos, inertial_orn, physicsClientId=client)
        for name, angle in zip(biped.joint_names, angles, strict=True):
            p.resetJointState(body, ids[name], angle, physicsClientId=client)
        masses, positions = [], []
        base_pos, base_orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
        masses.append(p.getDynamicsInfo(body, -1, physicsClientId=client)[0])
        positions.append(base_pos)
        for i in ids.values():
            state = p.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=client)
            masses.append(p.getDynamicsInfo(body, i, physicsClientId=client)[0])
            positions.append(state[0])  # linkWorldPosition: the link's centre of mass
        com_bullet = np.average(np.array(positions), axis=0, weights=masses)
        inv_pos, inv_orn = p.invertTransform(local_pos, local_orn)
        link_pos, link_orn = p.multiplyTransforms(base_pos, base_orn, inv_pos, inv_orn)
        q = biped.q_from_joints(link_pos, link_orn, angles)
        np.testing.assert_allclose(biped.com(q), com_bullet, atol=1e-6)
