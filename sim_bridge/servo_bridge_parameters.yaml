# Parameters of the `servo_bridge` node (sim_bridge/servo_bridge_node.py), in the format of
# generate_parameter_library (loaded by dobhsmic/nodes/parameters.py). README.md's parameter
# tables are generated from this file.
servo_bridge:
  scenario:
    type: string
    default_value: exp3
    description: "scenario name (config/scenarios/NAME.yaml) or file: world, initial pose,
      profile and seed"
    read_only: true
    validation: {not_empty<>: []}
  profile:
    type: string
    default_value: ''
    description: simulation profile name or file ('' = the scenario's)
    read_only: true
  seed:
    type: int
    default_value: -1
    description: random seed (-1 = the scenario's)
    read_only: true
    validation: {bounds<>: [-1, 2147483647]}
  mode:
    type: string
    default_value: lockstep
    description: lockstep (deterministic, waits for each command) or realtime (wall-clock
      paced)
    read_only: true
    validation: {one_of<>: [lockstep, realtime]}
  joint_names:
    type: string_array
    default_value: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
    description: "joint order of commands and joint states (for a scenario's other arm the
      default means that arm's joints; extra joints such as a gripper's follow in
      /joint_states)"
    read_only: true
    validation: {not_empty<>: [], unique<>: []}
  publish_robot_description:
    type: bool
    default_value: true
    description: "publish the nominal model's URDF on the latched /robot_description (as
      robot_state_publisher does) for nodes started with robot_description_timeout_s > 0"
    read_only: true
  q_initial:
    type: double_array
    default_value: []
    unit: rad
    description: initial joint positions ([] = the scenario's contact pose)
    read_only: true
  duration_s:
    type: double
    default_value: 0.0
    unit: s
    description: sim time after which the run ends (0 = never)
    validation: {gt_eq<>: 0.0}
  on_finish:
    type: string
    default_value: exit
    description: "at duration_s: exit the process, or stay idle"
    validation: {one_of<>: [exit, idle]}
  finish_linger_s:
    type: double
    default_value: 0.5
    unit: s
    description: "on_finish exit: keep the node alive this long after the final state so
      reliable deliveries complete"
    validation: {bounds<>: [0.0, 60.0]}
  ft_publish_divisor:
    type: int
    default_value: 1
    description: publish /ft_sensor/wrench every N cycles
    validation: {bounds<>: [1, 1000]}
  contact_publish_divisor:
    type: int
    default_value: 1
    description: publish ~/contact_wrench every N cycles
    validation: {bounds<>: [1, 1000]}
  lockstep_timeout_s:
    type: double
    default_value: 1.0
    unit: s
    description: "lockstep: wall time to wait for a command before holding the last one"
    validation: {bounds<>: [0.001, 600.0]}
  min_subscribers:
    type: int
    default_value: 2
    description: "lockstep start-up: matched /joint_states subscriptions to wait for"
    read_only: true
    validation: {bounds<>: [0, 100]}
  startup_timeout_s:
    type: double
    default_value: 30.0
    unit: s
    description: "start-up: wall time to wait for subscribers and for the first command"
    read_only: true
    validation: {bounds<>: [0.0, 3600.0]}
  startup_settle_s:
    type: double
    default_value: 0.3
    unit: s
    description: "start-up: wall time without a change of the matched subscriptions before
      the first cycle"
    read_only: true
    validation: {bounds<>: [0.0, 60.0]}
  late_tolerance_s:
    type: double
    default_value: 0.001
    unit: s
    description: "realtime: a cycle starting later than this after its deadline counts as
      late"
    validation: {bounds<>: [0.0, 1.0]}
  command_timeout_cycles:
    type: int
    default_value: 20
    description: "realtime: this many cycles without a new command are reported as a late or
      dead controller (log once, reminders, summary, /diagnostics)"
    read_only: true
    validation: {bounds<>: [1, 1000000]}
  realtime:
    priority:
      type: int
      default_value: 0
      description: SCHED_FIFO priority of the node's process, every thread (0 = normal
        scheduling); where not permitted a warning and normal scheduling
      read_only: true
      validation: {bounds<>: [0, 99]}
    cpus:
      type: string
      default_value: ''
      description: "CPUs the node's process is confined to, e.g. '1' or '0,1' ('' = any)"
      read_only: true
    lock_memory:
      type: bool
      default_value: false
      description: mlockall the process's memory (no page faults in the loop); where not
        permitted a warning
      read_only: true
