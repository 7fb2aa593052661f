# Parameters of the `servo_bridge` node (sim_bridge/servo_bridge_node.py).
servo_bridge:
  ros__parameters:
    scenario: exp3                   # config/scenarios/exp3.yaml: world, start pose, profile, seed
    profile: ''                      # '' = the scenario's profile
    seed: -1                         # -1 = the scenario's seed
    mode: lockstep                   # lockstep | realtime
    joint_names: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
    q_initial: []                    # [] = the scenario's contact pose
    duration_s: 0.0                  # sim time after which the run ends (0 = never)
    on_finish: exit                  # exit | idle
    finish_linger_s: 0.5             # exit: stay alive this long after the final state
    ft_publish_divisor: 1
    contact_publish_divisor: 1
    lockstep_timeout_s: 1.0          # wall time to wait for a command before holding
    min_subscribers: 2               # start-up: observer + controller on /joint_states
    startup_timeout_s: 30.0
    startup_settle_s: 0.3
    startup_resend_s: 0.5
    late_tolerance_s: 0.001
