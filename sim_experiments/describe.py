"""``dobhsmic describe``: a summary of the shipped robot model, true and nominal."""

from __future__ import annotations

import math

import numpy as np

from dobhsmic.core import description
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.paths import share_file


def describe_robot(profile: str = 'paper_like') -> str:
    """Return a human-readable summary of the robot model (true and nominal).

    Args:
        profile: Profile whose nominal model is summarised beside the true one.

    Returns:
        The summary text.
    """
    spec = description.load_spec()
    nominal = description.nominal_spec(spec,
                                       description.load_profile_perturbation(profile))
    lines = [f'robot: {spec.name}',
             f'total mass: {spec.total_mass_kg:.2f} kg true, {nominal.total_mass_kg:.2f} kg '
             f'nominal ({profile}); base {spec.base_mass_kg:.2f} kg, tool '
             f'{spec.tool.mass_kg:.3f} kg true / {nominal.tool.mass_kg:.3f} kg nominal']
    rows = ['link      mass true  mass nominal']
    for link, nom in zip(spec.links, nominal.links):
        rows.append(f'{link.name:8s} {link.mass_kg:9.3f} {nom.mass_kg:13.3f}')
    lines.extend(rows)
    lines.append('joint     range (deg)          max speed (deg/s)  reduction  armature '
                 '(kg m^2)  max torque (N m)')
    armature = spec.armature_kg_m2
    for i in range(6):
        lines.append(
            f'joint_{i + 1}  [{math.degrees(spec.lower_rad[i]):7.1f}, '
            f'{math.degrees(spec.upper_rad[i]):7.1f}]  '
            f'{math.degrees(spec.max_speed_rad_s[i]):17.1f}'
            f'  {spec.reduction_ratio[i]:9.4f}  {float(armature[i]):17.5f}'
            f'  {spec.max_torque_nm[i]:16.1f}')
    wrist_m, flange_m = _reach_m()
    lines.append(f'reach: wrist centre {wrist_m * 1000:.1f} mm, flange {flange_m * 1000:.1f}'
                 ' mm from the joint-1 axis (sampled over the joint ranges)')
    lines.append(f'tool: F/T sensor {spec.tool.housing_mass_kg:.3f} kg, flange shaft '
                 f"{spec.tool.shaft_mass_kg:.3f} kg, D' = {spec.tool.shaft_length_m:.3f} m")
    return '\n'.join(lines)


def _reach_m(samples: int = 4000) -> tuple[float, float]:
    """Largest distance of the wrist centre and the flange from the joint-1 axis, m.

    Sampled uniformly (seed 0) over the joint ranges of the true model, clipped to +/- pi.
    """
    dyn = RobotDynamics.from_urdf(share_file('description/rb03a1_like.urdf'))
    rng = np.random.default_rng(0)
    lower = np.maximum(dyn.lower_rad, -math.pi)
    upper = np.minimum(dyn.upper_rad, math.pi)
    best = [0.0, 0.0]
    for _ in range(samples):
        poses = dyn.frame_poses(rng.uniform(lower, upper), ('link_5', 'flange'))
        for j, pose in enumerate(poses):
            best[j] = max(best[j], float(np.hypot(pose[0, 3], pose[1, 3])))
    return best[0], best[1]
