"""Rigid-body dynamics of the arm on Pinocchio: the one owner of the model and its data.

Conventions (docs/ARCHITECTURE.md):

* ``M(q)`` includes the rotor inertia reflected through the gear, the armature
  ``J_m * N^2`` read from the URDF ``<transmission>`` elements (``motorInertia``,
  ``mechanicalReduction``) and written into the model's armature.
* ``C_r(q, dq)`` is Pinocchio's Coriolis matrix (``computeCoriolisMatrix``), built from the
  Christoffel symbols so that ``M_dot = C_r + C_r^T`` (eq. 4) and ``M_dot - 2 C_r`` is
  skew-symmetric (eq. 3).
* The Jacobian is the 6 x n Jacobian of ``tool0`` in Pinocchio's ``LOCAL`` frame: it maps
  ``dq`` to the twist ``[v; w]`` of ``tool0`` expressed in ``tool0``; ``J^-T tau`` is then the
  wrench about the ``tool0`` origin in ``tool0`` axes (eq. 11). Its damped inverse is
  :mod:`dobhsmic.core.jacobian_inverse`.

Ownership: :class:`RobotDynamics` holds the Pinocchio model and the one ``pin.Data`` its
methods run on; nothing else calls Pinocchio on them. Every method computes what it returns
from ``q`` (and ``dq``) alone and returns fresh arrays, so no result depends on which method
ran before. A second user that needs its own workspace (the IK iterations) gets a
:class:`ToolKinematics` with a private ``pin.Data`` from :meth:`RobotDynamics.tool_kinematics`.

Per cycle: :meth:`RobotDynamics.terms` is the one Pinocchio pass (CRBA, the Coriolis pass,
which also fills the joint Jacobians and their time variation, the tool placement and the
gravity pass, in that order); the observer reads its :class:`JointTerms`, the controller the
:class:`CartesianDynamics` built from them (:meth:`RobotDynamics.cartesian_from_terms`), so
one pass can later serve both.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from dobhsmic.core.chain_kinematics import SerialChain, serial_chain
from dobhsmic.core.description import JOINT_NAMES
from dobhsmic.core.errors import InputError, ModelError, check_vector
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.jacobian_inverse import JacobianInverse, invert_jacobian
from dobhsmic.core.terms import CartesianDynamics, JointTerms
from dobhsmic.core.tool_kinematics import ToolKinematics
from dobhsmic.core.urdf_drives import read_transmissions

Array = NDArray[np.float64]

DEFAULT_SINGULAR_VALUE_THRESHOLD = 0.02
"""Smallest singular value of ``J`` below which the inverse is damped (m/rad and 1/1 mixed)."""
DEFAULT_JACOBIAN_DAMPING = 1e-4
"""Maximum ``lambda^2`` added to ``J J^T`` at an exact singularity."""



class RobotDynamics:
    """Dynamics of a serial arm from a URDF (Pinocchio), tool frame ``tool0`` by default.

    Every method validates ``q`` and ``dq`` (shape (n,), finite) unless told the caller has,
    and raises :class:`InputError` otherwise. Not thread-safe (one ``pin.Data``).
    """

    def __init__(self, model: pin.Model, *, tool_frame: str = 'tool0',
                 joint_names: Sequence[str] = JOINT_NAMES,
                 reduction_ratio: ArrayLike | None = None,
                 singular_value_threshold: float = DEFAULT_SINGULAR_VALUE_THRESHOLD) -> None:
        """Wrap a Pinocchio model (armature must already be set in ``model.armature``).

        Args:
            model: Pinocchio model of a serial arm with ``len(joint_names)`` revolute joints.
            tool_frame: Frame used by ``pose`` / ``J`` when no frame is named.
            joint_names: Expected joint order (the model's order must match).
            reduction_ratio: Gear ratios N per joint (ones if omitted).
            singular_value_threshold: ``s_thr`` of the damped inverse (> 0).

        Raises:
            ModelError: When the model's joints, sizes or frames do not match.
        """
        names = tuple(joint_names)
        model_names = tuple(model.names[1:])
        if model_names != names or model.nq != len(names) or model.nv != len(names):
            raise ModelError(f'joints: expected {list(names)} (nq = nv = {len(names)}), got '
                             f'{list(model_names)} (nq={model.nq}, nv={model.nv})')
        if not model.existFrame(tool_frame):
            raise ModelError(f'tool frame: expected a frame named {tool_frame!r} in the model, '
                             f'got frames {[f.name for f in model.frames]}')
        if not singular_value_threshold > 0.0:
            raise ModelError('singular_value_threshold: expected a positive number, got '
                             f'{singular_value_threshold!r}')
        self._model = model
        self._data = model.createData()
        self.joint_names: tuple[str, ...] = names
        self.n: int = len(names)
        self.tool_frame = tool_frame
        self._tool_id: int = int(model.getFrameId(tool_frame))
        self.singular_value_threshold = float(singular_value_threshold)
        self.lower_rad: Array = np.array(model.lowerPositionLimit, dtype=np.float64)
        self.upper_rad: Array = np.array(model.upperPositionLimit, dtype=np.float64)
        self.velocity_limit_rad_s: Array = np.array(model.velocityLimit, dtype=np.float64)
        self.effort_limit_nm: Array = np.array(model.effortLimit, dtype=np.float64)
        self.armature_kg_m2: Array = np.array(model.armature, dtype=np.float64)
        self.reduction_ratio: Array = (np.ones(self.n) if reduction_ratio is None
                                       else np.array(reduction_ratio, dtype=np.float64))
        self._frame_ids: dict[str, int] = {f.name: i for i, f in enumerate(model.frames)}
        self.nominal_friction: FrictionModel | None = None
        """Eq. 2 friction of the robot description (arm YAML / URDF), when it has one."""

    @classmethod
    def from_urdf(cls, urdf_path: str | Path, *, tool_frame: str = 'tool0',
                  joint_names: Sequence[str] = JOINT_NAMES,
                  singular_value_threshold: float = DEFAULT_SINGULAR_VALUE_THRESHOLD,
                  ) -> RobotDynamics:
        """Build from a URDF, with armature ``J_m * N^2`` from its ``<transmission>`` tags.

        Args:
            urdf_path: URDF file (e.g. ``description/rb03a1_like.urdf``); relative paths are
                resolved against the share directory when they do not exist as given.
            tool_frame: Default frame of ``frame_pose``/``jacobian``.
            joint_names: Expected joint order.
            singular_value_threshold: ``s_thr`` of the damped inverse.

        Returns:
            The dynamics object.

        Raises:
            ModelError: When the file cannot be parsed or does not match.
            ConfigError: When a relative path cannot be found.
        """
        path = Path(urdf_path)
        if not path.exists():
            from dobhsmic.core.paths import share_file
            path = share_file(path)
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f'URDF: expected a model Pinocchio can build, got {str(path)!r}: '
                             f'{exc}') from exc
        ratio, motor_inertia = read_transmissions(path, joint_names)
        if model.nv == len(ratio):
            model.armature[:] = motor_inertia * ratio * ratio
        return cls(model, tool_frame=tool_frame, joint_names=joint_names,
                   reduction_ratio=ratio, singular_value_threshold=singular_value_threshold)

    @property
    def model_name(self) -> str:
        """The model's name (the URDF robot name)."""
        return str(self._model.name)

    def _fid(self, frame: str | None) -> int:
        if frame is None:
            return self._tool_id
        try:
            return self._frame_ids[frame]
        except KeyError:
            raise InputError(f'frame: expected one of {sorted(self._frame_ids)}, got '
                             f'{frame!r}') from None

    def _q(self, q: ArrayLike) -> Array:
        return check_vector('q', q, self.n)

    def _dq(self, dq: ArrayLike) -> Array:
        return check_vector('dq', dq, self.n)

    # ------------------------------------------------------------------ joint space
    def mass_matrix(self, q: ArrayLike) -> Array:
        """Joint-space inertia ``M(q)`` including armature (n, n), kg m^2."""
        return np.asarray(pin.crba(self._model, self._data, self._q(q)))

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """Coriolis matrix ``C_r(q, dq)`` with ``M_dot = C_r + C_r^T`` (n, n)."""
        return np.asarray(pin.computeCoriolisMatrix(self._model, self._data, self._q(q),
                                                    self._dq(dq)))

    def gravity(self, q: ArrayLike) -> Array:
        """Gravity torque ``G(q)`` (n,), N m (the torque the drives must supply to hold)."""
        return np.asarray(pin.computeGeneralizedGravity(self._model, self._data, self._q(q)))

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> Array:
        """``M ddq + C_r dq + G`` (n,), N m (recursive Newton-Euler).

        Args:
            q: Joint positions (n,), rad.
            dq: Joint velocities (n,), rad/s.
            ddq: Joint accelerations (n,), rad/s^2.

        Raises:
            InputError: On a wrong shape or a non-finite value.
        """
        return np.asarray(pin.rnea(self._model, self._data, self._q(q), self._dq(dq),
                                   check_vector('ddq', ddq, self.n)))

    def frame_pose(self, q: ArrayLike, frame: str | None = None) -> Array:
        """Homogeneous pose ``base_T_frame`` (4, 4) (``frame`` None: the tool frame)."""
        return self.frame_poses(q, (frame,))[0]

    def frame_poses(self, q: ArrayLike, frames: Sequence[str | None]) -> list[Array]:
        """Poses ``base_T_frame`` (4, 4) of several frames from one kinematic pass."""
        ids = [self._fid(f) for f in frames]
        pin.forwardKinematics(self._model, self._data, self._q(q))
        return [np.asarray(pin.updateFramePlacement(self._model, self._data, i).homogeneous)
                for i in ids]

    def jacobian(self, q: ArrayLike, frame: str | None = None) -> Array:
        """LOCAL Jacobian of ``frame`` (6, n): ``twist_frame = J dq``, ``[v; w]`` in frame."""
        fid = self._fid(frame)
        return np.asarray(pin.computeFrameJacobian(self._model, self._data, self._q(q), fid,
                                                   pin.LOCAL))

    def jacobian_dot(self, q: ArrayLike, dq: ArrayLike, frame: str | None = None) -> Array:
        """Time derivative of :meth:`jacobian` along ``dq`` (6, n), LOCAL.

        Args:
            q: Joint positions (n,), rad.
            dq: Joint velocities (n,), rad/s.
            frame: Model frame (None: the tool frame).
        """
        fid = self._fid(frame)
        pin.computeJointJacobiansTimeVariation(self._model, self._data, self._q(q),
                                               self._dq(dq))
        return np.asarray(pin.getFrameJacobianTimeVariation(self._model, self._data, fid,
                                                            pin.LOCAL))

    def terms(self, q: ArrayLike, dq: ArrayLike, *, kinematics: bool = True,
              validate: bool = True) -> JointTerms:
        """Every joint-space term of the tool frame at one state, in one Pinocchio pass.

        Args:
            q: Joint positions (n,), rad.
            dq: Joint velocities (n,), rad/s.
            kinematics: Also ``J_dot`` and the tool pose (the controller needs them, the
                observer does not).
            validate: Check shapes and finiteness (False only when the caller has, with
                float64 arrays of shape (n,)).

        Returns:
            :class:`JointTerms`.
        """
        if validate:
            q_arr, dq_arr = self._q(q), self._dq(dq)
        else:
            q_arr, dq_arr = q, dq  # type: ignore[assignment]  # the caller's float64 arrays
        q, dq = q_arr, dq_arr
        model, data, fid = self._model, self._data, self._tool_id
        mass = pin.crba(model, data, q)
        coriolis = pin.computeCoriolisMatrix(model, data, q, dq)   # also fills J and dJ
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        jac_dot = pose = None
        if kinematics:
            jac_dot = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL)
            pose = pin.updateFramePlacement(model, data, fid).homogeneous
        grav = pin.computeGeneralizedGravity(model, data, q)
        return JointTerms(q_arr, dq_arr, mass, coriolis, grav, jac, jac_dot, pose)

    def terms_and_poses(self, q: Array, dq: Array, frames: Sequence[str | None],
                        ) -> tuple[JointTerms, list[Array]]:
        """:meth:`terms` (with kinematics) and the poses of ``frames`` from the same pass.

        For a caller that needs both at one state (the in-process runner: observer,
        controller and the F/T sensor frame of one sample); the poses equal
        :meth:`frame_poses` without a second kinematic pass.

        Args:
            q: Joint positions (n,), rad, float64 (validated by the caller).
            dq: Joint velocities (n,), rad/s, float64 (validated by the caller).
            frames: Frame names (None: the tool frame).

        Returns:
            The terms and one ``base_T_frame`` (4, 4) per frame.
        """
        terms = self.terms(q, dq, validate=False)
        # crba/computeCoriolisMatrix ran the forward pass at q: the placements are current.
        poses = [np.asarray(pin.updateFramePlacement(self._model, self._data,
                                                     self._fid(f)).homogeneous) for f in frames]
        return terms, poses

    # ------------------------------------------------------------------ Cartesian
    def invert_jacobian(self, jacobian: Array,
                        damping: float = DEFAULT_JACOBIAN_DAMPING) -> JacobianInverse:
        """The damped ``J^+`` of :mod:`dobhsmic.core.jacobian_inverse` at this threshold."""
        return invert_jacobian(jacobian, damping, self.singular_value_threshold)

    def cartesian(self, q: ArrayLike, dq: ArrayLike, damping: float = DEFAULT_JACOBIAN_DAMPING,
                  *, friction: FrictionModel | None = None,
                  validate: bool = True) -> CartesianDynamics:
        """Eq. 6 terms of the tool frame with the damped inverse.

        Args:
            q: Joint positions (n,), rad.
            dq: Joint velocities (n,), rad/s.
            damping: Maximum ``lambda^2`` (>= 0) added to ``J J^T`` at a singularity.
            friction: When given, ``F_f = J^-T tau_f(dq)`` is filled in.
            validate: Check the inputs (False only when the caller has).

        Returns:
            :class:`CartesianDynamics`.

        Raises:
            InputError: On invalid inputs or a negative damping.
            ModelError: At an exact singularity with ``damping == 0``.
        """
        terms = self.terms(q, dq, validate=validate)
        tau_f = friction.for_joints(self.n).torque(terms.dq) if friction is not None else None
        return self.cartesian_from_terms(terms, damping, friction_torque_nm=tau_f)

    def cartesian_from_terms(self, terms: JointTerms, damping: float = DEFAULT_JACOBIAN_DAMPING,
                             *, friction_torque_nm: Array | None = None) -> CartesianDynamics:
        """Eq. 6 terms from a pass of :meth:`terms` (with kinematics).

        Args:
            terms: The joint-space terms.
            damping: Maximum ``lambda^2`` (>= 0) of the damped inverse.
            friction_torque_nm: Joint friction torque for ``F_f`` (None: zeros).

        Returns:
            :class:`CartesianDynamics`.

        Raises:
            InputError: On a negative damping or terms without kinematics.
        """
        if not (damping >= 0.0 and math.isfinite(damping)):
            raise InputError(f'damping: expected a finite number >= 0, got {damping!r}')
        return CartesianDynamics(terms, self.invert_jacobian(terms.J, damping),
                                 friction_torque_nm)

    def friction_wrench(self, q: ArrayLike, dq: ArrayLike, friction: FrictionModel,
                        damping: float = DEFAULT_JACOBIAN_DAMPING) -> Array:
        """Cartesian friction term ``F_f = J^-T tau_f(dq)`` of eq. 6 (6,).

        Args:
            q: Joint positions (n,), rad.
            dq: Joint velocities (n,), rad/s.
            friction: The eq. 2 model.
            damping: Maximum ``lambda^2`` of the damped inverse.

        Returns:
            Friction wrench about the tool origin in tool axes.
        """
        inverse = self.invert_jacobian(self.jacobian(q), damping)
        return np.asarray(inverse.J_inv_T.dot(friction.for_joints(self.n).torque(self._dq(dq))))

    def serial_chain(self) -> SerialChain | None:
        """The tool frame's joint chain for compiled kinematics (:mod:`chain_kinematics`).

        Returns:
            The chain, or None when the model is not a serial chain of revolute joints.
        """
        return serial_chain(self._model, self._tool_id)

    def tool_kinematics(self) -> ToolKinematics:
        """A :class:`ToolKinematics` of the tool frame with its own ``pin.Data``."""
        return ToolKinematics(self._model, self._tool_id)

    # ------------------------------------------------------------------ inertial parameters
    def joint_torque_regressor(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> Array:
        """Pinocchio's regressor ``Y`` (n, 10 n): ``M ddq + C_r dq + G = Y theta + armature ddq``.

        ``theta`` holds ten parameters per body in Pinocchio's order
        (:meth:`inertial_parameters`); the armature is not part of it.

        Args:
            q: Joint positions (n,), rad.
            dq: Joint velocities (n,), rad/s.
            ddq: Joint accelerations (n,), rad/s^2.
        """
        return np.asarray(pin.computeJointTorqueRegressor(
            self._model, self._data, self._q(q), self._dq(dq), check_vector('ddq', ddq, self.n)))

    def inertial_parameters(self) -> tuple[Array, Array]:
        """``(theta (10 n,), armature (n,))``: body parameters ``m, m c, I`` in joint frames."""
        body = [self._model.inertias[i].toDynamicParameters()
                for i in range(1, self._model.njoints)]
        return np.concatenate(body), np.array(self._model.armature, dtype=np.float64)

    def with_inertial_parameters(self, theta: ArrayLike, armature_kg_m2: ArrayLike,
                                 ) -> RobotDynamics:
        """A copy with other inertial parameters (kinematics, limits and frames kept).

        Args:
            theta: Ten parameters per body (10 n,) in :meth:`inertial_parameters` order.
            armature_kg_m2: Armature per joint (n,).

        Raises:
            InputError: On wrong sizes or non-finite values.
        """
        th = check_vector('theta', theta, 10 * self.n)
        arm = check_vector('armature_kg_m2', armature_kg_m2, self.n)
        model = pin.Model(self._model)
        for i in range(1, model.njoints):
            model.inertias[i] = pin.Inertia.FromDynamicParameters(th[10 * (i - 1):10 * i])
        model.armature[:] = arm
        return RobotDynamics(model, tool_frame=self.tool_frame, joint_names=self.joint_names,
                             reduction_ratio=self.reduction_ratio,
                             singular_value_threshold=self.singular_value_threshold)
