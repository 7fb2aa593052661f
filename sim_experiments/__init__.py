"""The simulation experiment harness of dobhsmic: the paper's experiments on the simulated arm.

Scenarios (:mod:`sim_experiments.scenario`, read by :mod:`sim_experiments.loading`), the
in-process runner (:mod:`sim_experiments.runner`), the same scenario through the three ROS
nodes (:mod:`sim_experiments.ros_run`), the run's outputs (bag, plots, metrics), the
simulation runs of the free-space calibration and the iterative compensation, the report
(:mod:`sim_experiments.report`) and the ``dobhsmic`` command (:mod:`sim_experiments.cli`).
It uses the simulated hardware (:mod:`sim_bridge`) and the algorithm core; neither imports it.
"""
