# Stage 2, observation transform: the learner adds heightmaps around the body and the stance foot and tracks
# velocities over T3 rough ground and T4 slopes/stairs; the guide (stage 1, proprioceptive) keeps its own spec.
stage: 2
iterations: 3000
seed: 1
checkpoint_every_s: 300
snapshot_every_iterations: 250   # every 250 iterations: snapshots/policy_itNNNNN.onnx + checkpoint_itNNNNN.pt
env:
  n_envs: 512
  n_threads: 2
  episode_length_s: 20.0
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
    - {name: height_body, clip: 1.0}
    - {name: height_foot, clip: 1.0}
  # the grids sim_node publishes (config/terrain.yaml 'heightmaps'; the controller refuses any other): IsaacLab's
  # 17 x 11 scan at 0.1 m and 9 x 9 at 0.05 m around the stance foot. Sampling both for 512 envs costs ~5 ms
  # per step (bench/RESULTS.md, bench_heightmap), about 5 % of an iteration.
  height_grid_body: {rows: 17, cols: 11, resolution_m: 0.1}
  height_grid_foot: {rows: 9, cols: 9, resolution_m: 0.05}
  # 2.5 cm heightfield cells, as stage 3 (from iteration 8004; 5 cm before: T3/T4 need no finer grid, and
  # mj_step on rough ground is 2-3x cheaper, bench/RESULTS.md). At 5 cm a 10 cm gap is 2 cells, a V in the
  # heightmap; at stage 3's 2.5 cm it is a 4-cell box, 1 m deep. Iteration 7750 crossed the first level-0 gap in
  # 14 of 48 episodes of its own env and in none of 48 in the stage-3 env (a forbidden contact as the pit
  # came into view), the same failure as before it met gaps
  # collision boxes for the flat pieces (stairs, slopes; rough ground stays an hfield): 1.4-2.3x the env-steps/s of
  # an all-hfield playground (bench/bench_terrain_geoms.py); the heights the robot sees are the same HeightField
  # border_m: 3 m of flat ground around the playground (IsaacLab's border). Without it 17-21 % of the episodes at
  # levels 0-1 were cut by out_of_terrain (iterations 6800-7148): the level-0 spawn is 1 m from the -x edge and
  # the outer kinds have the field's y edges beside them. The tiles do not move (a resumed run keeps its places).
  # T5_gap from the iteration-7250 snapshot (first tried at 7401): the stage-3 guide must have seen pits. Stage 2
  # on T3/T4 only (iteration 7148) hopped up to a gap and fell at ~1.4 m from the spawn in 32 of 32 stage-3 episodes, once the pit entered its
  # heightmap, and the stage-3 learner, with no crossing to learn from, stopped at the first pit (card). The paper's
  # stage-3 guide "occasionally succeeds in crossing gaps" and it names velocity tracking's failure on gaps
  # (spinning in place), so its stage 2 met gaps. A gap tile is a velocity track like the others (success =
  # progress along the command); falling in ends the episode (fell_in_pit). 2 cells of 5 cm at level 0 (10 cm).
  # kind_weights from iteration ~9400 (session 7): 40 % of the envs on gaps, 20 % on each other kind. At 9093 the
  # policy hopped in place short of a level-0 pit in most gap episodes (card, finding 15); the slope had reached
  # level 6.6 with a quarter of the envs, and stage 3 needs a guide that crosses gaps
  # gap_m from iteration 11200 (session 8): level 0 5 cm, level 1 the paper's level-0 10 cm, levels 5/9 its 35/60 cm.
  # At 11122, 48 of 64 level-0 (10 cm) episodes hopped in place to the time-out within 0.5 m of the spawn, the pit
  # in view, and 1 got past the first gap: falling in (-200) had taught it to stop short, and no episode showed it
  # a crossing. A 5 cm gap is one row of the 0.1 m body scan and a foot sphere (4.4 cm) seldom drops into it.
  # By 12000 it stopped short of the 5 cm gaps too (15 of 32 time-outs, furthest +x median 0.76 m, the gap at 0.975):
  # a hop of ~15 cm lands a foot that does not adjust its stride in or on a 5 cm gap about half the time, and each
  # miss was a fall. pit_depth_m from iteration ~12100: trenches 5 / 10 / 30 cm deep at levels 0 / 1 / 2 (a missed
  # foot hops out; fell_in_pit is at -0.3 m), 1 m pits from level 3 (until 14320, below). At 12500: 69 % on level 0 (over all 4 gaps,
  # 9.5 m), 31 % on level 1, 0 % on level 2 (17.5 cm wide, 30 cm deep) and on the 10 cm / 1 m gap. From ~12570 the
  # width waits for the depth: levels 0-3 are 5 x 5, 10 x 10, 10 x 30 and 10 x 100 cm (level 3 = the paper's level
  # 0 and stage 3's), then the width grows to 60 cm at level 9 (the paper's 35 cm at our level 6).
  # From iteration ~14320 (session 9) the depth grows over three levels: 10 cm wide, 30 / 50 / 75 / 100 cm deep at
  # levels 2-5 (level 5 = the paper's level 0 and stage 3's), then 22.5 / 35 / 47.5 / 60 cm wide at 6-9. Snapshot
  # 14250 crossed the 10 x 30 cm gaps in 62 % of 32 episodes (median furthest 6.7 m) but fell in all 32 on 10 x 100,
  # at a median 0.38 m from the spawn, 1.6 m short of the first pit: a pit 1 m deep, in view, was a height it had
  # never seen (0.3 m at most), not a gap it missed
  # kind_weights [1.25, 0.5, 1.25, 2] from iteration ~11600: the slope sat at mean level 8.3 of 9 (eval 99/98/96/84 %
  # at levels 0/3/6/9, iteration 11122) while stairs (3 % at level 3) and rough ground (17 %) lagged
  terrain: {kinds: [T3_rough, T4_slope, T4_stairs, T5_gap], kind_weights: [1.25, 0.5, 1.25, 2], seed: 0,
            params: {resolution_m: 0.025, collision: boxes, border_m: 3.0,
                     gap: {gap_m: [[0, 0.05], [1, 0.10], [5, 0.10], [9, 0.60]],
                           pit_depth_m: [[0, 0.05], [1, 0.10], [2, 0.30], [3, 0.50], [4, 0.75], [5, 1.0], [9, 1.0]]}}}
  curriculum: {enabled: true, n_levels: 10, axes: 1, init_max_level: 2, promote_after: 2, demote_after: 2}
  # tracks run along +x: command forward progress, start facing it. A quarter of the episodes hold still (zero
  # command): with every episode moving, iterations 0-1300 of the session-4 run stayed at 3-4 s episodes (the
  # learner fell ~2 s after taking over); stage 1 broke through from balancing in place (half its commands zero).
  # eval's T3/T4 rows draw moving commands only (eval.py TASK_ZERO_FRACTION).
  # heading control (IsaacLab's heading command): the tiles run along +x, so a heading target near +x sends the
  # robot over the rough patch, the ridge or the stair hill; the yaw rate is a feedback on the heading error. With
  # free yaw-rate commands (iterations 0-5131) the heading drifted and robots hopped in circles on the start
  # platform while "tracking" their speed in their own heading frame (card)
  commands: {type: velocity, zero_fraction: 0.25, lin_vel_x_mps: [0.2, 0.5], lin_vel_y_mps: [0.0, 0.0],
             ang_vel_z_radps: [-0.5, 0.5], heading_control: true, heading_rad: [-0.3, 0.3], heading_stiffness: 0.5,
             resample_s: 20.0}
  # true: the first episode of each env starts at a random step, so episodes are spread over the iterations. With
  # false all 512 envs started together and (a fresh learner) fell together 0.2 s after the guide's window: four
  # of every five iterations held guide steps only (stage-1 run of session 2, iterations 0-240).
  # half the episodes from the controller's settled hand-over, as stage 1 (its config says why)
  init: {joint_noise_rad: 0.05, yaw_range_rad: 0.2, random_initial_episode_step: true, settled_stand_fraction: 0.5}
  rewards:
    # std 0.25, not IsaacLab's 0.5 (sized for commands up to 1-2 m/s): at our 0.2-0.5 m/s a robot hopping at 60 %
    # of its command still earned 0.92 of the term (T_vel 0.94 in training) and made good too little of the
    # commanded path to pass (iterations 5131-5850, stage-2 card); with 0.25 the same robot earns 0.73
    # along the commanded path in the world (track_path_vel_exp), not in the robot's heading frame, from the
    # iteration-7250 snapshot: with gap tiles added (7401) the heading-frame term paid robots that turned away
    # from a pit and hopped on elsewhere, and it spread: T4 slope level 0 (flat) 100 % at 7250, 19 % at 7500 and
    # 8000, the yaw command saturated in 17-25 of 32 eval episodes (the 7250-8200 branch was discarded, card)
    - {name: track_path_vel_exp, weight: 1.5, params: {std: 0.25}}
    # IsaacLab's 0.5 / 0.5. Tried std 0.25, weight 0.75 (iterations 7319-8200, discarded with the branch above)
    - {name: track_ang_vel_exp, weight: 0.5, params: {std: 0.5}}
    - {name: termination, weight: -200.0}
    # posture (Table I): the monopedal hop keeps the front-leg handstand's nose-down attitude
    - {name: lin_vel_z_l2, weight: -0.5}
    - {name: ang_vel_xy_l2, weight: -0.05}
    # -0.25, not Table I's -1.0, as stage 1 (its config says why: with -1.0 here and on non_stance_contact_count,
    # falling at once paid better than standing once the guide left)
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
    - {name: stumble, weight: -1.0}
    - {name: feet_edge, weight: -1.0}
  terminations:
    - {name: bad_orientation, params: {min_up_z: -0.25}}
    - {name: illegal_contact, params: {groups: [base, FR_hip, FL_hip, RR_hip, RL_hip, FR_thigh, FL_thigh, RR_thigh, RL_thigh, FR_calf, FL_calf, RR_calf, RL_calf]}}
    # Monopedal rule: any foot but FL ends the episode after a 150-step (3 s) grace, as in stage 1: episodes start
    # standing on four feet, the guide window (n0 = 4 patches = 2 s) covers the stand-up, and the learner needs
    # time of its own to settle onto FL. Once the guide is scheduled out, the same 3 s cover its own stand-up.
    - {name: non_stance_foot_contact, params: {grace_steps: 150}}
    # a time-out (bootstrapped), not a failure: the base within 0.3 m of the playground's edge. Level-0 tiles spawn
    # 1 m from the -x edge; a learner that hopped back off it fell for the rest of its episode (session 4, below)
    - {name: out_of_terrain, params: {margin_m: 0.3}}
    - {name: fell_in_pit, params: {min_z_m: -0.3}}   # T5 gap tops at z 0, pits 1 m deep
