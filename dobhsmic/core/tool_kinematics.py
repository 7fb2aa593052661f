"""Tool-frame kinematics on a private Pinocchio data: the workspace of the IK's iterations."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

Array = NDArray[np.float64]


class ToolKinematics:
    """Tool-frame kinematics on a private ``pin.Data`` (the IK's workspace).

    :meth:`update` runs the joint Jacobians and the tool placement at ``q``; until the next
    update :attr:`placement` (a live view of the tool placement in the private data) and
    :meth:`jacobian` refer to that ``q``, which :attr:`q_list` records.

    Attributes:
        placement: ``base_T_tool`` as a ``pin.SE3`` view that follows every update.
        q_list: Joint positions of the last update as a list, or None when unknown.
    """

    def __init__(self, model: pin.Model, frame_id: int) -> None:
        self._model = model
        self._data = model.createData()
        self._fid = frame_id
        self.placement: pin.SE3 = self._data.oMf[frame_id]
        self.q_list: list[float] | None = None

    def update(self, q: Array, q_list: list[float]) -> None:
        """Kinematics at ``q`` (``q_list`` is ``q.tolist()``, kept for cheap comparisons)."""
        pin.computeJointJacobians(self._model, self._data, q)
        pin.updateFramePlacement(self._model, self._data, self._fid)
        self.q_list = q_list

    def jacobian(self) -> Array:
        """LOCAL tool Jacobian (6, n) at the last :meth:`update`."""
        return np.asarray(pin.getFrameJacobian(self._model, self._data, self._fid, pin.LOCAL))

    def jacobian_at(self, q: Array) -> Array:
        """LOCAL tool Jacobian (6, n) at ``q`` (forgets the last update's ``q``)."""
        self.q_list = None
        return np.asarray(pin.computeFrameJacobian(self._model, self._data, q, self._fid,
                                                   pin.LOCAL))
