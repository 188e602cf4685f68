# sim_node (jumper_sim/jumper_sim/node.py): a ROS 2 parameter file (--ros-args --params-file config/sim.yaml).
# Every key has the same default in code (jumper_sim.config.SimNodeConfig; tests/jumper_sim/test_node_config.py
# checks that this file equals the defaults); unknown keys and bad values stop the node with one line naming them.
sim_node:
  ros__parameters:
    terrain: plane               # plane | T1_balancing | T2_hopping | T3_rough | T4_slope | T4_stairs | T5_gap | T6_stones
    level: 0                     # 0..9 (plane: 0)
    seed: 0
    terrain_config_path: ""      # "": config/terrain.yaml
    heightmap_config_path: ""    # "": config/terrain.yaml, section heightmaps
    clock_mode: realtime         # realtime (paced to the wall clock) | lockstep (as fast as possible, /clock)
    real_time_factor: 1.0        # realtime: sim seconds per wall second
    lockstep_period_s: 0.0       # lockstep: > 0 waits for a new JointCommand after each period of sim time ...
    lockstep_timeout_s: 1.0      # ... at most this long (wall s), then runs on (also before the first command)
    start_paused: false
    step_count: 10               # physics steps per call of the step service (while paused)
    command_timeout_s: 0.1       # s of sim time without a JointCommand -> damping (kp 0, sim.damping_kd)
    joint_state_rate_hz: 500.0   # rates in sim time, rounded to whole physics steps
    imu_rate_hz: 500.0
    heightmap_rate_hz: 50.0
    odom_rate_hz: 50.0
    clock_rate_hz: 500.0
    episode_status_rate_hz: 10.0 # plus at once on a termination or reset
    world_frame: odom
    base_frame: base
    imu_frame: imu
    heightmap_frame: base_yaw
    viewer: false                # MuJoCo's viewer (needs a DISPLAY)
    video_path: ""               # e.g. /tmp/sim.gif (.gif or .webp), written at shutdown; needs MUJOCO_GL=egl
    video_fps: 25.0
    publish_course_goal: false   # true: the course's goal on topics.goal_pose (a goal-reaching policy's target)
    topics:
      joint_states: /joint_states
      imu: /imu
      height_body: /heightmap/body
      height_foot: /heightmap/foot
      odom: /odom
      episode_status: /episode_status
      goal_pose: /goal_pose
      joint_command: /joint_command
      real_time_factor: /sim/real_time_factor
      reset_service: /sim/reset
      pause_service: /sim/pause
      step_service: /sim/step
    sim:
      damping_kd: 1.0            # N*m*s/rad, damping after a command timeout
      hold_start_pose: true      # PD-hold the start pose until the first JointCommand of an episode
      physics:
        timestep_s: 0.002        # 500 Hz physics (the trainer uses 0.004 with decimation 5)
        decimation: 1            # sim_node steps one physics step at a time
        kp: 35.0                 # gains of the start-pose hold; JointCommands bring their own
        kd: 0.5
        integrator: implicitfast
        cone: pyramidal
        solver: Newton
        iterations: 10
        ls_iterations: 6
        impratio: 1.0
        foot_condim: 3
        foot_friction: 0.8
        foot_solimp: [0.015, 1.0, 0.031]  # Menagerie's soft foot: ~16 mm sinkage standing
        floor_friction: 1.0
      termination:
        stance_leg: FL           # the designated stance foot (foot heightmap centre)
        allowed_feet: [FR, FL, RR, RL]   # feet allowed to touch the ground; others are forbidden contacts
        allowed_feet_grace_s: 0.0  # episode s before the others count (stage 1 check: controller STAND 2 s + trainer's 3 s)
        min_base_height_m: 0.08  # base height above the terrain below it
        min_up_z: -0.25          # world z of the body up axis; a handstand has ~0, so 0 would end it (trainer: -0.25)
        forbidden_contact: true  # base, hips, thighs, calves touching the ground end the episode
        stance_leg_may_touch: false  # true: not the stance leg's (the paper's rule; stage 3's contract says so)
        bounds_m: 0.0            # > 0: |x|, |y| from the start beyond this ends the episode (terrains: their edges)
        time_out_s: 0.0          # > 0: episode length limit
        max_drop_below_start_m: 0.3  # base this far below the start ground (fell into a T5/T6 pit) -> fall
        goal_hold_s: 0.0         # the goal counts once the base stayed this long in the goal region (0: on entering)
      sim2real:
        enabled: false           # sensor noise, action latency and domain randomisation, all off by default
        joint_pos_noise_rad: 0.01
        joint_vel_noise_rad_s: 0.2
        gyro_noise_rad_s: 0.02
        accel_noise_m_s2: 0.1
        quat_noise_rad: 0.01
        action_latency_s: 0.01
        domain_randomization: true
        randomization:           # MuJoCo Playground Go1 ranges
          friction: [0.4, 1.0]
          frictionloss_scale: [0.9, 1.1]
          armature_scale: [1.0, 1.05]
          base_com_offset_m: 0.05
          link_mass_scale: [0.9, 1.1]
          base_mass_offset_kg: 1.0
          init_joint_noise_rad: 0.05
