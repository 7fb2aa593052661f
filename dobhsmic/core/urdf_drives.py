"""Drive data a URDF can carry: transmissions, effort limits, joint friction.

* ``<transmission>``: ``<mechanicalReduction>`` (in ``<actuator>`` or at the top level, the
  ROS 1 and ROS 2 forms) and the project's ``<motorInertia>`` child of ``<actuator>`` (ROS
  transmission parsers ignore unknown children); the armature is ``J_m * N^2``.
* ``<limit effort>`` of each joint.
* ``<dynamics damping friction>``: URDF's viscous coefficient and (Coulomb) friction.

Absent entries come back as ``NaN`` so that a caller can tell "not in the URDF" from a value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ModelError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class UrdfDriveData:
    """Per-joint values read from a URDF, ``NaN`` where the URDF says nothing.

    Attributes:
        reduction_ratio: ``mechanicalReduction`` N.
        motor_inertia_kg_m2: ``motorInertia`` J_m (motor side).
        effort_limit_nm: ``<limit effort>``.
        viscous_nm_s_rad: ``<dynamics damping>``.
        coulomb_nm: ``<dynamics friction>``.
    """

    reduction_ratio: Array
    motor_inertia_kg_m2: Array
    effort_limit_nm: Array
    viscous_nm_s_rad: Array
    coulomb_nm: Array


def _number(element: ET.Element | None, attribute: str | None, what: str) -> float:
    if element is None:
        return float('nan')
    text = element.get(attribute) if attribute else element.text
    if text is None or not text.strip():
        return float('nan')
    try:
        return float(text)
    except ValueError as exc:
        raise ModelError(f'{what}: expected a number, got {text!r}') from exc


def read_urdf_drive_data(urdf_xml: str, joint_names: Sequence[str]) -> UrdfDriveData:
    """Read the module docstring's entries for ``joint_names`` (in that order).

    Args:
        urdf_xml: URDF text.
        joint_names: Joints to look up.

    Returns:
        The values, ``NaN`` where absent.

    Raises:
        ModelError: On malformed XML or non-numeric entries.
    """
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError as exc:
        raise ModelError(f'URDF: expected well-formed XML, got {exc}') from exc
    index = {name: i for i, name in enumerate(joint_names)}
    n = len(index)
    ratio, inertia, effort, viscous, coulomb = (np.full(n, np.nan) for _ in range(5))
    for joint in root.findall('joint'):
        i = index.get(str(joint.get('name')))
        if i is None:
            continue
        effort[i] = _number(joint.find('limit'), 'effort', f'{joint.get("name")} limit effort')
        dyn = joint.find('dynamics')
        viscous[i] = _number(dyn, 'damping', f'{joint.get("name")} dynamics damping')
        coulomb[i] = _number(dyn, 'friction', f'{joint.get("name")} dynamics friction')
    for trans in root.iter('transmission'):
        joint_el = trans.find('joint')
        i = index.get(str(joint_el.get('name'))) if joint_el is not None else None
        if i is None:
            continue
        actuator = trans.find('actuator')
        red = actuator.find('mechanicalReduction') if actuator is not None else None
        if red is None:
            red = trans.find('mechanicalReduction')
        what = f'transmission of {joint_names[i]}'
        ratio[i] = _number(red, None, what)
        inertia[i] = _number(actuator.find('motorInertia') if actuator is not None else None,
                             None, what)
    return UrdfDriveData(ratio, inertia, effort, viscous, coulomb)


def read_transmissions(urdf_path: str | Path,
                       joint_names: Sequence[str]) -> tuple[Array, Array]:
    """Reduction ratio N and motor inertia J_m per joint from a URDF file's transmissions.

    Args:
        urdf_path: URDF file.
        joint_names: Joints to look up, in order.

    Returns:
        ``(reduction_ratio, motor_inertia_kg_m2)`` arrays; joints without a transmission get
        ``N = 1`` and ``J_m = 0`` (kg m^2).

    Raises:
        ModelError: On an unreadable file, malformed XML or non-numeric entries.
    """
    try:
        text = Path(urdf_path).read_text(encoding='utf-8')
    except OSError as exc:
        raise ModelError(f'URDF: expected a readable file, got {str(urdf_path)!r}: {exc}') \
            from exc
    data = read_urdf_drive_data(text, joint_names)
    ratio, inertia = data.reduction_ratio, data.motor_inertia_kg_m2
    return np.where(np.isnan(ratio), 1.0, ratio), np.where(np.isnan(inertia), 0.0, inertia)