# bf16_autocast: the update's matrix products in bfloat16 where the CPU has AMX / AVX512-BF16 (the Intel Xeon of
# bench/RESULTS.md: 1.7x faster update, full iteration 58 % -> 66 % of the physics ceiling; ratios within ~1 % of
# fp32, ppo.py). Elsewhere (the AMD EPYC of later sessions) the update runs in fp32 and the run's log says so.
ppo: {n_epochs: 5, n_minibatches: 4, clip: 0.2, gamma: 0.99, lam: 0.95, value_coef: 1.0, entropy_coef: 0.01,
      learning_rate: 1.0e-3, schedule: adaptive, desired_kl: 0.01, max_grad_norm: 1.0,
      bf16_autocast: true, critic_on_guide_steps: true,
      # ours (jumper_train/ppo.py): the actor also clones the guide on its steps, so the start it learns is the
      # guide's. Plain JumpER (0) lost stage 2's start at the hand-over: the stage-1 guide's first 2-3 steps are
      # kicks of up to 6 x action_scale that the learner, trained only after them, never found (card). Switched
      # on mid-run at 0.5 it wrecked the stage-2 policy in 5 iterations (success 100 -> 2 %, the cloning gradient
      # swamped PPO's); at 0.05 success dipped to ~10 % and was back at 80-100 % within 35 iterations
      guide_imitation_coef: 0.05}
