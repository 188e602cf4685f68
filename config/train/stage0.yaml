# Stage 0: the bipedal prior. Handstand on the FRONT legs, rear legs in the air (paper Sec. III-B: pi^(0)).
# The body pitches nose-down: body x points to the ground, so gravity in the base frame is +x (g_target (1,0,0))
# and Playground's orientation kernel (0.5 (x_body . -z) + 0.5)^2 is 1 in exactly that pose.
# Plain PPO (no guide). Rewards: Playground Go1 Handstand + paper Table I posture/smoothness terms.
stage: 0
iterations: 3000
seed: 1
checkpoint_every_s: 300
snapshot_every_iterations: 250   # every 250 iterations: snapshots/policy_itNNNNN.onnx + checkpoint_itNNNNN.pt
env:
  n_envs: 512
  n_threads: 2
  episode_length_s: 10.0          # 500 steps at 50 Hz (Playground Handstand)
  physics: {timestep_s: 0.004, decimation: 5, kp: 35.0, kd: 0.5}   # 250 Hz physics, 50 Hz control
  stance_leg: FL
  # the ROS loop delivers a command ~3 ms after its sensors (bench_controller); a stage-0 policy trained at 0 ms fell
  # in 1/3 of closed-loop starts at 3-4 ms (jumper-train sim2sim). Drawn per episode: 0, 4 or 8 ms.
  action_latency_s: [0.0, 0.008]
  action_scale: 0.3               # Playground Handstand
  action_clip: 10.0
  observation:                    # o_prop (45), paper Sec. V-B
    - {name: base_ang_vel, scale: 0.25}
    - {name: projected_gravity}
    - {name: velocity_command}
    - {name: joint_pos_rel}
    - {name: joint_vel, scale: 0.05}
    - {name: last_action}
  privileged_critic: true
  commands: {type: velocity, zero_fraction: 1.0}
  init: {joint_noise_rad: 0.05, yaw_range_rad: 3.14159, random_initial_episode_step: true}
  envelope: {max_roll_rad: 1.0, min_pitch_rad: -0.5, max_pitch_rad: 2.4, min_base_height_m: 0.08, max_base_height_m: 1.0}
  rewards:
    # Playground Go1 Handstand
    - {name: base_height_exp, weight: 1.0, params: {target_m: 0.55}}
    - {name: handstand_orientation_sq, weight: 1.0}
    - {name: feet_contact_count, weight: -0.1, params: {legs: [RR, RL]}}
    - {name: joint_limits_l1, weight: -0.5}
    - {name: rear_pose_l2, term: joint_deviation_l2, weight: -0.1, params: {legs: [RR, RL]}}
    # paper Table I: task (termination), posture, smoothness and contact terms
    - {name: termination, weight: -200.0}
    - {name: lin_vel_z_l2, weight: -0.5}
    - {name: ang_vel_xy_l2, weight: -0.05}
    # Table I's -1.0 (a monopedal-stage weight) costs 2/s while standing, more than the Playground rewards pay
    # there: every step would be a loss and ending the episode early the best policy. -0.25 keeps standing worth
    # living (+0.3/s) and the handstand the best pose (+2/s).
    - {name: orientation_l2, weight: -0.25, params: {gravity_target: [1.0, 0.0, 0.0]}}
    - {name: joint_torques_l2, weight: -1.0e-5}
    - {name: action_rate_l2, weight: -0.01}
    - {name: action_smoothness_l2, weight: -0.01}
    - {name: joint_power_l1, weight: -2.0e-5}
    - {name: joint_acc_l2, weight: -2.5e-7}
    - {name: collision_count, weight: -10.0}
  terminations:
    - {name: bad_orientation, params: {min_up_z: -0.25}}
    - {name: illegal_contact, params: {groups: [base, FR_hip, FL_hip, FR_thigh, FL_thigh, FR_calf, FL_calf]}}
# bf16_autocast: the update's matrix products in bfloat16 where the CPU has AMX / AVX512-BF16 (the Intel Xeon of
# bench/RESULTS.md: 1.7x faster update, full iteration 58 % -> 66 % of the physics ceiling; ratios within ~1 % of
# fp32, ppo.py). Elsewhere (the AMD EPYC of later sessions) the update runs in fp32 and the run's log says so.
ppo: {n_epochs: 5, n_minibatches: 4, clip: 0.2, gamma: 0.99, lam: 0.95, value_coef: 1.0, entropy_coef: 0.01,
      learning_rate: 1.0e-3, schedule: adaptive, desired_kl: 0.01, max_grad_norm: 1.0,
      bf16_autocast: true}
# [256, 128, 64] instead of rsl_rl/IsaacLab's [512, 256, 128]: on 2 CPU cores one PPO update of 12.8k samples
# took 1.0 s instead of 4.5 s (measured, /tmp bench with 2 torch threads), and the update dominates an iteration.
network: {actor_hidden: [256, 128, 64], critic_hidden: [256, 128, 64], activation: elu, init_noise_std: 1.0}
jumpstart:
  patch_len: 25          # env steps per patch = steps per env per iteration (paper: 25)
  n0_patches: 0          # stage 0 has no guide
  m_paper_iterations: 300
  n_paper_envs: 4096
