# config/train/stage3.yaml of session 10 (the paper's contact rule: the stance leg's links may touch) without the
# trench ramps (gap.gap_m, gap.pit_depth_m, stones.pit_depth_m): the paper's Table IV levels, 1 m pits
# everywhere. For `jumper-train eval --config` of the paper rows.
checkpoint_every_s: 300
dense_rewards:
- name: out_platform
  params:
    distance_m: 3.0
  weight: 10.0
- name: goal_proximity_exp
  weight: 0.5
env:
  action_clip: 10.0
  action_latency_s:
  - 0.0
  - 0.008
  action_scale: 0.3
  commands:
    ang_vel_z_radps:
    - -0.5
    - 0.5
    goal_speed_mps: 0.5
    heading_gain: 1.0
    type: goal
  curriculum:
    axes: 2
    demote_after: 2
    enabled: true
    init_max_level: 1
    n_levels: 10
    promote_after: 2
  envelope:
    max_base_height_m: 1.2
    max_pitch_rad: 2.4
    max_roll_rad: 1.0
    min_base_height_m: 0.08
    min_pitch_rad: -0.5
  episode_length_s: 20.0
  height_grid_body:
    cols: 11
    resolution_m: 0.1
    rows: 17
  height_grid_foot:
    cols: 9
    resolution_m: 0.05
    rows: 9
  init:
    joint_noise_rad: 0.05
    random_initial_episode_step: true
    settled_stand_fraction: 0.5
    yaw_range_rad: 0.2
  n_envs: 512
  n_threads: 2
  observation:
  - name: base_ang_vel
    scale: 0.25
  - name: projected_gravity
  - name: goal_command
  - name: joint_pos_rel
  - name: joint_vel
    scale: 0.05
  - name: last_action
  - clip: 1.0
    name: height_body
  - clip: 1.0
    name: height_foot
  physics:
    decimation: 5
    kd: 0.5
    kp: 35.0
    timestep_s: 0.004
  privileged_critic: true
  rewards:
  - name: goal_velocity
    weight: 1.5
  - name: goal_heading_exp
    weight: 0.5
  - name: termination
    weight: -200.0
  - name: out_bound
    weight: 200.0
  - name: lin_vel_z_l2
    weight: -0.5
  - name: ang_vel_xy_l2
    weight: -0.05
  - name: orientation_l2
    params:
      gravity_target:
      - 1.0
      - 0.0
      - 0.0
    weight: -0.25
  - name: joint_torques_l2
    weight: -1.0e-05
  - name: action_rate_l2
    weight: -0.01
  - name: action_smoothness_l2
    weight: -0.01
  - name: joint_power_l1
    weight: -2.0e-05
  - name: joint_acc_l2
    weight: -2.5e-07
  - name: joint_deviation_l2
    weight: -0.01
  - name: collision_count
    weight: -10.0
  - name: non_stance_contact_count
    weight: -0.25
  - name: stumble
    weight: -1.0
  - name: feet_edge
    weight: -1.0
  stance_leg: FL
  terminations:
  - name: bad_orientation
    params:
      min_up_z: -0.25
  - name: illegal_contact
    params:
      groups:
      - base
      - FR_hip
      - RR_hip
      - RL_hip
      - FR_thigh
      - RR_thigh
      - RL_thigh
      - FR_calf
      - RR_calf
      - RL_calf
  - name: non_stance_foot_contact
    params:
      grace_steps: 150
  - name: fell_in_pit
    params:
      min_z_m: -0.3
  - name: goal_reached
  terrain:
    kinds:
    - T5_gap
    - T6_stones
    params:
      collision: boxes
      gap:
        start_platform_m: 4.0
      stones:
        start_platform_m: 4.0
      tile_size_x_m: 10.0
      tile_size_y_m: 4.0
    seed: 0
    stones_2d: true
iterations: 3000
jumpstart:
  final_patch_decay_iterations: 2500
  m_paper_iterations: 300
  n0_patches: 4
  n_paper_envs: 4096
  patch_len: 25
network:
  activation: elu
  actor_hidden:
  - 256
  - 128
  - 64
  critic_hidden:
  - 256
  - 128
  - 64
  init_noise_std: 1.0
ppo:
  bf16_autocast: true
  clip: 0.2
  critic_on_guide_steps: true
  desired_kl: 0.01
  entropy_coef: 0.005
  gamma: 0.99
  guide_imitation_coef: 0.05
  lam: 0.95
  learning_rate: 0.001
  max_grad_norm: 1.0
  n_epochs: 5
  n_minibatches: 4
  schedule: adaptive
  value_coef: 1.0
seed: 1
snapshot_every_iterations: 250
stage: 3
