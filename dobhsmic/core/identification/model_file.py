"""The identified-model file: friction law, inertial parameters and ripple of one arm.

A YAML file (``format: dobhsmic_identified_model``, ``version: 1``) with

* ``robot``, ``joint_names``: the model it belongs to (checked on load into a model);
* ``friction``: the selected law per joint (:class:`FrictionLaw` parameters), the law name
  per joint (``stribeck`` or ``eq2``), standard errors, and the eq. 2 fit of the same data
  (``friction_eq2``, the paper's baseline);
* ``inertial``: the base parameters (readable combinations, values, standard errors) and
  the corrected full parameters (ten per body in Pinocchio's order, then the armatures);
* ``ripple``: ``a sin(w q) + b cos(w q)`` per joint, its order per motor revolution and the
  amplitude's standard error; ``effort_noise_std_nm``: the effort signal's noise per joint;
* ``info``: how it was obtained (settings, durations, residuals, condition number).

:meth:`IdentifiedModel.dynamics` writes the corrected inertial parameters into a copy of a
:class:`RobotDynamics` (same kinematics, limits and frames), which the observer and the
controller use like any other model; :attr:`IdentifiedModel.friction` and
:attr:`IdentifiedModel.ripple` give the joint-friction and effort-ripple terms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
import yaml

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, ModelError, require
from dobhsmic.core.identification.base_parameters import (
    parameter_names,
    with_full_parameters,
)
from dobhsmic.core.identification.friction_law import FrictionLaw
from dobhsmic.core.identification.ripple import RippleModel
from dobhsmic.core.paths import read_yaml

Array = NDArray[np.float64]

FORMAT = 'dobhsmic_identified_model'
VERSION = 1


@dataclass(frozen=True, eq=False)
class IdentifiedModel:
    """Everything the identification found about one arm (module docstring).

    Attributes:
        robot: Model name the file belongs to.
        joint_names: Joint order of every vector.
        friction: Selected friction law per joint.
        friction_laws: ``'stribeck'`` or ``'eq2'`` per joint.
        friction_std: Standard errors per parameter name, per joint.
        friction_eq2: The eq. 2 fit of the same sweeps (the paper's law).
        ripple: Effort ripple per joint.
        ripple_order: Ripple order per motor revolution per joint (0: none).
        ripple_amplitude_std_nm: Standard error of each ripple amplitude, N m.
        base_names: Readable base-parameter combinations.
        base_values: Identified base parameters.
        base_std: Their standard errors.
        parameters: Corrected full inertial parameters (10 per body, then armatures).
        info: Provenance and quality figures.
        effort_noise_std_nm: Standard deviation of the effort signal's noise per joint
            (empty: not measured), N m.
    """

    robot: str
    joint_names: tuple[str, ...]
    friction: FrictionLaw
    friction_laws: tuple[str, ...]
    friction_std: dict[str, list[float]]
    friction_eq2: FrictionLaw
    ripple: RippleModel
    ripple_order: tuple[int, ...]
    ripple_amplitude_std_nm: tuple[float, ...]
    base_names: tuple[str, ...]
    base_values: Array
    base_std: Array
    parameters: Array
    info: dict[str, Any] = field(default_factory=dict)
    effort_noise_std_nm: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        require(self.friction.n == n and self.friction_eq2.n == n
                and self.ripple.cycles_per_rad.size == n and len(self.friction_laws) == n,
                ConfigError, f'identified model: expected friction and ripple for {n} joints, '
                f'got {self.friction.n}, {self.friction_eq2.n}, {self.ripple.cycles_per_rad.size}')
        require(np.size(self.parameters) == 11 * n, ConfigError,
                f'identified model: expected {11 * n} inertial parameters, got '
                f'{np.size(self.parameters)}')
        require(len(self.base_names) == np.size(self.base_values) == np.size(self.base_std),
                ConfigError, 'identified model: expected one value and one std per base '
                f'parameter, got {len(self.base_names)}, {np.size(self.base_values)}, '
                f'{np.size(self.base_std)}')

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def dynamics(self, nominal: RobotDynamics) -> RobotDynamics:
        """A copy of ``nominal`` with the identified inertial parameters.

        Args:
            nominal: The model the identification started from (same joints).

        Returns:
            New dynamics; kinematics, limits, frames and reduction ratios unchanged.

        Raises:
            ModelError: When the joints differ.
        """
        require(tuple(nominal.joint_names) == self.joint_names, ModelError,
                f'identified model: expected joints {list(self.joint_names)}, got '
                f'{list(nominal.joint_names)}')
        return with_full_parameters(nominal, self.parameters)

    def to_mapping(self) -> dict[str, Any]:
        """Plain mapping of the file."""
        return {
            'format': FORMAT, 'version': VERSION, 'robot': self.robot,
            'joint_names': list(self.joint_names),
            'friction': {'law': list(self.friction_laws), **self.friction.to_mapping(),
                         'std': {k: list(v) for k, v in self.friction_std.items()}},
            'friction_eq2': self.friction_eq2.to_mapping(),
            'ripple': {**self.ripple.to_mapping(), 'order': list(self.ripple_order),
                       'amplitude_std_nm': list(self.ripple_amplitude_std_nm)},
            'effort_noise_std_nm': list(self.effort_noise_std_nm),
            'inertial': {'base_names': list(self.base_names),
                         'base_values': np.asarray(self.base_values).tolist(),
                         'base_std': np.asarray(self.base_std).tolist(),
                         'parameter_names': list(parameter_names(self.joint_names)),
                         'parameters': np.asarray(self.parameters).tolist()},
            'info': _plain(self.info)}

    def save(self, path: str | Path) -> Path:
        """Write the YAML file (parent directories are created)."""
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(yaml.safe_dump(self.to_mapping(), sort_keys=False, width=100),
                       encoding='utf-8')
        return out

    @classmethod
    def load(cls, path: str | Path) -> IdentifiedModel:
        """Read a file written by :meth:`save`.

        Raises:
            ConfigError: On an unreadable file, another format or version, or bad values.
        """
        return cls.from_mapping(read_yaml(path, 'identified model'))

    @classmethod
    def from_mapping(cls, raw: Any) -> IdentifiedModel:
        """Inverse of :meth:`to_mapping` (validated)."""
        require(isinstance(raw, dict) and raw.get('format') == FORMAT, ConfigError,
                f'identified model: expected format {FORMAT!r}, got '
                f'{raw.get("format") if isinstance(raw, dict) else type(raw).__name__!r}')
        require(raw.get('version') == VERSION, ConfigError,
                f'identified model: expected version {VERSION}, got {raw.get("version")!r}')
        try:
            fr = dict(raw['friction'])
            laws = tuple(str(x) for x in fr.pop('law'))
            std = {str(k): [float(x) for x in v] for k, v in fr.pop('std').items()}
            rip = dict(raw['ripple'])
            order = tuple(int(x) for x in rip.pop('order'))
            amp_std = tuple(float(x) for x in rip.pop('amplitude_std_nm'))
            inertial = raw['inertial']
            return cls(str(raw['robot']), tuple(str(j) for j in raw['joint_names']),
                       FrictionLaw.from_mapping(fr), laws, std,
                       FrictionLaw.from_mapping(raw['friction_eq2']),
                       RippleModel.from_mapping(rip), order, amp_std,
                       tuple(str(s) for s in inertial['base_names']),
                       np.asarray(inertial['base_values'], dtype=np.float64),
                       np.asarray(inertial['base_std'], dtype=np.float64),
                       np.asarray(inertial['parameters'], dtype=np.float64),
                       dict(raw.get('info') or {}),
                       tuple(float(x) for x in raw.get('effort_noise_std_nm') or ()))
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f'identified model: expected the keys of version {VERSION}, '
                              f'got an error reading {exc!r}') from exc


def _plain(value: Any) -> Any:
    """``value`` with numpy types turned into YAML-safe Python ones."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value

