"""dobhsmic.core.joint_map: joints picked by name from any JointState-like message."""

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError, InputError
from dobhsmic.core.joint_map import JointStateMap, MissingJointError

ARM = ('j1', 'j2', 'j3')


def test_any_order_and_extra_joints_are_picked_by_name() -> None:
    jmap = JointStateMap(ARM)
    names = ['finger_1', 'j3', 'j1', 'finger_2', 'j2']
    values = [10.0, 3.0, 1.0, 20.0, 2.0]
    np.testing.assert_array_equal(jmap.pick(names, values), [1.0, 2.0, 3.0])
    # The cached index gives the same answer for the next message with the same names.
    np.testing.assert_array_equal(jmap.pick(names, [0.0, 6.0, 4.0, 0.0, 5.0]), [4.0, 5.0, 6.0])


def test_model_order_message_is_copied_not_aliased() -> None:
    jmap = JointStateMap(ARM)
    values = np.array([1.0, 2.0, 3.0])
    out = jmap.pick(ARM, values)
    out[0] = 99.0
    assert values[0] == 1.0


def test_missing_joint_names_the_missing_joint() -> None:
    jmap = JointStateMap(ARM)
    with pytest.raises(MissingJointError, match=r"missing \['j2'\]"):
        jmap.pick(['j1', 'j3', 'finger'], [1.0, 3.0, 0.0])
    assert issubclass(MissingJointError, InputError)


def test_field_length_and_duplicates_are_rejected() -> None:
    jmap = JointStateMap(ARM)
    with pytest.raises(InputError, match='expected 3 values'):
        jmap.pick(['j1', 'j2', 'j3'], [1.0, 2.0])
    with pytest.raises(InputError, match='twice'):
        jmap.indices(['j1', 'j1', 'j2', 'j3'])
    with pytest.raises(ConfigError, match='unique'):
        JointStateMap(['a', 'a'])
