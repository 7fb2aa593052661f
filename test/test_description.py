"""The robot description: one source, two formats, RB03A1-like numbers (issue #2 item 3)."""

from __future__ import annotations

import math
from pathlib import Path
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize

from dobhsmic.core import description as desc
from dobhsmic.core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = {  # paper Table 1: range (deg), max speed (deg/s), reduction ratio
    'joint_1': ((-150, 150), 375, 81.075),
    'joint_2': ((-51, 144), 375, 80.9656),
    'joint_3': ((-131, 64), 419, 72.4678),
    'joint_4': ((-150, 150), 600, 51.0363),
    'joint_5': ((-120, 120), 600, 40.5047),
    'joint_6': ((-360, 360), 750, 39.7193),
}


@pytest.fixture(scope='module')
def spec() -> desc.RobotSpec:
    return desc.load_spec()


@pytest.fixture(scope='module')
def pin_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(ROOT / desc.DESCRIPTION_FILES['true_urdf']))


def test_shipped_files_are_generated_from_the_spec(tmp_path: Path) -> None:
    (tmp_path / 'config').symlink_to(ROOT / 'config')
    desc.write_description_files(tmp_path)
    for rel in desc.DESCRIPTION_FILES.values():
        assert (tmp_path / rel).read_text() == (ROOT / rel).read_text(), (
            f'{rel} is stale: run `make description`')


def test_reach_to_wrist_centre_is_562_mm(pin_model: pin.Model) -> None:
    data = pin_model.createData()
    wrist = pin_model.getFrameId('link_5')

    def negative_reach(q23: np.ndarray) -> float:
        q = np.zeros(6)
        q[1:3] = q23
        pin.framesForwardKinematics(pin_model, data, q)
        p = data.oMf[wrist].translation
        return -math.hypot(p[0], p[1])

    best = min((minimize(negative_reach, x0, method='Nelder-Mead',
                         options={'xatol': 1e-10, 'fatol': 1e-12, 'maxiter': 4000})
                for x0 in ([1.4, 0.0], [1.6, -0.2], [1.0, 0.3])), key=lambda r: r.fun)
    assert -best.fun == pytest.approx(0.562, abs=1e-3)


def test_joint_limits_speeds_and_ratios_equal_table_1(spec: desc.RobotSpec,
                                                      pin_model: pin.Model) -> None:
    urdf = ET.parse(ROOT / desc.DESCRIPTION_FILES['true_urdf']).getroot()
    ratios = {t.find('joint').get('name'): float(t.find('actuator/mechanicalReduction').text)
              for t in urdf.iter('transmission')}
    for i, name in enumerate(desc.JOINT_NAMES):
        (lo, hi), speed, ratio = TABLE1[name]
        jid = pin_model.getJointId(name)
        idx = pin_model.joints[jid].idx_q
        np.testing.assert_allclose(np.degrees(pin_model.lowerPositionLimit[idx]), lo, atol=1e-9)
        np.testing.assert_allclose(np.degrees(pin_model.upperPositionLimit[idx]), hi, atol=1e-9)
        np.testing.assert_allclose(np.degrees(pin_model.velocityLimit[idx]), speed, atol=1e-9)
        assert ratios[name] == pytest.approx(ratio, rel=1e-12)
        assert spec.reduction_ratio[i] == pytest.approx(ratio, rel=1e-12)


def test_mjcf_joint_ranges_and_armature_match_the_spec(spec: desc.RobotSpec) -> None:
    model = mujoco.MjModel.from_xml_path(str(ROOT / desc.DESCRIPTION_FILES['true_mjcf']))
    for i, name in enumerate(desc.JOINT_NAMES):
        jnt = model.joint(name)
        np.testing.assert_allclose(jnt.range, [spec.lower_rad[i], spec.upper_rad[i]],
                                   atol=1e-12)
        dof = int(jnt.dofadr[0])
        expected = spec.motor_inertia_kg_m2[i] * spec.reduction_ratio[i] ** 2
        assert model.dof_armature[dof] == pytest.approx(expected, rel=1e-12)
        assert expected > 1e-3  # reflected rotor inertia is not negligible on this arm


