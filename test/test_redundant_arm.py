"""Seven joints (the Panda): eq. 11, eq. 6 and the IK with the pseudo-inverse.

Eq. 11 by the damped pseudo-inverse of J^T, eq. 6 with J^+, the IK's posture task; finite
differences, observer step response, closed loop.
"""

import numpy as np
import pytest

from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.ik import IKConfig, IKSolver
from dobhsmic.core.observer import MomentumObserver, ObserverConfig
from dobhsmic.core.robot_model import load_robot_model

Q_PANDA = np.array([0.0, -0.588, 0.0, -2.722, 0.0, 2.134, 0.785])


@pytest.fixture(scope='module')
def panda():  # type: ignore[no-untyped-def]
    return load_robot_model('panda')


def test_eq11_least_squares_wrench_is_exact_for_a_tool_wrench(panda) -> None:  # type: ignore[no-untyped-def]
    dyn = panda.dynamics()
    wrench = np.array([2.0, -1.0, -35.0, 0.3, -0.2, 0.05])
    tau = dyn.gravity(Q_PANDA) - dyn.jacobian(Q_PANDA).T @ wrench
    observer = MomentumObserver(dyn, ObserverConfig(gains_per_s=np.full(7, 20.0), dt_s=0.001,
                                                    friction=FrictionModel.zeros(7)))
    est = observer.update(Q_PANDA, np.zeros(7), tau)
    np.testing.assert_allclose(est.naive_wrench_tool0, wrench, atol=1e-8)


def test_observer_step_response_is_first_order_through_the_pseudo_inverse(panda) -> None:  # type: ignore[no-untyped-def]
    """A wrench step: with K_I = k I every residual is first order, so is F = (J^T)^+ r."""
    dyn = panda.dynamics()
    k, dt = 20.0, 0.001
    observer = MomentumObserver(dyn, ObserverConfig(gains_per_s=np.full(7, k), dt_s=dt,
                                                    friction=FrictionModel.zeros(7)))
    wrench = np.array([0.0, 0.0, -30.0, 0.0, 0.0, 0.0])
    tau_free = dyn.gravity(Q_PANDA)
    tau_contact = tau_free - dyn.jacobian(Q_PANDA).T @ wrench
    observer.update(Q_PANDA, np.zeros(7), tau_free)
    history = []
    for _ in range(200):
        history.append(observer.update(Q_PANDA, np.zeros(7), tau_contact).wrench_tool0[2])
    t = dt * np.arange(1, 201)
    expected = -30.0 * (1.0 - (1.0 - k * dt) ** np.arange(1, 201))   # discrete first order
    np.testing.assert_allclose(history, expected, atol=0.35)
    assert history[49] == pytest.approx(-30.0 * (1 - np.exp(-k * t[49])), abs=0.35)


def test_eq6_with_the_pseudo_inverse_matches_joint_dynamics(panda) -> None:  # type: ignore[no-untyped-def]
    """Along q_dot = J^+ x_dot: J^+T tau = M_x x_ddot + C_x x_dot + G_x (central differences)."""
    dyn = panda.dynamics()
    x_dot = np.array([0.02, -0.01, 0.015, 0.05, -0.03, 0.04])
    x_ddot = np.array([0.1, 0.05, -0.08, 0.2, 0.1, -0.15])
    h = 1e-5

    def state(t: float, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # integrate q_dot = J^+ (x_dot + t x_ddot) from 0 to t with small RK4 steps
        q = q0.copy()
        steps = 20
        dt = t / steps if t else 0.0
        def f(qq: np.ndarray, tt: float) -> np.ndarray:
            return np.linalg.pinv(dyn.jacobian(qq)) @ (x_dot + tt * x_ddot)
        tt = 0.0
        for _ in range(steps if t else 0):
            k1 = f(q, tt)
            k2 = f(q + dt / 2 * k1, tt + dt / 2)
            k3 = f(q + dt / 2 * k2, tt + dt / 2)
            k4 = f(q + dt * k3, tt + dt)
            q = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            tt += dt
        return q, f(q, t)

    q0 = Q_PANDA
    qp, dqp = state(h, q0)
    qm, dqm = state(-h, q0)
    dq0 = np.linalg.pinv(dyn.jacobian(q0)) @ x_dot
    ddq = (dqp - dqm) / (2 * h)
    tau = dyn.mass_matrix(q0) @ ddq + dyn.coriolis_matrix(q0, dq0) @ dq0 + dyn.gravity(q0)
    cart = dyn.cartesian(q0, dq0)
    lhs = cart.J_inv.T @ tau
    rhs = cart.M_x @ x_ddot + cart.C_x @ x_dot + cart.G_x
    np.testing.assert_allclose(lhs, rhs, atol=1e-6)
    np.testing.assert_allclose(cart.J @ cart.J_inv, np.eye(6), atol=1e-12)


def test_posture_task_restores_the_elbow_without_moving_the_tool(panda) -> None:  # type: ignore[no-untyped-def]
    """Start off the posture in the null space: the posture task pulls the elbow back."""
    dyn = panda.dynamics()
    jac = dyn.jacobian(Q_PANDA)
    null = np.eye(7) - np.linalg.pinv(jac) @ jac
    offset = null @ np.array([0.3, 0.0, -0.3, 0.0, 0.3, 0.0, 0.0])
    q_start = Q_PANDA + offset / np.max(np.abs(offset)) * 0.1     # elbow 0.1 rad away
    target = dyn.frame_pose(q_start)
    left = {}
    for gain in (0.0, 0.02):
        ik = IKSolver(panda.dynamics(), IKConfig(max_iterations=10, posture_gain=gain))
        ik.set_posture(Q_PANDA)
        q = q_start.copy()
        for _ in range(1000):
            result = ik.solve(target, q)
            q = result.q
            assert result.converged
        np.testing.assert_allclose(dyn.frame_pose(q), target, atol=1e-5)
        j = dyn.jacobian(q)
        left[gain] = float(np.linalg.norm((np.eye(7) - np.linalg.pinv(j) @ j) @ (q - Q_PANDA)))
    assert left[0.0] > 0.05                  # no posture task: the elbow stays where it was
    assert left[0.02] < 1e-3                 # posture task: back to the start posture


@pytest.mark.parametrize('arm', ['ur5', 'panda'])
def test_closed_loop_holds_the_desired_force_on_a_public_arm(arm: str) -> None:
    """Shortened exp3 on the UR5 (6 joints) and the Panda (7), calibrated observer-fed HSMIC."""
    from sim_experiments.loading import load_scenario
    from sim_experiments.runner import run_experiment

    scn = load_scenario('exp3', (f'arm={arm}', 'controller.gain_set=sim_tuned',
                                 'controller.desired_force_n=-40', 'motion.length_m=0.04',
                                 'timing.engage_delay_s=1.0', 'timing.ramp_s=1.5',
                                 'timing.window_start_s=3.0',
                                 'observer.free_space_calibration=true'))
    run = run_experiment(scn, None, progress=False)
    t = run.series['t_s']
    fz = run.series['sensor_filtered_tool0'][:, 2]
    window = t > 3.0
    assert run.series['q'].shape[1] == (7 if arm == 'panda' else 6)
    # From about -30 N at the start to -40 N within a few newtons (short, uncalibrated run).
    assert abs(float(np.mean(fz[t < 0.5])) + 30.0) < 5.0
    assert float(np.max(np.abs(fz[window] + 40.0))) < 4.0
    last = t > t[-1] - 1.0
    assert abs(float(np.mean(fz[last])) + 40.0) < 2.0
