"""Inverse kinematics: damped least squares on SE(3), warm-started, step- and limit-bounded.

Per iteration, with ``T = base_T_tool(q)`` and the target ``T_t``:

    e  = log6(T^-1 T_t)                      twist in the current tool frame (LOCAL)
    Je = Jlog6(T_t^-1 T) J_local(q)          (Jlog6 ~ I when |e| < 1e-3: small-error form)
    dq = Je^T (Je Je^T + damping I)^-1 e

(``T(q + dq) = T exp(J dq)``, so with ``Jlog6 = I`` one step lands exactly on the target to
first order.) After each step ``q`` is clamped to ``[lower + margin, upper - margin]`` and the
total change from the seed is scaled so ``|q - q_seed|_inf <= max_step_rad``; when the scaling
binds the solver stops with :attr:`IKStatus.STEP_LIMITED`. The solution returned never jumps
more than ``max_step_rad`` from the seed, converged or not. Convergence is
``|p_t - p| <= tolerance_m`` and rotation angle ``<= tolerance_rad``.

Redundant arms (``n > 6``): the damped least-squares step is the minimum-norm one, which lets
the elbow drift along a path. With a posture (:meth:`IKSolver.set_posture`) and
``posture_gain = k > 0`` each solve first moves the seed in the null space of ``J``,

    q <- q + (I - J^+ J) k (q_posture - q),     J^+ = J^T (J J^T + damping I)^-1,

which leaves the tool pose unchanged to first order (the iterations then remove the second-
order rest), so the posture task never competes with the tool target. Six joints: no null
space, no posture step (the results are those of the plain solver).

Speed: for a serial chain of revolute joints the whole loop is one compiled call
(:func:`dobhsmic.core.ik_kernel.ik_solve`, with its own forward kinematics and Jacobian,
:mod:`dobhsmic.core.chain_kinematics`), used whenever the seed is within the limits, no
posture step applies and every error stays below the small-error bound; otherwise (and for
other models) the loop below runs in Python on Pinocchio. The two agree to rounding
(``test/test_ik_kernel.py``). The Python loop remembers the kinematics of the last evaluated
``q`` (joint Jacobians and the tool placement in the solver's own
:class:`dobhsmic.core.tool_kinematics.ToolKinematics`), so a warm start from the previous
solution needs one kinematic pass per converged one-iteration solve.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
import operator
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin
from scipy.linalg import lapack

from dobhsmic.core import ik_kernel
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import (
    ConfigError,
    InputError,
    as_float,
    as_matrix,
    check_vector,
    describe,
    require,
)
from dobhsmic.core.settings import parse

Array = NDArray[np.float64]

_SMALL_ERROR = ik_kernel.SMALL_ERROR


@dataclass(frozen=True)
class IKConfig:
    """Settings of :class:`IKSolver` (validated on construction).

    Attributes:
        max_iterations: Iterations per solve (>= 1).
        tolerance_m: Position tolerance (> 0), m.
        tolerance_rad: Orientation tolerance (> 0), rad.
        damping: ``lambda^2`` added to ``J J^T`` (>= 0).
        max_step_rad: Largest joint change ever returned relative to ``q_seed`` (> 0), rad.
        joint_margin_rad: Distance kept from each joint limit (>= 0), rad.
        posture_gain: Redundant arms (more than 6 joints): fraction of the posture error
            ``q_posture - q`` added in the null space of the Jacobian per solve (>= 0; 0 turns
            the posture task off; ignored with 6 joints).
    """

    max_iterations: int = 10
    tolerance_m: float = 1e-6
    tolerance_rad: float = 1e-5
    damping: float = 1e-8
    max_step_rad: float = 0.05
    joint_margin_rad: float = 0.01
    posture_gain: float = 0.01

    def __post_init__(self) -> None:
        require(isinstance(self.max_iterations, (int, np.integer))
                and not isinstance(self.max_iterations, bool) and self.max_iterations >= 1,
                ConfigError,
                f'max_iterations: expected an integer >= 1, got {describe(self.max_iterations)}')
        for name in ('tolerance_m', 'tolerance_rad', 'max_step_rad'):
            object.__setattr__(self, name, as_float(name, getattr(self, name), positive=True))
        for name in ('damping', 'joint_margin_rad', 'posture_gain'):
            object.__setattr__(self, name,
                               as_float(name, getattr(self, name), non_negative=True))
        object.__setattr__(self, 'max_iterations', int(self.max_iterations))

    @classmethod
    def from_mapping(cls, values: dict[str, Any]) -> IKConfig:
        """Build from a mapping with the attribute names as keys (unknown keys rejected)."""
        return parse(cls, values, 'ik')


class IKStatus(enum.Enum):
    """Outcome of :meth:`IKSolver.solve`."""

    CONVERGED = 'converged'
    MAX_ITERATIONS = 'max_iterations'
    STEP_LIMITED = 'step_limited'
    SINGULAR = 'singular'


_KERNEL_STATUS = {ik_kernel.CONVERGED: IKStatus.CONVERGED,
                  ik_kernel.MAX_ITERATIONS: IKStatus.MAX_ITERATIONS,
                  ik_kernel.STEP_LIMITED: IKStatus.STEP_LIMITED,
                  ik_kernel.SINGULAR: IKStatus.SINGULAR}


class IKResult(NamedTuple):
    """Result of one solve.

    Attributes:
        q: Joint solution (6,), rad; ``|q - q_seed|_inf <= max_step_rad`` always.
        converged: True when both tolerances hold at ``q``.
        status: Why the solver stopped.
        position_error_m: ``|p_target - p(q)|``, m.
        orientation_error_rad: Rotation angle of ``R(q)^T R_target``, rad.
        iterations: DLS updates applied.
    """

    q: Array
    converged: bool
    status: IKStatus
    position_error_m: float
    orientation_error_rad: float
    iterations: int


class IKSolver:
    """Damped-least-squares IK of the tool frame (see the module docstring)."""

    def __init__(self, dynamics: RobotDynamics, config: IKConfig | None = None, *,
                 compiled: bool = True) -> None:
        """Create a solver with its own kinematics workspace on the model of ``dynamics``.

        Args:
            dynamics: Robot model; its tool frame is solved for.
            config: Settings (defaults if None).
            compiled: Use the compiled loop where it applies (False: always the Python
                loop, the reference of the tests).
        """
        self.config = IKConfig() if config is None else config
        if not isinstance(self.config, IKConfig):
            raise ConfigError(f'config: expected an IKConfig, got {describe(config)}')
        self.dynamics = dynamics
        self._kin = dynamics.tool_kinematics()
        margin = self.config.joint_margin_rad
        self.lower_rad = dynamics.lower_rad + margin
        self.upper_rad = dynamics.upper_rad - margin
        if np.any(self.lower_rad > self.upper_rad):
            raise ConfigError(f'joint_margin_rad: expected less than half of every joint range, '
                              f'got {margin!r}')
        self._singular_threshold = dynamics.singular_value_threshold
        self._damp_eye = (self.config.damping * np.eye(6)) if self.config.damping > 0.0 else None
        self._lower_list: list[float] = self.lower_rad.tolist()
        self._upper_list: list[float] = self.upper_rad.tolist()
        self._posture: Array | None = None
        self._chain = dynamics.serial_chain() if compiled else None
        cfg = self.config
        self._params = np.array([cfg.max_step_rad, cfg.tolerance_m, cfg.tolerance_rad,
                                 cfg.damping])
        self._work = np.zeros(ik_kernel.work_size(dynamics.n))
        self._lower_c = np.ascontiguousarray(self.lower_rad)
        self._upper_c = np.ascontiguousarray(self.upper_rad)

    def set_posture(self, q_posture: ArrayLike | None) -> None:
        """The configuration the null-space task pulls towards (None: no posture task).

        Only used by arms with more than 6 joints and ``posture_gain > 0``.

        Raises:
            InputError: On a malformed configuration.
        """
        self._posture = (None if q_posture is None
                         else check_vector('q_posture', q_posture, self.dynamics.n).copy())

    def _posture_step(self, q: Array, posture: Array) -> Array:
        """``q`` moved by ``(I - J^+ J) k (q_posture - q)`` (kinematics of ``q`` current)."""
        step = self.config.posture_gain * (posture - q)
        jac = self._kin.jacobian()
        jjt = jac.dot(jac.T)
        if self._damp_eye is not None:
            jjt += self._damp_eye
        _, y, info = lapack.dposv(jjt, jac.dot(step))
        if info != 0:
            return q
        step = step - jac.T.dot(y)
        limit = 0.5 * self.config.max_step_rad
        peak = float(np.max(np.abs(step)))
        if peak > limit:
            step *= limit / peak
        return np.minimum(np.maximum(q + step, self.lower_rad), self.upper_rad)

    def solve(self, target_pose: ArrayLike, q_seed: ArrayLike) -> IKResult:
        """Solve for ``base_T_tool(q) = target_pose`` starting from ``q_seed``.

        Args:
            target_pose: ``base_T_tool`` target (4, 4).
            q_seed: Warm start (6,), rad (usually the previous solution).

        Returns:
            :class:`IKResult`; non-convergence is reported in ``status``, never raised.

        Raises:
            InputError: On a malformed target or seed.
        """
        target_arr = _check_target(target_pose)
        seed, seed_list = self._checked_seed(q_seed)
        posture = (self._posture is not None and self.config.posture_gain > 0.0
                   and self.dynamics.n > 6)
        if (self._chain is not None and not posture
                and within_limits(seed_list, self._lower_list, self._upper_list)):
            result = self._solve_compiled(target_arr, seed)
            if result is not None:
                return result
        target = pin.SE3(target_arr)
        cfg = self.config
        kin = self._kin
        lower, upper = self.lower_rad, self.upper_rad
        lower_list, upper_list = self._lower_list, self._upper_list
        max_step = cfg.max_step_rad
        tol_m, tol_rad = cfg.tolerance_m, cfg.tolerance_rad
        damp_eye = self._damp_eye
        q, q_list = self._start(seed, seed_list)
        status = IKStatus.MAX_ITERATIONS
        iterations = 0
        current = kin.placement                               # tracks the updates: T = T(q)
        while True:
            delta = current.actInv(target)                    # T^-1 T_t
            err = pin.log6(delta).vector
            e = err.tolist()
            pos_err = math.hypot(*delta.translation.tolist())
            rot_err = math.hypot(e[3], e[4], e[5])
            if pos_err <= tol_m and rot_err <= tol_rad:
                status = IKStatus.CONVERGED
                break
            if iterations >= cfg.max_iterations or status is IKStatus.STEP_LIMITED:
                if status is not IKStatus.STEP_LIMITED:
                    status = IKStatus.MAX_ITERATIONS
                break
            jac = kin.jacobian()
            if math.hypot(*e) > _SMALL_ERROR:
                jac = pin.Jlog6(target.inverse() * current).dot(jac)
            jjt = jac.dot(jac.T)
            if damp_eye is not None:
                jjt += damp_eye
            _, y, info = lapack.dposv(jjt, err)
            if info != 0:
                status = IKStatus.SINGULAR
                break
            # dq = Je^T (Je Je^T + damping I)^-1 e, then the joint limits (checked on floats;
            # the array clamp runs only when one binds).
            q_new = q + jac.T.dot(y)
            new_list = q_new.tolist()
            if not within_limits(new_list, lower_list, upper_list):
                q_new = np.minimum(np.maximum(q_new, lower), upper)
                new_list = q_new.tolist()
            iterations += 1
            if max(map(abs, map(operator.sub, new_list, seed_list))) > max_step:
                q = _limit_step(seed, q_new, max_step)
                q_list = q.tolist()
                status = IKStatus.STEP_LIMITED
            else:
                q, q_list = q_new, new_list
            # Kinematics at the new q: convergence check here, Jacobian of the next
            # iteration (or of the next warm start from this solution).
            kin.update(q, q_list)
        if status is IKStatus.MAX_ITERATIONS and self._near_singular(q):
            status = IKStatus.SINGULAR
        return IKResult(q, status is IKStatus.CONVERGED, status, pos_err, rot_err, iterations)

    def _checked_seed(self, q_seed: ArrayLike) -> tuple[Array, list[float]]:
        """The seed as a float array and as a list (InputError when malformed)."""
        n = self.dynamics.n
        if (type(q_seed) is np.ndarray and q_seed.shape == (n,) and q_seed.dtype == np.float64
                and math.isfinite(sum(seed_list := q_seed.tolist()))):
            return q_seed, seed_list                          # fast path of check_vector
        seed = check_vector('q_seed', q_seed, n)
        return seed, seed.tolist()

    def _start(self, seed: Array, seed_list: list[float]) -> tuple[Array, list[float]]:
        """First iterate of the Python loop (the kinematics updated to it), rad.

        The seed clamped into the joint limits (at most ``max_step_rad`` away), then the
        posture step of a redundant arm.
        """
        kin = self._kin
        if within_limits(seed_list, self._lower_list, self._upper_list):  # usual: admissible
            q, q_list = seed.copy(), seed_list
        else:
            q = np.minimum(np.maximum(seed, self.lower_rad), self.upper_rad)
            if max(map(abs, (q - seed).tolist())) > self.config.max_step_rad:
                q = _limit_step(seed, q, self.config.max_step_rad)
            q_list = q.tolist()
        if q_list != kin.q_list:
            kin.update(q, q_list)
        if self._posture is not None and self.config.posture_gain > 0.0 and q.size > 6:
            q = self._posture_step(q, self._posture)
            q_list = q.tolist()
            kin.update(q, q_list)
        return q, q_list

    def _solve_compiled(self, target: Array, seed: Array) -> IKResult | None:
        """The loop as one compiled call; None when it hands the solve back (large error)."""
        ch = self._chain
        assert ch is not None  # noqa: S101 - checked by the caller
        n = ch.n
        out = np.empty(n + 3)
        code = ik_kernel.ik_solve(ch.placements, ch.axes, ch.axis_index, ch.tool, ch.support,
                                  target, seed, self._lower_c, self._upper_c, self._params,
                                  self.config.max_iterations, self._work, out)
        if code == ik_kernel.FALLBACK:
            return None
        q = out[:n]
        status = _KERNEL_STATUS[code]
        if status is IKStatus.MAX_ITERATIONS and self._near_singular(q):
            status = IKStatus.SINGULAR
        return IKResult(q, status is IKStatus.CONVERGED, status, float(out[n]),
                        float(out[n + 1]), int(out[n + 2]))

    def _near_singular(self, q: Array) -> bool:
        jac = self._kin.jacobian_at(q)
        w = np.linalg.eigvalsh(jac.dot(jac.T))
        return bool(w[0] < self._singular_threshold ** 2)


def _check_target(target_pose: ArrayLike) -> Array:
    """Return the target as a (4, 4) float array or raise :class:`InputError` (cheap checks)."""
    if type(target_pose) is np.ndarray and target_pose.shape == (4, 4) \
            and target_pose.dtype == np.float64:
        arr = target_pose
    else:
        arr = as_matrix('target_pose', target_pose, (4, 4), error=InputError)
    f = arr.ravel().tolist()
    det = (f[0] * (f[5] * f[10] - f[6] * f[9]) - f[1] * (f[4] * f[10] - f[6] * f[8])
           + f[2] * (f[4] * f[9] - f[5] * f[8]))
    if not (math.isfinite(sum(f)) and abs(det - 1.0) < 1e-6
            and f[12] == 0.0 and f[13] == 0.0 and f[14] == 0.0 and f[15] == 1.0):
        raise InputError(f'target_pose: expected a finite homogeneous transform with a rotation '
                         f'block, got {describe(arr.tolist())}')
    return arr


def within_limits(values: list[float], lower: list[float], upper: list[float]) -> bool:
    """True when ``lower[i] <= values[i] <= upper[i]`` for every i (False on NaN).

    Plain floats (``tolist()``): faster than numpy comparisons on 6 or 7 values.
    """
    for v, lo, hi in zip(values, lower, upper):
        if not lo <= v <= hi:
            return False
    return True


def _limit_step(seed: Array, q: Array, max_step: float) -> Array:
    """Scale ``q - seed`` so its largest component is ``max_step`` (tiny margin inside)."""
    delta = q - seed
    largest = float(np.abs(delta).max())
    if largest <= max_step:
        return q
    return np.asarray(seed + delta * (max_step * (1.0 - 1e-12) / largest))
