"""Rigid-body dynamics of the arm on Pinocchio: M, C_r, G, J, J_dot and the eq. 6 terms.

Conventions (docs/ARCHITECTURE.md):

* ``M(q)`` includes the rotor inertia reflected through the gear, the armature
  ``J_m * N^2`` read from the URDF ``<transmission>`` elements (``motorInertia``,
  ``mechanicalReduction``) and written into ``model.armature``.
* ``C_r(q, dq)`` is Pinocchio's Coriolis matrix (``computeCoriolisMatrix``), built from the
  Christoffel symbols so that ``M_dot = C_r + C_r^T`` (eq. 4) and ``M_dot - 2 C_r`` is
  skew-symmetric (eq. 3).
* The Jacobian is the 6x6 Jacobian of ``tool0`` in Pinocchio's ``LOCAL`` frame: it maps
  ``dq`` to the twist ``[v; w]`` of ``tool0`` expressed in ``tool0``; ``J^-T tau`` is then the
  wrench about the ``tool0`` origin in ``tool0`` axes (eq. 11).

Damped inverse near singularities: with ``s_min`` the smallest singular value of ``J`` and
``s_thr`` the threshold (:attr:`RobotDynamics.singular_value_threshold`),

    J^+ = J^T (J J^T + lambda^2 I)^-1,
    lambda^2 = damping * (1 - (s_min / s_thr)^2)   if s_min < s_thr, else 0,

so away from singularities ``J^+ = J^-1`` exactly, and the damping grows smoothly to its
maximum ``damping`` (the value added to the diagonal of ``J J^T`` at an exact singularity,
in units of singular value squared) as the pose approaches one. The singular values come
from the eigenvalues of the symmetric ``J J^T`` (one LAPACK call).

Speed: one :meth:`RobotDynamics.terms` call runs CRBA, the Coriolis pass (which also fills
the joint Jacobians and their time variation), the gravity pass and the frame placement on
one reused ``pin.Data``; every public method returns fresh arrays. The control loop uses
:meth:`RobotDynamics.cartesian_for_control`: away from singularities (proved by the bound
``sigma_min >= 1 / ||J^-1||_F`` >= threshold, so ``lambda = 0`` and ``J^+ = J^-1`` exactly)
it takes ``J^-1`` from one LU factorisation and leaves the singular values, which nothing in
the loop reads, to first access; near a singularity it is :meth:`RobotDynamics.cartesian`.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from pathlib import Path
from typing import NamedTuple
import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin
from scipy.linalg import lapack

from dobhsmic.core.description import JOINT_NAMES
from dobhsmic.core.errors import InputError, ModelError, describe
from dobhsmic.core.friction import FrictionModel

Array = NDArray[np.float64]

DEFAULT_SINGULAR_VALUE_THRESHOLD = 0.02
"""Smallest singular value of ``J`` below which the inverse is damped (m/rad and 1/1 mixed)."""

def check_vector(name: str, value: ArrayLike, size: int = 6) -> Array:
    """Return ``value`` as a finite float64 vector of ``size`` or raise :class:`InputError`.

    Fast for the common case (an ndarray of the right shape): no copy, one dot product.

    Args:
        name: Name used in the error message.
        value: The input.
        size: Expected number of elements.

    Returns:
        A float64 array of shape ``(size,)`` (the input itself when it already is one).

    Raises:
        InputError: On a wrong shape or NaN/Inf entries.
    """
    if type(value) is not np.ndarray or value.dtype != np.float64:
        try:
            value = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f'{name}: expected {size} numbers, got {describe(value)}') from exc
    if value.shape != (size,):
        raise InputError(f'{name}: expected shape ({size},), got {value.shape}')
    if not math.isfinite(value.dot(value)) and not np.all(np.isfinite(value)):
        raise InputError(f'{name}: expected finite numbers, got {value.tolist()}')
    return value


def damped_pseudo_inverse_transpose(jacobian: Array, damping: float,
                                    threshold: float) -> tuple[Array, float, float, float]:
    """Return ``(J^+)^T = (J J^T + lambda^2 I)^-1 J`` with the adaptive damping of this module.

    Args:
        jacobian: Square Jacobian (6, 6).
        damping: Maximum ``lambda^2`` (>= 0), reached at an exact singularity.
        threshold: Singular value below which damping starts (> 0).

    Returns:
        ``(J_inv_T, condition_number, sigma_min, lambda_sq)``; ``J_inv_T`` maps a joint torque
        to a wrench (``F = J_inv_T @ tau``). ``condition_number`` is ``inf`` at a singularity.

    Raises:
        ModelError: When the damped system cannot be factorised (``damping == 0`` at an exact
            singularity).
    """
    jjt = jacobian.dot(jacobian.T)
    sigma_min, sigma_max, lam_sq = _damping(jjt, damping, threshold)
    if lam_sq > 0.0:
        jjt[np.diag_indices(6)] += lam_sq
    _, x, info = lapack.dposv(jjt, jacobian)
    if info != 0:
        raise ModelError(
            f'damped inverse: expected a non-singular Jacobian or damping > 0, got '
            f'sigma_min={sigma_min:.3g} with damping={damping!r}')
    cond = sigma_max / sigma_min if sigma_min > 0.0 else math.inf
    return x, cond, sigma_min, lam_sq


def damped_inverse_transpose(jacobian: Array, damping: float, threshold: float) -> Array:
    """Return ``(J^+)^T`` (maps joint torques to wrenches), fast when far from singular.

    Fast path: LU inverse of ``J`` and the rigorous bound ``sigma_min >= 1 / ||J^-1||_F``;
    when that bound clears the threshold no damping applies and ``J^-T`` is exact.
    Otherwise the singular values are computed and the damped formula is used.

    Args:
        jacobian: Square Jacobian (6, 6).
        damping: Maximum ``lambda^2`` (>= 0).
        threshold: Singular value below which damping starts (> 0).

    Returns:
        ``(J J^T + lambda^2 I)^-1 J`` (6, 6).

    Raises:
        ModelError: When the system cannot be factorised.
    """
    lu, piv, info = lapack.dgetrf(jacobian)
    if info == 0:
        inv, info = lapack.dgetri(lu, piv)
        if info == 0:
            flat = inv.ravel()
            if flat.dot(flat) * threshold * threshold <= 1.0:
                return np.asarray(inv.T)
    return damped_pseudo_inverse_transpose(jacobian, damping, threshold)[0]


def damped_transpose_solve(jacobian: Array, tau: Array, damping: float,
                           threshold: float) -> Array:
    """Return ``J^-T tau`` with the adaptive damped inverse (:func:`damped_inverse_transpose`).

    Args:
        jacobian: Square Jacobian (6, 6).
        tau: Joint torques (6,) or several columns (6, k), N m.
        damping: Maximum ``lambda^2`` (>= 0).
        threshold: Singular value below which damping starts (> 0).

    Returns:
        The wrench(es) ``(J J^T + lambda^2 I)^-1 J tau``, same shape as ``tau``.
    """
    return np.asarray(damped_inverse_transpose(jacobian, damping, threshold).dot(tau))


def _damping(jjt: Array, damping: float, threshold: float) -> tuple[float, float, float]:
    """Singular-value extremes of ``J`` from ``J J^T`` and the damping ``lambda^2``."""
    w, info = lapack.dsyevd(jjt, compute_v=0, lower=1)[0::2]
    if info != 0:
        raise ModelError(f'eigenvalues of J J^T: expected LAPACK info 0, got {info}')
    e_min = float(w[0])
    sigma_min = math.sqrt(e_min) if e_min > 0.0 else 0.0
    sigma_max = math.sqrt(max(float(w[-1]), 0.0))
    if sigma_min >= threshold:
        return sigma_min, sigma_max, 0.0
    ratio = sigma_min / threshold
    return sigma_min, sigma_max, damping * (1.0 - ratio * ratio)


class JointTerms(NamedTuple):
    """Joint-space quantities at one state (fresh arrays; an immutable named tuple).

    Attributes:
        q: Joint positions (6,), rad.
        dq: Joint velocities (6,), rad/s.
        M: Mass matrix incl. armature (6, 6), kg m^2.
        C_r: Coriolis matrix with ``M_dot = C_r + C_r^T`` (6, 6).
        G: Gravity torque (6,), N m.
        pose: ``base_T_tool`` (4, 4).
        J: LOCAL tool Jacobian (6, 6).
        J_dot: Its time derivative (6, 6) or ``None`` when not requested.
    """

    q: Array
    dq: Array
    M: Array
    C_r: Array
    G: Array
    pose: Array
    J: Array
    J_dot: Array | None


class CartesianDynamics(NamedTuple):
    """Eq. 6 terms in the tool frame: ``M_x xdd + C_x xd + G_x + F_f = T + F`` (named tuple).

    Attributes:
        pose: ``base_T_tool0`` (4, 4).
        J: LOCAL Jacobian (6, 6).
        J_dot: d/dt of ``J`` (6, 6).
        J_inv: Damped inverse ``J^+`` (6, 6) (equals ``J^-1`` away from singularities).
        M_x: ``J^-T M J^-1`` (6, 6).
        C_x: ``J^-T (C_r - M J^-1 J_dot) J^-1`` (6, 6).
        G_x: ``J^-T G`` (6,), N and N m.
        condition_number: ``sigma_max / sigma_min`` of ``J`` (``inf`` if singular).
        F_f: ``J^-T tau_f`` (6,) of the friction model passed to ``cartesian`` (zeros if none).
        M: Joint mass matrix (6, 6).
        C_r: Joint Coriolis matrix (6, 6).
        G: Joint gravity torque (6,).
        sigma_min: Smallest singular value of ``J``.
        damping_applied: The ``lambda^2`` actually used (0 away from singularities).
    """

    pose: Array
    J: Array
    J_dot: Array
    J_inv: Array
    M_x: Array
    C_x: Array
    G_x: Array
    condition_number: float
    F_f: Array
    M: Array
    C_r: Array
    G: Array
    sigma_min: float
    damping_applied: float

    def wrench_from_joint_torque(self, tau_nm: ArrayLike) -> Array:
        """Map a joint torque to a tool0 wrench, ``J^-T tau`` (damped inverse).

        Args:
            tau_nm: Joint torques (6,), N m.

        Returns:
            Wrench (6,) about the tool0 origin in tool0 axes.
        """
        return np.asarray(self.J_inv.T.dot(check_vector('tau_nm', tau_nm)))


class ControlCartesianDynamics:
    """The eq. 6 terms of :class:`CartesianDynamics` away from singularities (same attributes).

    Built by :meth:`RobotDynamics.cartesian_for_control` when ``J^+ = J^-1`` (no damping):
    ``pose, J, J_dot, J_inv, M_x, C_x, M, C_r, G`` are computed on construction;
    ``sigma_min``, ``condition_number`` (from the eigenvalues of ``J J^T``, as in
    :func:`damped_pseudo_inverse_transpose`) and ``G_x = J^-T G`` on first access;
    ``damping_applied`` is 0 and ``F_f`` zeros (no friction model is passed). Read-only by
    convention, like the named tuple.
    """

    __slots__ = ('pose', 'J', 'J_dot', 'J_inv', 'M_x', 'C_x', 'M', 'C_r', 'G', '_G_x',
                 '_sv', '_threshold')

    def __init__(self, pose: Array, J: Array, J_dot: Array, J_inv: Array,  # noqa: N803
                 M_x: Array, C_x: Array, M: Array, C_r: Array, G: Array,  # noqa: N803
                 threshold: float) -> None:
        self.pose = pose
        self.J = J
        self.J_dot = J_dot
        self.J_inv = J_inv
        self.M_x = M_x
        self.C_x = C_x
        self.M = M
        self.C_r = C_r
        self.G = G
        self._G_x: Array | None = None
        self._sv: tuple[float, float] | None = None
        self._threshold = threshold

    def _singular_values(self) -> tuple[float, float]:
        if self._sv is None:
            sigma_min, sigma_max, _ = _damping(self.J.dot(self.J.T), 0.0, self._threshold)
            self._sv = (sigma_min, sigma_max)
        return self._sv

    @property
    def sigma_min(self) -> float:
        """Smallest singular value of ``J``."""
        return self._singular_values()[0]

    @property
    def condition_number(self) -> float:
        """``sigma_max / sigma_min`` of ``J`` (``inf`` if singular)."""
        sigma_min, sigma_max = self._singular_values()
        return sigma_max / sigma_min if sigma_min > 0.0 else math.inf

    @property
    def damping_applied(self) -> float:
        """The ``lambda^2`` used: always 0 for this object (far from singular)."""
        return 0.0

    @property
    def G_x(self) -> Array:  # noqa: N802
        """``J^-T G`` (6,), N and N m."""
        if self._G_x is None:
            self._G_x = self.J_inv.T.dot(self.G)
        return self._G_x

    @property
    def F_f(self) -> Array:  # noqa: N802
        """Friction wrench: zeros (no friction model in the control path)."""
        return np.zeros(6)

    def wrench_from_joint_torque(self, tau_nm: ArrayLike) -> Array:
        """As :meth:`CartesianDynamics.wrench_from_joint_torque`, ``J^-T tau`` (exact here)."""
        return np.asarray(self.J_inv.T.dot(check_vector('tau_nm', tau_nm)))


def read_transmissions(urdf_path: str | Path,
                       joint_names: Sequence[str]) -> tuple[Array, Array]:
    """Read reduction ratio N and motor inertia J_m per joint from URDF transmissions.

    Args:
        urdf_path: URDF file.
        joint_names: Joints to look up, in order.

    Returns:
        ``(reduction_ratio, motor_inertia_kg_m2)`` arrays; joints without a transmission get
        ``N = 1`` and ``J_m = 0``.

    Raises:
        ModelError: On an unreadable file or non-numeric entries.
    """
    try:
        root = ET.parse(str(urdf_path)).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f'URDF: expected a readable XML file, got {str(urdf_path)!r}: {exc}') \
            from exc
    ratio = {name: 1.0 for name in joint_names}
    inertia = {name: 0.0 for name in joint_names}
    for trans in root.iter('transmission'):
        joint = trans.find('joint')
        actuator = trans.find('actuator')
        if joint is None or actuator is None or joint.get('name') not in ratio:
            continue
        name = str(joint.get('name'))
        red = actuator.find('mechanicalReduction')
        if red is None:
            red = trans.find('mechanicalReduction')
        mot = actuator.find('motorInertia')
        try:
            if red is not None and red.text:
                ratio[name] = float(red.text)
            if mot is not None and mot.text:
                inertia[name] = float(mot.text)
        except ValueError as exc:
            raise ModelError(f'transmission of {name}: expected numbers, got {exc}') from exc
    return (np.array([ratio[n] for n in joint_names]),
            np.array([inertia[n] for n in joint_names]))


class RobotDynamics:
    """Dynamics of the 6-axis arm from a URDF (Pinocchio), tool frame ``tool0``.

    Every method validates ``q`` and ``dq`` (shape (6,), finite) and raises
    :class:`InputError` otherwise. The object owns one ``pin.Data`` and is not thread-safe.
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
        self.model = model
        self.data = model.createData()
        self.joint_names: tuple[str, ...] = names
        self.n: int = len(names)
        self.tool_frame = tool_frame
        self.tool_frame_id: int = int(model.getFrameId(tool_frame))
        self.singular_value_threshold = float(singular_value_threshold)
        self.lower_rad: Array = np.array(model.lowerPositionLimit, dtype=np.float64)
        self.upper_rad: Array = np.array(model.upperPositionLimit, dtype=np.float64)
        self.velocity_limit_rad_s: Array = np.array(model.velocityLimit, dtype=np.float64)
        self.effort_limit_nm: Array = np.array(model.effortLimit, dtype=np.float64)
        self.armature_kg_m2: Array = np.array(model.armature, dtype=np.float64)
        self.reduction_ratio: Array = (np.ones(self.n) if reduction_ratio is None
                                       else np.array(reduction_ratio, dtype=np.float64))
        self._frame_ids: dict[str, int] = {f.name: i for i, f in enumerate(model.frames)}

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

    # ------------------------------------------------------------------ helpers
    def frame_id(self, frame: str) -> int:
        """Pinocchio id of a frame, raising :class:`InputError` if unknown."""
        try:
            return self._frame_ids[frame]
        except KeyError:
            raise InputError(f'frame: expected one of {sorted(self._frame_ids)}, got '
                             f'{frame!r}') from None

    # ------------------------------------------------------------------ joint space
    def mass_matrix(self, q: ArrayLike) -> Array:
        """Joint-space inertia ``M(q)`` including armature (6, 6), kg m^2."""
        q = check_vector('q', q, self.n)
        return np.asarray(pin.crba(self.model, self.data, q))

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """Coriolis matrix ``C_r(q, dq)`` with ``M_dot = C_r + C_r^T`` (6, 6)."""
        q = check_vector('q', q, self.n)
        dq = check_vector('dq', dq, self.n)
        return np.asarray(pin.computeCoriolisMatrix(self.model, self.data, q, dq))

    def gravity(self, q: ArrayLike) -> Array:
        """Gravity torque ``G(q)`` (6,), N m (the torque the drives must supply to hold)."""
        q = check_vector('q', q, self.n)
        return np.asarray(pin.computeGeneralizedGravity(self.model, self.data, q))

    def frame_pose(self, q: ArrayLike, frame: str | None = None) -> Array:
        """Homogeneous pose ``base_T_frame`` (4, 4)."""
        q = check_vector('q', q, self.n)
        fid = self.tool_frame_id if frame is None else self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, q)
        return np.asarray(pin.updateFramePlacement(self.model, self.data, fid).homogeneous)

    def jacobian(self, q: ArrayLike, frame: str | None = None) -> Array:
        """LOCAL Jacobian of ``frame`` (6, 6): ``twist_frame = J dq``, ``[v; w]`` in frame."""
        q = check_vector('q', q, self.n)
        fid = self.tool_frame_id if frame is None else self.frame_id(frame)
        return np.asarray(pin.computeFrameJacobian(self.model, self.data, q, fid, pin.LOCAL))

    def jacobian_dot(self, q: ArrayLike, dq: ArrayLike, frame: str | None = None) -> Array:
        """Time derivative of :meth:`jacobian` along ``dq`` (6, 6), LOCAL."""
        q = check_vector('q', q, self.n)
        dq = check_vector('dq', dq, self.n)
        fid = self.tool_frame_id if frame is None else self.frame_id(frame)
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, dq)
        return np.asarray(pin.getFrameJacobianTimeVariation(self.model, self.data, fid,
                                                            pin.LOCAL))

    def terms(self, q: ArrayLike, dq: ArrayLike, *, with_jacobian_dot: bool = True,
              validate: bool = True) -> JointTerms:
        """Every joint-space term at one state in one pass over the shared ``pin.Data``.

        Args:
            q: Joint positions (6,), rad.
            dq: Joint velocities (6,), rad/s.
            with_jacobian_dot: Also return ``J_dot`` (LOCAL, tool frame).
            validate: Check shapes and finiteness (leave true unless already checked).

        Returns:
            :class:`JointTerms` for the tool frame.
        """
        if validate:
            q_arr, dq_arr = check_vector('q', q, self.n), check_vector('dq', dq, self.n)
        else:
            q_arr, dq_arr = np.asarray(q), np.asarray(dq)
        q, dq = q_arr, dq_arr
        model, data, fid = self.model, self.data, self.tool_frame_id
        mass = pin.crba(model, data, q)
        # computeCoriolisMatrix runs the kinematics with velocity and fills data.J, data.dJ.
        coriolis = pin.computeCoriolisMatrix(model, data, q, dq)
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        jac_dot = (pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL)
                   if with_jacobian_dot else None)
        pose = pin.updateFramePlacement(model, data, fid).homogeneous
        grav = pin.computeGeneralizedGravity(model, data, q)
        return JointTerms(q=q_arr, dq=dq_arr, M=mass, C_r=coriolis, G=grav, pose=pose, J=jac,
                          J_dot=jac_dot)

    # ------------------------------------------------------------------ Cartesian
    def cartesian(self, q: ArrayLike, dq: ArrayLike, damping: float = 1e-4, *,
                  friction: FrictionModel | None = None) -> CartesianDynamics:
        """Eq. 6 terms of the tool frame with the damped inverse of the module docstring.

        Args:
            q: Joint positions (6,), rad.
            dq: Joint velocities (6,), rad/s.
            damping: Maximum ``lambda^2`` (>= 0) added to ``J J^T`` at a singularity.
            friction: When given, ``F_f = J^-T tau_f(dq)`` is filled in.

        Returns:
            :class:`CartesianDynamics`.

        Raises:
            InputError: On invalid inputs or a negative damping.
            ModelError: At an exact singularity with ``damping == 0``.
        """
        if not (damping >= 0.0 and math.isfinite(damping)):
            raise InputError(f'damping: expected a finite number >= 0, got {damping!r}')
        t = self.terms(q, dq, with_jacobian_dot=True)
        jac_dot: Array = t.J_dot if t.J_dot is not None else np.zeros((6, 6))
        j_inv_t, cond, sigma_min, lam_sq = damped_pseudo_inverse_transpose(
            t.J, damping, self.singular_value_threshold)
        j_inv = j_inv_t.T
        m_j_inv = t.M.dot(j_inv)
        m_x = j_inv_t.dot(m_j_inv)
        c_x = j_inv_t.dot(t.C_r - m_j_inv.dot(jac_dot)).dot(j_inv)
        g_x = j_inv_t.dot(t.G)
        f_f = (j_inv_t.dot(friction.torque(t.dq)) if friction is not None
               else np.zeros(6))
        return CartesianDynamics(
            pose=t.pose, J=t.J, J_dot=jac_dot, J_inv=np.ascontiguousarray(j_inv), M_x=m_x,
            C_x=c_x, G_x=g_x, condition_number=cond, F_f=f_f, M=t.M, C_r=t.C_r, G=t.G,
            sigma_min=sigma_min, damping_applied=lam_sq)

    def cartesian_for_control(self, q: ArrayLike, dq: ArrayLike, damping: float = 1e-4, *,
                              validate: bool = True,
                              ) -> CartesianDynamics | ControlCartesianDynamics:
        """Eq. 6 terms for the control loop: :meth:`cartesian` without the per-cycle SVD.

        Away from singularities (``1 / ||J^-1||_F >= singular_value_threshold``, which proves
        ``sigma_min`` clears the threshold, so the damping is 0 and ``J^+ = J^-1``) the
        inverse comes from one LU factorisation and a :class:`ControlCartesianDynamics` is
        returned (its values agree with :meth:`cartesian` to rounding); otherwise the result
        of :meth:`cartesian` itself.

        Args:
            q: Joint positions (6,), rad.
            dq: Joint velocities (6,), rad/s.
            damping: Maximum ``lambda^2`` (>= 0) used near a singularity.
            validate: Check shapes and finiteness (leave true unless already checked).

        Returns:
            An object with the attributes of :class:`CartesianDynamics`.

        Raises:
            InputError: On invalid inputs or a negative damping.
            ModelError: At an exact singularity with ``damping == 0``.
        """
        if not (damping >= 0.0 and math.isfinite(damping)):
            raise InputError(f'damping: expected a finite number >= 0, got {damping!r}')
        if validate:
            q, dq = check_vector('q', q, self.n), check_vector('dq', dq, self.n)
        model, data, fid = self.model, self.data, self.tool_frame_id
        mass = pin.crba(model, data, q)
        coriolis = pin.computeCoriolisMatrix(model, data, q, dq)   # also fills J and dJ
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        lu, piv, info = lapack.dgetrf(jac)
        if info == 0:
            inv, info = lapack.dgetri(lu, piv)
            flat = inv.ravel()
            threshold = self.singular_value_threshold
            if info == 0 and flat.dot(flat) * threshold * threshold <= 1.0:
                jac_dot = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL)
                pose = pin.updateFramePlacement(model, data, fid).homogeneous
                grav = pin.computeGeneralizedGravity(model, data, q)
                # M_x = J^-T M J^-1, C_x = J^-T (C_r - M J^-1 J_dot) J^-1 (eq. 6).
                inv_t = inv.T
                m_j_inv = mass.dot(inv)
                m_x = inv_t.dot(m_j_inv)
                c_x = inv_t.dot(coriolis - m_j_inv.dot(jac_dot)).dot(inv)
                return ControlCartesianDynamics(pose, jac, jac_dot, inv, m_x, c_x, mass,
                                                coriolis, grav, threshold)
        return self.cartesian(q, dq, damping)

    def friction_wrench(self, q: ArrayLike, dq: ArrayLike, friction: FrictionModel,
                        damping: float = 1e-4) -> Array:
        """Cartesian friction term ``F_f = J^-T tau_f(dq)`` of eq. 6 (6,).

        Args:
            q: Joint positions (6,), rad.
            dq: Joint velocities (6,), rad/s.
            friction: The eq. 2 model.
            damping: Maximum ``lambda^2`` of the damped inverse.

        Returns:
            Friction wrench about the tool origin in tool axes.
        """
        jac = self.jacobian(q)
        dq = check_vector('dq', dq, self.n)
        return damped_transpose_solve(jac, friction.torque(dq), damping,
                                      self.singular_value_threshold)
