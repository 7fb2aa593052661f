"""The controller's command and ~/state messages: layouts and the state vector."""

from __future__ import annotations

import numpy as np

from dobhsmic.core.force_controller import ControllerStep
from dobhsmic.core.pipeline import PipelineOutput
from dobhsmic.core.supervisor import PHASE_CODES, REASON_CODES, STATE_LABELS
from dobhsmic.nodes.controller_messages import command_message, state_message, state_values


def _output(step: ControllerStep | None, mode: str, reason: str) -> PipelineOutput:
    return PipelineOutput(q_command=np.zeros(6), pose_command=np.eye(4), controller_step=step,
                          ik_status='skipped', flags=frozenset(), offset_tool0=np.zeros(6),
                          reference=None, mode=mode, reason=reason, tau_s=0.25)


def test_layouts() -> None:
    cmd = command_message(7)
    assert (cmd.layout.dim[0].label, cmd.layout.dim[0].size) == ('joints', 7)
    state = state_message()
    assert state.layout.dim[0].label.split(',') == list(STATE_LABELS)
    assert state.layout.dim[0].size == len(STATE_LABELS) == 17


def test_state_values_of_a_controller_step() -> None:
    step = ControllerStep(delta_tool0=np.zeros(6),
                          force_error_n=np.array([0.0, 0.0, -2.5, 0.0, 0.0, 0.0]),
                          s=np.arange(6.0), z=np.arange(6.0) + 10.0, phase='active')
    v = state_values(_output(step, 'active', ''), 1.5)
    assert v[0] == -2.5                                   # the fz error of a 6-vector
    np.testing.assert_array_equal(v[1:7], np.arange(6.0))
    np.testing.assert_array_equal(v[7:13], np.arange(6.0) + 10.0)
    assert (v[13], v[14], v[15], v[16]) == (PHASE_CODES['active'], 0, 0.25, 1.5)


def test_state_values_of_a_hold() -> None:
    v = state_values(_output(None, 'hold', 'wrench_stale'), 2.0)
    np.testing.assert_array_equal(v[:13], np.zeros(13))
    assert v[13] == PHASE_CODES['hold'] and v[14] == REASON_CODES['wrench_stale']
    assert v[16] == 2.0
