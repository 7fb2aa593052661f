"""Joints picked by name from any ``sensor_msgs/JointState``-like message.

ros2_control's ``joint_state_broadcaster`` publishes every joint of the hardware (an arm
plus, e.g., a gripper's fingers) in the order of its configuration, which need not be the
model's. :class:`JointStateMap` picks the model's joints by name: any order, extra joints
ignored, a missing joint raises :class:`MissingJointError` naming it. The index array is
cached per name list, so a steady stream costs one tuple comparison per message.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, InputError, require

Array = NDArray[np.float64]


class MissingJointError(InputError):
    """A message lacks joints the model needs (the message names the missing joints)."""


class JointStateMap:
    """Maps message joint order to model joint order by name.

    Attributes:
        joint_names: The model's joints, in model order.
        n: Their number.
    """

    def __init__(self, joint_names: Sequence[str]) -> None:
        """Create the map for the model's joint names.

        Raises:
            ConfigError: On an empty list or duplicate names.
        """
        names = tuple(str(n) for n in joint_names)
        require(len(names) > 0, ConfigError, 'joint_names: expected at least one, got none')
        require(len(set(names)) == len(names), ConfigError,
                f'joint_names: expected unique names, got {list(names)}')
        self.joint_names: tuple[str, ...] = names
        self.n = len(names)
        self._cached_names: tuple[str, ...] | None = None
        self._cached_index: NDArray[np.intp] = np.arange(self.n)
        self._identity = False

    def indices(self, message_names: Sequence[str]) -> NDArray[np.intp]:
        """Positions in the message of the model's joints (model order).

        Args:
            message_names: ``JointState.name`` of a message.

        Returns:
            Integer array ``idx`` (n,) with ``message_names[idx[i]] == joint_names[i]``.

        Raises:
            MissingJointError: When a model joint is absent; duplicates in the message are
                rejected as :class:`InputError`.
        """
        names = tuple(message_names)
        if names == self._cached_names:
            return self._cached_index
        position = {}
        for i, name in enumerate(names):
            if name in position:
                raise InputError(f'joint names: expected unique names, got {name!r} twice')
            position[name] = i
        missing = [n for n in self.joint_names if n not in position]
        if missing:
            raise MissingJointError(
                f'joint names: expected {list(self.joint_names)} (any order, extras '
                f'ignored), got {list(names)}; missing {missing}')
        index = np.array([position[n] for n in self.joint_names], dtype=np.intp)
        self._cached_names = names
        self._cached_index = index
        self._identity = names == self.joint_names
        return index

    def pick(self, message_names: Sequence[str], values: Sequence[float] | Array,
             field: str = 'position') -> Array:
        """The model's joint values from one message field.

        Args:
            message_names: ``JointState.name``.
            values: One field of the message (``position``, ``velocity`` or ``effort``),
                the same length as ``message_names``.
            field: Field name for the error message.

        Returns:
            float64 array (n,) in model order.

        Raises:
            MissingJointError: A model joint is absent.
            InputError: The field's length differs from the names'.
        """
        index = self.indices(message_names)
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape != (len(message_names),):
            raise InputError(f'{field}: expected {len(message_names)} values (one per name), '
                             f'got {arr.shape[0] if arr.ndim == 1 else arr.shape}')
        if self._identity and arr.shape == (self.n,):
            return arr.copy()
        return np.ascontiguousarray(arr[index])
