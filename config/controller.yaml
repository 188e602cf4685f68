# jumper_policy controller: a ROS 2 parameter file (--ros-args --params-file config/controller.yaml); the pure core
# reads the same file with jumper_policy.config.load_config (unknown keys are an error in both).
controller:
  ros__parameters:
    policy_path: ""              # "": share/jumper_policy/models/policies/stage3/policy.onnx, else the highest stage
    control_period_s: 0.0        # 0: the policy's own period (its contract); > 0 must agree with the contract
    autostart: false             # true: PASSIVE -> STAND -> POLICY by itself once the sensors are fresh
    stand_duration_s: 2.0        # measured pose -> default pose interpolation time
    stand_kp: 40.0               # N*m/rad, STAND gains
    stand_kd: 1.0                # N*m*s/rad
    damping_kd: 1.0              # PASSIVE / DAMPING: kp = 0, this kd
    status_period_s: 0.1         # ControllerStatus and diagnostics (also published on every mode change)
    sim_clock_timeout_s: 3.0     # use_sim_time: wall s without /clock moving (sim died or paused) -> DAMPING; 0: never
    expected_stage: -1           # -1: accept any stage
    expected_command_type: ""    # "velocity" | "goal" | "": accept either
    stance_leg: FL               # must equal the policy's designated stance leg
    rearm_on_new_episode: false  # simulation only: a new sim episode counts as the reset out of DAMPING (not e-stop)
    cmd_vel_limits: [1.0, 0.5, 1.0]  # |vx| m/s, |vy| m/s, |wz| rad/s: /cmd_vel is clipped to these
    cmd_vel_deadband: [0.0, 0.0, 0.05]  # |component| below this reads as 0 (joystick rest noise keeps the heading hold)
    realtime_priority: 0         # 1..99: SCHED_FIFO for the control thread (needs CAP_SYS_NICE); 0: normal scheduling
    robot:                       # Unitree Go2 (jumper_sim/robot.py holds the same numbers for the simulator)
      joint_names: [FR_hip_joint, FR_thigh_joint, FR_calf_joint, FL_hip_joint, FL_thigh_joint, FL_calf_joint,
                    RR_hip_joint, RR_thigh_joint, RR_calf_joint, RL_hip_joint, RL_thigh_joint, RL_calf_joint]
      joint_lower_rad: [-1.0472, -1.5708, -2.7227, -1.0472, -1.5708, -2.7227,
                        -1.0472, -0.5236, -2.7227, -1.0472, -0.5236, -2.7227]
      joint_upper_rad: [1.0472, 3.4907, -0.83776, 1.0472, 3.4907, -0.83776,
                        1.0472, 4.5379, -0.83776, 1.0472, 4.5379, -0.83776]
      torque_limits_nm: [23.7, 23.7, 45.43, 23.7, 23.7, 45.43, 23.7, 23.7, 45.43, 23.7, 23.7, 45.43]
      default_joint_pos: [0.0, 0.9, -1.8, 0.0, 0.9, -1.8, 0.0, 0.9, -1.8, 0.0, 0.9, -1.8]
    supervisor:
      stale_joint_periods: 3.0   # joint states older than 3 control periods -> DAMPING
      stale_imu_periods: 3.0
      stale_heightmap_s: 0.2     # heightmaps arrive slower than the control rate
      stale_odom_s: 0.2
      quat_norm_tolerance: 0.05  # IMU quaternions within 5 % of unit norm are normalised, others rejected
      enforce_envelope: true     # the attitude/height envelope of the policy's stage
    topics:
      joint_states: /joint_states
      imu: /imu
      height_body: /heightmap/body
      height_foot: /heightmap/foot
      odom: /odom
      cmd_vel: /cmd_vel
      goal_pose: /goal_pose
      estop: /estop
      episode_status: /episode_status
      joint_command: /joint_command
      controller_status: /controller_status
      diagnostics: /diagnostics
      set_mode: /controller/set_mode
