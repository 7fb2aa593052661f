"""The force-sensing tool of paper Fig. 2 mounted on any arm's flange, as URDF links.

An arm description from a vendor (a UR5, a Franka Panda) ends at a flange; the project's
tool (an F/T sensor housing, the sensor's measuring frame, a flange shaft with a spherical
tip) is appended as three fixed links so that one URDF carries the whole chain for both
Pinocchio (the nominal model) and MuJoCo (the simulated robot):

``<flange link>`` --fixed, identity--> ``<ft_sensor>_housing`` (housing mass, a cylinder from
the flange face to the measuring plane) --fixed, z = sensor_frame_offset_m, yaw =
sensor_yaw_deg--> ``<ft_sensor>`` (shaft mass, a cylinder of length D') --fixed,
z = shaft_length_m, yaw back--> ``<tool frame>`` (the tip: Z out of the tool, X/Y parallel to
the flange). The geometry and masses are the RB03A1-like arm's tool
(``config/robot/rb03a1_like.yaml``, eq. 12 with theta' = 120 deg, D' = 0.126 m).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any
import xml.etree.ElementTree as ET

from dobhsmic.core.errors import ConfigError, ModelError, as_float, check_keys, require


@dataclass(frozen=True)
class ToolMount:
    """An F/T sensor and flange shaft appended to ``flange_link``.

    Attributes:
        flange_link: URDF link the tool is bolted to.
        ft_sensor_frame: Name of the sensor measuring frame (a new link).
        tool_frame: Name of the tool tip frame (a new link); must not exist in the URDF.
        housing_mass_kg: Sensor housing mass.
        housing_radius_m: Housing radius.
        sensor_frame_offset_m: Flange face to measuring plane, along flange Z.
        sensor_yaw_deg: Rotation of the sensor frame about flange Z.
        shaft_mass_kg: Flange shaft mass (carried by the sensor).
        shaft_radius_m: Shaft radius.
        shaft_length_m: Measuring plane to tool tip (D').
        tip_radius_m: Radius of the spherical tip (its lowest point is the tool origin).
    """

    flange_link: str
    ft_sensor_frame: str = 'ft_sensor'
    tool_frame: str = 'tool0'
    housing_mass_kg: float = 0.30
    housing_radius_m: float = 0.035
    sensor_frame_offset_m: float = 0.02
    sensor_yaw_deg: float = -120.0
    shaft_mass_kg: float = 0.15
    shaft_radius_m: float = 0.010
    shaft_length_m: float = 0.126
    tip_radius_m: float = 0.012

    def __post_init__(self) -> None:
        for name in ('housing_mass_kg', 'housing_radius_m', 'sensor_frame_offset_m',
                     'shaft_mass_kg', 'shaft_radius_m', 'shaft_length_m', 'tip_radius_m'):
            as_float(f'tool_mount.{name}', getattr(self, name), positive=True)
        as_float('tool_mount.sensor_yaw_deg', self.sensor_yaw_deg)
        require(self.tip_radius_m < self.shaft_length_m, ConfigError,
                f'tool_mount.tip_radius_m: expected < shaft_length_m ({self.shaft_length_m}),'
                f' got {self.tip_radius_m}')
        names = {self.flange_link, self.ft_sensor_frame, self.tool_frame, self.housing_link}
        require(len(names) == 4, ConfigError,
                'tool_mount: expected distinct flange, sensor and tool frame names, got '
                f'{self.flange_link!r}, {self.ft_sensor_frame!r}, {self.tool_frame!r}')

    @property
    def housing_link(self) -> str:
        """Name of the housing link (``<ft_sensor_frame>_housing``)."""
        return f'{self.ft_sensor_frame}_housing'

    def _mounted(self, root: ET.Element, links: set[str | None]) -> bool:
        """The tool's links are all there, chained tool -> sensor -> housing -> flange."""
        names = (self.tool_frame, self.ft_sensor_frame, self.housing_link)
        if not all(n in links for n in names):
            return False
        parent = _parents(root)
        chain = [parent.get(self.tool_frame), parent.get(self.ft_sensor_frame),
                 parent.get(self.housing_link)]
        return chain == [self.ft_sensor_frame, self.housing_link, self.flange_link]

    @property
    def mass_kg(self) -> float:
        """Total tool mass (housing + shaft)."""
        return self.housing_mass_kg + self.shaft_mass_kg

    @classmethod
    def from_mapping(cls, raw: dict[str, Any]) -> ToolMount:
        """Build from the ``tool_mount`` section of an arm YAML.

        Raises:
            ConfigError: On unknown keys or invalid values.
        """
        require(isinstance(raw, dict), ConfigError,
                f'tool_mount: expected a mapping, got {raw!r}')
        check_keys('tool_mount', raw, cls.__dataclass_fields__)
        require('flange_link' in raw, ConfigError,
                'tool_mount: expected key flange_link, got none')
        values: dict[str, Any] = {
            k: (str(v) if k in ('flange_link', 'ft_sensor_frame', 'tool_frame')
                else as_float(f'tool_mount.{k}', v)) for k, v in raw.items()}
        return cls(**values)

    def urdf_links(self) -> str:
        """The three links and joints of the tool as URDF text."""
        yaw = math.radians(self.sensor_yaw_deg)
        off, length = self.sensor_frame_offset_m, self.shaft_length_m
        return '\n'.join([
            f'  <link name="{self.housing_link}">',
            _cylinder_inertial(self.housing_mass_kg, self.housing_radius_m, off),
            '  </link>',
            f'  <joint name="{self.housing_link}_joint" type="fixed">',
            f'    <parent link="{self.flange_link}"/><child link="{self.housing_link}"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/>', '  </joint>',
            f'  <link name="{self.ft_sensor_frame}">',
            _cylinder_inertial(self.shaft_mass_kg, self.shaft_radius_m, length),
            '  </link>',
            f'  <joint name="{self.ft_sensor_frame}_joint" type="fixed">',
            f'    <parent link="{self.housing_link}"/><child link="{self.ft_sensor_frame}"/>',
            f'    <origin xyz="0 0 {off!r}" rpy="0 0 {yaw!r}"/>', '  </joint>',
            f'  <link name="{self.tool_frame}"/>',
            f'  <joint name="{self.tool_frame}_joint" type="fixed">',
            f'    <parent link="{self.ft_sensor_frame}"/><child link="{self.tool_frame}"/>',
            f'    <origin xyz="0 0 {length!r}" rpy="0 0 {-yaw!r}"/>', '  </joint>'])

    def attach(self, urdf_xml: str) -> str:
        """Return ``urdf_xml`` with the tool appended to :attr:`flange_link`.

        A URDF that carries the tool already (all three links, the tool frame's parent chain
        reaching the flange: e.g. the simulator's nominal model on ``/robot_description``) is
        returned unchanged.

        Raises:
            ModelError: When the flange link is missing or only some tool links exist.
        """
        try:
            root = ET.fromstring(urdf_xml)
        except ET.ParseError as exc:
            raise ModelError(f'URDF: expected well-formed XML, got {exc}') from exc
        links = {link.get('name') for link in root.iter('link')}
        if self._mounted(root, links):
            return urdf_xml
        require(self.flange_link in links, ModelError,
                f'tool_mount.flange_link: expected a link of the URDF, got '
                f'{self.flange_link!r} (links: {sorted(str(x) for x in links)})')
        clash = sorted({self.housing_link, self.ft_sensor_frame, self.tool_frame} & links)
        require(not clash, ModelError,
                f'tool_mount: expected new link names, got {clash} already in the URDF '
                '(choose other ft_sensor_frame / tool_frame names)')
        end = urdf_xml.rstrip().rfind('</robot>')
        require(end >= 0, ModelError, 'URDF: expected a closing </robot>, got none')
        return urdf_xml[:end] + self.urdf_links() + '\n</robot>\n'


def _parents(root: ET.Element) -> dict[str, str]:
    out = {}
    for joint in root.findall('joint'):
        parent, child = joint.find('parent'), joint.find('child')
        if parent is not None and child is not None:
            out[str(child.get('link'))] = str(parent.get('link'))
    return out


def _cylinder_inertial(mass_kg: float, radius_m: float, length_m: float) -> str:
    """Solid cylinder along Z from the frame origin to ``length_m``, as a URDF inertial."""
    axial = 0.5 * mass_kg * radius_m ** 2
    radial = mass_kg * (3.0 * radius_m ** 2 + length_m ** 2) / 12.0
    return (f'    <inertial><origin xyz="0 0 {length_m / 2.0!r}" rpy="0 0 0"/>'
            f'<mass value="{mass_kg!r}"/><inertia ixx="{radial!r}" ixy="0" ixz="0" '
            f'iyy="{radial!r}" iyz="0" izz="{axial!r}"/></inertial>')