@pytest.mark.parametrize('variant', ['true_urdf', 'nominal_urdf'])
def test_every_inertia_is_physically_valid(variant: str) -> None:
    urdf = ET.parse(ROOT / desc.DESCRIPTION_FILES[variant]).getroot()
    count = 0
    for link in urdf.iter('link'):
        inertial = link.find('inertial')
        if inertial is None:
            continue
        a = {k: float(v) for k, v in inertial.find('inertia').attrib.items()}
        tensor = np.array([[a['ixx'], a['ixy'], a['ixz']], [a['ixy'], a['iyy'], a['iyz']],
                           [a['ixz'], a['iyz'], a['izz']]])
        principal = np.linalg.eigvalsh(tensor)
        assert float(inertial.find('mass').get('value')) > 0.0
        assert principal.min() > 0.0, link.get('name')
        for k in range(3):  # triangle inequality on the principal moments
            others = principal.sum() - principal[k]
            assert principal[k] <= others + 1e-12, link.get('name')
        count += 1
    assert count == 9  # base, six links, sensor housing, shaft


def test_total_mass_and_tool(spec: desc.RobotSpec) -> None:
    assert spec.total_mass_kg == pytest.approx(25.0, abs=3.0)
    assert spec.tool.mass_kg == pytest.approx(0.45, abs=1e-12)


def test_tool_frames_follow_the_contract(pin_model: pin.Model) -> None:
    data = pin_model.createData()
    q = np.array([0.3, 0.5, -0.4, 0.7, 1.1, -0.6])
    pin.framesForwardKinematics(pin_model, data, q)
    tool = data.oMf[pin_model.getFrameId('tool0')]
    sensor = data.oMf[pin_model.getFrameId('ft_sensor')]
    flange = data.oMf[pin_model.getFrameId('flange')]
    tool_T_sensor = tool.inverse() * sensor
    # D' = 0.126 m towards the robot along Z; X of the sensor at -120 deg (eq. 12).
    np.testing.assert_allclose(tool_T_sensor.translation, [0.0, 0.0, -0.126], atol=1e-12)
    theta = math.radians(120.0)
    expected = np.array([[math.cos(theta), math.sin(theta), 0.0],
                         [-math.sin(theta), math.cos(theta), 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(tool_T_sensor.rotation, expected, atol=1e-12)
    # tool0 axes are the flange axes, Z pointing out of the robot.
    np.testing.assert_allclose(tool.rotation, flange.rotation, atol=1e-12)
    wrist = data.oMf[pin_model.getFrameId('link_6')].translation
    out = tool.translation - wrist
    assert float(out @ tool.rotation[:, 2]) == pytest.approx(0.092 + 0.02 + 0.126, abs=1e-12)


def test_nominal_model_applies_the_profile_perturbation(spec: desc.RobotSpec) -> None:
    pert = desc.load_profile_perturbation('paper_like')
    nominal = desc.nominal_spec(spec, pert)
    scales = [n.mass_kg / t.mass_kg for n, t in zip(nominal.links, spec.links)]
    np.testing.assert_allclose(scales, [1.05, 0.95, 1.06, 0.94, 1.05, 0.95], rtol=1e-12)
    for n, t in zip(nominal.links, spec.links):
        shift = np.array(n.inertial().com_m) - np.array(t.inertial().com_m)
        assert np.linalg.norm(shift) == pytest.approx(0.005, abs=1e-12)
    assert nominal.tool.mass_kg == pytest.approx(0.42, abs=1e-12)
    np.testing.assert_array_equal(nominal.armature_kg_m2, spec.armature_kg_m2)
    ideal = desc.nominal_spec(spec, desc.load_profile_perturbation('ideal'))
    assert desc.generate_urdf(ideal) == desc.generate_urdf(spec)


def test_invalid_spec_is_rejected_with_a_reason(tmp_path: Path) -> None:
    bad = (ROOT / desc.DEFAULT_SPEC_FILE).read_text().replace('mass_kg: 5.2', 'mass_kg: -5.2')
    path = tmp_path / 'bad.yaml'
    path.write_text(bad)
    with pytest.raises(ConfigError, match='expected mass > 0'):
        desc.load_spec(path)
    with pytest.raises(ConfigError, match='expected an existing file'):
        desc.load_spec(tmp_path / 'missing.yaml')
