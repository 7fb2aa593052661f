# Overrides of the `hsmic_controller` node's parameters (dobhsmic run and launch/sim.launch.py
# load this file). Every parameter, its default, unit and constraints:
# dobhsmic/nodes/hsmic_controller_parameters.yaml (README.md, "Parameters"). The defaults are
# the simulated cell's (the paper's gain set, -40 N, exp. 1-3 motion), so no controller
# parameter is overridden here; add `name: value` lines under ros__parameters to change one.
#
# use_sim_time: the controller compares the input stamps with its clock (max_input_age_s).
# The simulator stamps sim time and publishes /clock, so with it the controller runs on
# /clock (`ros2 run dobhsmic hsmic_controller --ros-args --params-file config/controller.yaml`
# engages as `dobhsmic run` and the launch file do). With a real arm (stamps in system time)
# set it false: `-p use_sim_time:=false` after the file, or remove the line.
hsmic_controller:
  ros__parameters:
    use_sim_time: true
