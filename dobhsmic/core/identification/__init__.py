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

Import from the modules (the package itself imports nothing, so the observer can use the
friction law and the ripple model without loading the procedure).
"""
