# The config stage 3's iteration 17250 (shipped in session 19) trained under, without our ramps (gap.gap_m,
# gap.pit_depth_m, the stones' pit depth and size ramps): the paper's Table IV levels, 1 m pits everywhere, 50 cm
# stones. For `jumper-train eval --config` of the paper rows of the card. Written from the checkpoint's config
# (models/policies/stage3/checkpoint.pt); tests/jumper_train/test_eval.py keeps the two equal but for the ramps.
actor_ema_decay: 0.99
baseline: jumper
checkpoint_every_s: 300.0
dense_rewards:
- name: out_platform
  params:
    distance_m: 3.0
  term: null
  weight: 10.0
- name: goal_proximity_exp
  params: {}
  term: null
  weight: 0.5
env:
  action_clip: 10.0
  action_latency_s:
  - 0.0
  - 0.012
  action_scale: 0.3
  backend: mujoco
  commands:
    ang_vel_z_radps:
    - -0.5
    - 0.5
    goal_offset_x_m:
    - 0.0
    - 2.0
    goal_speed_mps: 0.75
    heading_control: false
    heading_gain: 1.0
    heading_rad:
    - 0.0
    - 0.0
    heading_stiffness: 0.5
    lin_vel_x_mps:
    - 0.0
    - 0.0
    lin_vel_y_mps:
    - 0.0
    - 0.0
    resample_s: 10.0
    type: goal
    zero_fraction: 1.0
  curriculum:
    axes: 2
    demote_after: 2
    enabled: true
    init_max_level: 1
    n_levels: 10
    promote_after: 2
    solved_to_random_level: true
  envelope:
    max_base_height_m: 1.2
    max_pitch_rad: 2.4
    max_roll_rad: 1.0
    min_base_height_m: 0.08
    min_pitch_rad: -0.5
  episode_length_s: 20.0
  height_grid_body:
    cols: 11
    offset_x_m: 0.0
    offset_y_m: 0.0
    resolution_m: 0.1
    rows: 17
  height_grid_foot:
    cols: 9
    offset_x_m: 0.0
    offset_y_m: 0.0
    resolution_m: 0.05
    rows: 9
  init:
    joint_noise_rad: 0.05
    random_initial_episode_step: true
    settle_kd: 1.0
    settle_kp: 40.0
    settle_s: 2.0
    settled_stand_fraction: 0.5
    xy_noise_m: 0.0
    yaw_range_rad: 0.2
  metrics:
    front_target_height_m: 0.15
    hold_min_pitch_deg: 45.0
    hold_window_s: 5.0
    min_progress_fraction: 0.5
    rear_target_height_m: 0.5
  n_envs: 512
  n_threads: 2
  observation:
  - clip: null
    history: 1
    name: base_ang_vel
    params: {}
    scale: 0.25
  - clip: null
    history: 1
    name: projected_gravity
    params: {}
    scale: 1.0
  - clip: null
    history: 1
    name: goal_command
    params:
      max_distance_m: 10.0
    scale: 1.0
  - clip: null
    history: 1
    name: joint_pos_rel
    params: {}
    scale: 1.0
  - clip: null
    history: 1
    name: joint_vel
    params: {}
    scale: 0.05
  - clip: null
    history: 1
    name: last_action
    params: {}
    scale: 1.0
  - clip: 1.0
    history: 1
    name: height_body
    params: {}
    scale: 1.0
  - clip: 1.0
    history: 1
    name: height_foot
    params: {}
    scale: 1.0
  physics:
    decimation: 5
    kd: 0.5
    kp: 35.0
    timestep_s: 0.004
  privileged_critic: true
  randomization:
    armature_scale:
    - 1.0
    - 1.05
    base_com_offset_m: 0.0
    enabled: true
    floor_friction:
    - 0.4
    - 1.0
    frictionloss_scale:
    - 0.9
    - 1.1
    link_mass_scale:
    - 0.9
    - 1.1
    torso_mass_add_kg:
    - -1.0
    - 1.0
  rewards:
  - name: goal_velocity
    params:
      full_in_goal: true
    term: null
    weight: 1.5
  - name: goal_heading_exp
    params:
      full_in_goal: true
    term: null
    weight: 0.5
  - name: goal_still_exp
    params:
      std_mps: 0.5
    term: null
    weight: 1.0
  - name: termination
    params: {}
    term: null
    weight: -200.0
  - name: out_bound
    params: {}
    term: null
    weight: 200.0
  - name: lin_vel_z_l2
    params: {}
    term: null
    weight: -0.5
  - name: ang_vel_xy_l2
    params: {}
    term: null
    weight: -0.05
  - name: orientation_l2
    params:
      gravity_target:
      - 1.0
      - 0.0
      - 0.0
    term: null
    weight: -0.25
  - name: joint_torques_l2
    params: {}
    term: null
    weight: -1.0e-05
  - name: action_rate_l2
    params: {}
    term: null
    weight: -0.01
  - name: action_smoothness_l2
    params: {}
    term: null
    weight: -0.01
  - name: joint_power_l1
    params: {}
    term: null
    weight: -2.0e-05
  - name: joint_acc_l2
    params: {}
    term: null
    weight: -2.5e-07
  - name: joint_deviation_l2
    params: {}
    term: null
    weight: -0.01
  - name: collision_count
    params: {}
    term: null
    weight: -10.0
  - name: non_stance_contact_count
    params: {}
    term: null
    weight: -0.25
  - name: stumble
    params: {}
    term: null
    weight: -1.0
  - name: feet_edge
    params:
      threshold_m: 0.02
    term: null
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
    params:
      hold_s: 5.0
  terrain:
    kind_weights:
    - 1.0
    - 2.0
    kinds:
    - T5_gap
    - T6_stones
    params:
      collision: boxes
      gap:
        start_platform_m: 4.0
      goal_length_m: 2.0
      stones:
        start_platform_m: 4.0
      tile_size_x_m: 11.0
      tile_size_y_m: 4.0
    seed: 0
    stones_2d: true
iterations: 18000
jumpstart:
  final_patch_decay_iterations: 2500
  interval_iterations: 800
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
  clipped_value_loss: true
  critic_on_guide_steps: true
  desired_kl: 0.01
  entropy_coef: 0.002
  gamma: 0.99
  guide_imitation_coef: 0.05
  lam: 0.95
  learning_rate: 0.001
  lr_max: 0.01
  lr_min: 1.0e-05
  max_grad_norm: 1.0
  n_epochs: 5
  n_minibatches: 4
  normalize_advantages: true
  schedule: adaptive
  value_coef: 1.0
seed: 1
snapshot_every_iterations: 125
stage: 3
torch_threads: 1
