"""Reference time and controller start-up time with holds: pause, resume, re-engage.

The pipeline samples the planned trajectory at the *reference time* ``tau`` and runs the
force controller's start-up phases (waiting / ramp / active, :class:`StartupConfig`) at the
*controller time* ``theta``, both derived from the sample time ``t`` (time since the motion
start, from the joint-state stamps) by :class:`ReferenceClock`:

- Without holds ``tau = t`` and ``theta = t`` exactly (bit for bit).
- While holding, ``tau`` and ``theta`` do not advance (:meth:`ReferenceClock.hold`).
- :meth:`ReferenceClock.resume` after a hold shorter than ``reengage_after_s`` continues:
  ``tau`` and ``theta`` go on from where they stopped, the rate of ``tau`` ramped from 0 to 1
  over the hold's own length (a short hiccup: no velocity step, little time lost).
- After a longer hold (or when asked, e.g. after a reset or a restarted wrench source) it
  *re-engages*: the reference time resumes with its rate ramped linearly from 0 to 1 over
  ``resume_ramp_s`` (``tau = tau_h + (t - t_r)^2 / (2 R)``, then ``tau_h + t - t_r - R / 2``;
  no catch-up, no velocity step), and, when the controller had engaged before the hold, the
  controller replays its start-up ramp in ``resume_ramp_s``: ``theta = E + S (t - t_r) / R``
  (``E`` engage delay, ``S`` start-up ramp length), then ``E + S + (t - t_r - R)``. The
  caller re-anchors the reference at the measured pose and resets the controller state
  (:class:`dobhsmic.core.pipeline.ForceControlPipeline`).

:func:`scale_reference` turns a reference sampled at ``tau`` into the one seen at ``t``:
twist times the rate ``rho = dtau/dt``, acceleration ``rho^2 a + rho_dot v``.
"""

from __future__ import annotations

from enum import StrEnum
from typing import NamedTuple

from dobhsmic.core.errors import as_float
from dobhsmic.core.trajectory import CartesianReference

_STAMP_EPS_S = 1e-9
"""Stamp arithmetic tolerance (stamps are integer ns; 50 cycles of 1 ms are 0.05 s)."""


class ResumeKind(StrEnum):
    """What :meth:`ReferenceClock.resume` did."""

    NONE = 'none'
    """Not holding: nothing to resume."""
    CONTINUE = 'continue'
    """Short hold: reference and controller continue where they stopped."""
    REENGAGE = 'reengage'
    """Long (or forced) hold: rate ramp of the reference, controller start-up ramp replayed."""


class ClockSample(NamedTuple):
    """The clock at one sample.

    Attributes:
        tau_s: Reference time, s.
        rate: ``d tau / d t`` (0 while holding, ramping after a re-engage, else 1).
        rate_dot: ``d rate / d t``, 1/s.
        theta_s: Controller (start-up phase) time, s.
    """

    tau_s: float
    rate: float
    rate_dot: float
    theta_s: float


