"""Sensor-free identification of the arm: friction law, inertial base parameters, ripple.

One concept per module:

* :mod:`.robot_interface`: the robot the procedure drives (joint command in, joint sample
  out) and the recording of a run;
* :mod:`.trajectory`: sampled joint trajectories and their building blocks;
* :mod:`.limits`: joint, speed, acceleration, torque and workspace limits, the plan check;
* :mod:`.execution`: running a trajectory with run-time safety checks and a safe stop;
* :mod:`.friction_sweeps`, :mod:`.friction_fit`, :mod:`.friction_law`: constant-velocity
  sweeps, friction per speed level, eq. 2 / Stribeck law;
* :mod:`.ripple`: motor torque ripple of the effort signal;
* :mod:`.base_parameters`, :mod:`.excitation`, :mod:`.inertial_fit`: joint-torque
  regressor, base-parameter reduction, excitation planning, least squares;
* :mod:`.model_file`: the identified-model file the observer and controller load;
* :mod:`.settings`, :mod:`.procedure`: all settings and the procedure itself.
"""

from dobhsmic.core.identification.errors import (
    IdentificationError,
    PlanningError,
    ProcedureAbortedError,
)
from dobhsmic.core.identification.friction_law import FrictionLaw
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.procedure import (
    IdentificationRun,
    identify,
    plan_identification,
    run_identification,
)
from dobhsmic.core.identification.ripple import RippleModel
from dobhsmic.core.identification.robot_interface import JointRobot, JointSample, Recording
from dobhsmic.core.identification.settings import IdentificationSettings

__all__ = [
    'FrictionLaw', 'IdentificationError', 'IdentificationRun', 'IdentificationSettings',
    'IdentifiedModel', 'JointRobot', 'JointSample', 'PlanningError', 'ProcedureAbortedError',
    'Recording', 'RippleModel', 'identify', 'plan_identification', 'run_identification',
]