# [256, 128, 64] instead of rsl_rl/IsaacLab's [512, 256, 128]: on 2 CPU cores one PPO update of 12.8k samples
# took 1.0 s instead of 4.5 s (measured, /tmp bench with 2 torch threads), and the update dominates an iteration.
network: {actor_hidden: [256, 128, 64], critic_hidden: [256, 128, 64], activation: elu, init_noise_std: 1.0}
jumpstart:
  patch_len: 25          # env steps per patch (paper: 25) = steps per env per PPO iteration
  # paper: n0 = 2 patches (1 s) cover its prior's stand-up; ours takes ~1.5 s (stage 1's config): 4 patches (2 s)
  n0_patches: 4
  # n_t = max(0, n0 - floor(it / m)). The paper's m = 300 iterations is at IsaacLab's 4096 envs. We keep the
  # env-steps between two schedule drops equal to the paper's: m = m_paper * N_paper / N (2400 iterations at
  # N = 512). Edit m_paper_iterations to drop faster on a short budget.
  m_paper_iterations: 300
  n_paper_envs: 4096
  # the last patch shrinks one env step at a time over K iterations instead of going at once (stage 1's config).
  # 2500, not stage 1's 1600: the stage-2 run lost its start at one step per 40 iterations (K = 1000, success
  # 87 % -> 0 % below 3 guide steps) and took the hand-over at one step per 100 (K = 2500; models/policies/stage2)
  final_patch_decay_iterations: 2500