class ReferenceClock:
    """``tau`` and ``theta`` from the sample time with holds (module docstring).

    Args:
        reengage_after_s: A hold at least this long re-engages on resume (> 0), s.
        resume_ramp_s: Rate ramp of ``tau`` and replayed controller ramp (> 0), s.
        engage_delay_s: The controller's start-up delay ``E`` (>= 0), s.
        startup_ramp_s: The controller's start-up ramp ``S`` (>= 0), s.
    """

    def __init__(self, reengage_after_s: float, resume_ramp_s: float, engage_delay_s: float,
                 startup_ramp_s: float) -> None:
        self.reengage_after_s = as_float('reengage_after_s', reengage_after_s, positive=True)
        self.resume_ramp_s = as_float('resume_ramp_s', resume_ramp_s, positive=True)
        self.engage_delay_s = as_float('engage_delay_s', engage_delay_s, non_negative=True)
        self.startup_ramp_s = as_float('startup_ramp_s', startup_ramp_s, non_negative=True)
        self.reset()

    def reset(self) -> None:
        """Back to ``tau = theta = t`` (no holds)."""
        self._tau0 = 0.0        # tau = tau0 + f(t - t0)
        self._t0 = 0.0
        self._ramped = False    # f is the rate ramp (else f(x) = x)
        self._ramp_s = self.resume_ramp_s
        self._theta_follows = True
        self._theta_t0 = 0.0    # theta schedule start (when not following tau)
        self.holding = False
        self.hold_start_s = 0.0
        self._held = ClockSample(0.0, 0.0, 0.0, 0.0)
        self.reengages = 0
        self.plain = True
        """True until the first hold: ``tau = theta = t`` (callers may skip :meth:`sample`)."""

    # ------------------------------------------------------------------ evaluation

    def _tau(self, t_s: float) -> tuple[float, float, float]:
        x = t_s - self._t0
        if not self._ramped:
            return self._tau0 + x, 1.0, 0.0
        ramp = self._ramp_s
        if x < ramp:
            x = max(x, 0.0)
            return self._tau0 + 0.5 * x * x / ramp, x / ramp, 1.0 / ramp
        return self._tau0 + x - 0.5 * ramp, 1.0, 0.0

    def _theta(self, t_s: float, tau_s: float) -> float:
        if self._theta_follows:
            return tau_s
        x = t_s - self._theta_t0
        e, s, r = self.engage_delay_s, self.startup_ramp_s, self.resume_ramp_s
        if x < r:
            return e + s * max(x, 0.0) / r
        return e + s + (x - r)

    def sample(self, t_s: float) -> ClockSample:
        """The clock at sample time ``t_s`` (frozen while holding)."""
        if self.holding:
            return self._held
        tau, rate, rate_dot = self._tau(t_s)
        return ClockSample(tau, rate, rate_dot, self._theta(t_s, tau))

    # ------------------------------------------------------------------ holds

    def hold(self, t_s: float) -> None:
        """Hold at ``t_s`` (idempotent while holding): ``tau`` and ``theta`` stop."""
        if self.holding:
            return
        current = self.sample(t_s)
        self._held = ClockSample(current.tau_s, 0.0, 0.0, current.theta_s)
        self.holding = True
        self.plain = False
        self.hold_start_s = t_s

    def resume(self, t_s: float, *, reengage: bool = False) -> tuple[ResumeKind, float]:
        """End a hold at ``t_s``.

        Args:
            t_s: Sample time of the first cycle after the hold, s.
            reengage: Re-engage whatever the hold length.

        Returns:
            ``(kind, hold_length_s)``.
        """
        if not self.holding:
            return ResumeKind.NONE, 0.0
        length = max(t_s - self.hold_start_s, 0.0)
        self.holding = False
        held = self._held
        if length < self.reengage_after_s - _STAMP_EPS_S and not reengage:
            if not self._theta_follows:
                self._theta_t0 += length           # theta goes on where it stopped
            ramp = min(length, self.resume_ramp_s)
            if ramp > _STAMP_EPS_S:                # tau from where it stopped, rate ramped
                self._tau0, self._t0, self._ramped, self._ramp_s = held.tau_s, t_s, True, ramp
            else:
                self._t0 += length
            return ResumeKind.CONTINUE, length
        self._tau0, self._t0, self._ramped = held.tau_s, t_s, True
        self._ramp_s = self.resume_ramp_s
        if held.theta_s >= self.engage_delay_s:     # the controller had engaged
            self._theta_follows = False
            self._theta_t0 = t_s
        self.reengages += 1
        return ResumeKind.REENGAGE, length


def scale_reference(reference: CartesianReference, rate: float,
                    rate_dot: float) -> CartesianReference:
    """The reference seen at ``t`` when sampled at ``tau(t)`` (module docstring).

    Args:
        reference: Sampled at ``tau``.
        rate: ``d tau / d t``.
        rate_dot: ``d rate / d t``, 1/s.

    Returns:
        ``reference`` itself when ``rate == 1`` and ``rate_dot == 0``, else the scaled copy.
    """
    if rate == 1.0 and rate_dot == 0.0:
        return reference
    twist = reference.twist_tool0
    return CartesianReference(reference.pose, twist * rate,
                              reference.accel_tool0 * (rate * rate) + twist * rate_dot)

