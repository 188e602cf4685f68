# Stage 1, modality transform: monopedal on flat ground on the designated stance foot (FL), guided by the
# frozen stage-0 handstand prior. T1 balancing (zero command) and T2 upward hopping: a velocity command that can only
# be tracked by hopping on the stance foot ("once stable single-leg balance is achieved, the robot naturally
# transitions into upward hopping to track the desired velocity", Sec. III-B). Rewards: paper Table I.
stage: 1
iterations: 3000
seed: 1
checkpoint_every_s: 300
snapshot_every_iterations: 250   # every 250 iterations: snapshots/policy_itNNNNN.onnx + checkpoint_itNNNNN.pt
env:
  n_envs: 512
  n_threads: 2
  episode_length_s: 10.0
  physics: {timestep_s: 0.004, decimation: 5, kp: 35.0, kd: 0.5}
  stance_leg: FL
  # the ROS loop delivers a command ~3 ms after its sensors (bench_controller); a stage-0 policy trained at 0 ms fell
  # in 1/3 of closed-loop starts at 3-4 ms (jumper-train sim2sim). Drawn per episode: 0, 4 or 8 ms.
  action_latency_s: [0.0, 0.008]
  action_scale: 0.3
  action_clip: 10.0
  privileged_critic: true
  envelope: {max_roll_rad: 1.0, min_pitch_rad: -0.5, max_pitch_rad: 2.4, min_base_height_m: 0.08, max_base_height_m: 1.2}
  observation:
    - {name: base_ang_vel, scale: 0.25}
    - {name: projected_gravity}
    - {name: velocity_command}
    - {name: joint_pos_rel}
    - {name: joint_vel, scale: 0.05}
    - {name: last_action}
  commands: {type: velocity, zero_fraction: 0.5, lin_vel_x_mps: [-0.5, 0.5], lin_vel_y_mps: [-0.3, 0.3],
             ang_vel_z_radps: [-0.5, 0.5], resample_s: 10.0}
  # true: the first episode of each env starts at a random step, so episodes are spread over the iterations. With
  # false all 512 envs started together and (a fresh learner) fell together 0.2 s after the guide's window: four
  # of every five iterations held guide steps only (stage-1 run of session 2, iterations 0-240).
  # settled_stand_fraction: half the episodes start as the controller hands over after its 2 s STAND (standing
  # settled, rear calves sagged ~0.23 rad at kp 40) instead of dropped at the default pose. Trained on dropped
  # starts only, the shipped iteration-4484 policy succeeded in 45 % of T1 episodes from the settled hand-over
  # (0 % at zero action latency) against 100 % from the drop, and failed that way in the ROS loop (card).
  init: {joint_noise_rad: 0.05, yaw_range_rad: 3.14159, random_initial_episode_step: true, settled_stand_fraction: 0.5}
  rewards:
    - {name: track_lin_vel_exp, weight: 1.5, params: {std: 0.5}}
    - {name: track_ang_vel_exp, weight: 0.5, params: {std: 0.5}}
    - {name: termination, weight: -200.0}
    # posture (Table I): the monopedal hop keeps the front-leg handstand's nose-down attitude
    - {name: lin_vel_z_l2, weight: -0.5}
    - {name: ang_vel_xy_l2, weight: -0.05}
    # -0.25, not Table I's -1.0, for the reason stage 0 gives, and so is non_stance_contact_count below: with -1.0 on
    # both, standing on four feet cost ~1.5/s more than tracking pays (orientation 2 x -1, three extra feet x -1),
    # more than the termination (-200 x 0.02 = -4): once the guide was scheduled out (iteration 3200 of the
    # session-2 run) the learner learned to fall at once (episodes 0.2 -> 0.13 s, 430 iterations). At -0.25 each,
    # standing is worth living (+0.75/s) and the monopedal handstand still the best pose (+2/s).
    - {name: orientation_l2, weight: -0.25, params: {gravity_target: [1.0, 0.0, 0.0]}}
    # smoothness and contact (Table I)
    - {name: joint_torques_l2, weight: -1.0e-5}
    - {name: action_rate_l2, weight: -0.01}
    - {name: action_smoothness_l2, weight: -0.01}
    - {name: joint_power_l1, weight: -2.0e-5}
    - {name: joint_acc_l2, weight: -2.5e-7}
    - {name: joint_deviation_l2, weight: -0.01}
    - {name: collision_count, weight: -10.0}
    # "penalties for ground contacts involving more than one foot" (Sec. III-B): also during the grace period
    - {name: non_stance_contact_count, weight: -0.25}
  terminations:
    - {name: bad_orientation, params: {min_up_z: -0.25}}
    - {name: illegal_contact, params: {groups: [base, FR_hip, FL_hip, RR_hip, RL_hip, FR_thigh, FL_thigh, RR_thigh, RL_thigh, FR_calf, FL_calf, RR_calf, RL_calf]}}
    # Monopedal rule: any foot but FL ends the episode, after a 150-step (3 s) grace period. Episodes start
    # standing on four feet; the guide window (n0 = 4 patches of 25 steps = 2 s, see jumpstart) covers our stage-0
    # prior's stand-up and ends in the two-front-feet handstand, so the learner needs time of its own to shift onto
    # FL and lift FR: 1 s more (non_stance_contact_count penalises the extra feet meanwhile). Once the guide is
    # scheduled out, the same 3 s cover the learner's own stand-up.
    - {name: non_stance_foot_contact, params: {grace_steps: 150}}
# bf16_autocast: the update's matrix products in bfloat16 where the CPU has AMX / AVX512-BF16 (the Intel Xeon of
# bench/RESULTS.md: 1.7x faster update, full iteration 58 % -> 66 % of the physics ceiling; ratios within ~1 % of
# fp32, ppo.py). Elsewhere (the AMD EPYC of later sessions) the update runs in fp32 and the run's log says so.
ppo: {n_epochs: 5, n_minibatches: 4, clip: 0.2, gamma: 0.99, lam: 0.95, value_coef: 1.0, entropy_coef: 0.01,
      learning_rate: 1.0e-3, schedule: adaptive, desired_kl: 0.01, max_grad_norm: 1.0,
      bf16_autocast: true, critic_on_guide_steps: true}
# [256, 128, 64] instead of rsl_rl/IsaacLab's [512, 256, 128]: on 2 CPU cores one PPO update of 12.8k samples
# took 1.0 s instead of 4.5 s (measured, /tmp bench with 2 torch threads), and the update dominates an iteration.
network: {actor_hidden: [256, 128, 64], critic_hidden: [256, 128, 64], activation: elu, init_noise_std: 1.0}
jumpstart:
  patch_len: 25          # env steps per patch (paper: 25) = steps per env per PPO iteration
  # The paper's n0 = 2 patches (1 s) "covers the critical stand-up phase" of its prior. Ours needs 1.5 s to stand
  # up (a first push to ~54 deg pitch sags back, the second reaches ~88 deg at 1.4 s: measured in the sim2sim loop),
  # so a 1 s guide hands over mid-kick: a first 400-iteration run with n0 = 2 kept falling ~0.8 s after the
  # hand-over (episode length 1.2 -> 1.9 s, 60 % bad_orientation). n0 = 4 (2 s) hands over a settled handstand.
  n0_patches: 4
  # n_t = max(0, n0 - floor(it / m)). The paper's m = 300 iterations is at IsaacLab's 4096 envs. We keep the
  # env-steps between two schedule drops equal to the paper's: m = m_paper * N_paper / N (2400 iterations at
  # N = 512). Edit m_paper_iterations to drop faster on a short budget.
  m_paper_iterations: 300
  n_paper_envs: 4096
  # The last patch is not dropped at once: from n_t = 1 the guide's window shrinks one env step every K / 25
  # iterations. Dropped at once (session-2 run, iteration 3200), the learner never learned the first 0.5 s of the
  # stand-up it had always been handed: it stood on four feet until the monopedal rule ended it (1800 iterations,
  # plateau at 2.9 s episodes). Taken back one step at a time, each hand-over starts where it already knows how to go on.
  final_patch_decay_iterations: 1600
