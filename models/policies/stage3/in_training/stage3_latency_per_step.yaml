# config/train/stage3.yaml (as of session 19) with the action latency drawn at every control step: the
# experiment of session 19 from iteration 17508 (runs/stage3_perstep), the ROS loop's late ticks on a busy machine.
# Stage 3, objective transform: goal reaching on T5 wide gaps and T6 stepping stones. No velocity reward: the
# extreme-parkour goal reward (velocity towards the goal, heading) and +200 on reaching the goal at the terrain
# bound. The guide (stage 2, a velocity tracker) is fed a velocity command pointing at the goal.
stage: 3
iterations: 3000
seed: 1
checkpoint_every_s: 300
# every 125 iterations (250 up to 13750): snapshots/policy_itNNNNN.onnx + checkpoint_itNNNNN.pt; the eval of
# snapshots 250 apart swung by up to 40 points per row (models/policies/stage3/in_training/card.md)
snapshot_every_iterations: 125
# from 14584: a moving average of the actor's weights (~100 iterations) is exported beside each snapshot
# (policy_itNNNNN_ema.onnx), to see whether it swings less than the learner's weights do
actor_ema_decay: 0.99
env:
  action_latency_per_step: true
  n_envs: 512
  n_threads: 2
  episode_length_s: 20.0
  physics: {timestep_s: 0.004, decimation: 5, kp: 35.0, kd: 0.5}
  stance_leg: FL
  # the ROS loop delivers a command ~3 ms after its sensors (bench_controller); a stage-0 policy trained at 0 ms fell
  # in 1/3 of closed-loop starts at 3-4 ms (jumper-train sim2sim). Drawn per episode: 0, 4, 8 or 12 ms (up to
  # 13875: 0, 4 or 8). In sim2sim at T5 level 5 (10 starts per row), 13875 held the goal in 100 / 100 / 90 / 50 % at
  # 0 / 3 / 6 / 10 ms and 13750 in 100 / 80 / 60 / 40 %; 10604 (shipped then) in 100 % of each. The ROS loop's command
  # comes ~3 ms after its sensors, and its ticks jitter by 4-8 ms.
  action_latency_s: [0.0, 0.012]
  action_scale: 0.3
  action_clip: 10.0
  privileged_critic: true
  envelope: {max_roll_rad: 1.0, min_pitch_rad: -0.5, max_pitch_rad: 2.4, min_base_height_m: 0.08, max_base_height_m: 1.2}
  observation:
    - {name: base_ang_vel, scale: 0.25}
    - {name: projected_gravity}
    # max_distance_m (session 13, from iteration ~11290): a goal further away is seen 10 m ahead along its
    # direction, the farthest the training's goals are (8 m + goal_offset_x_m up to 2 m); further goals from
    # /goal_pose are then in what the policy knows (jumper_policy/observations.py: 10604 without it held a goal
    # 12 m away in 8 % of the episodes, with it seen at 8.5 m in 77 %)
    - {name: goal_command, params: {max_distance_m: 10.0}}
    - {name: joint_pos_rel}
    - {name: joint_vel, scale: 0.05}
    - {name: last_action}
    - {name: height_body, clip: 1.0}
    - {name: height_foot, clip: 1.0}
  # the grids sim_node publishes (config/terrain.yaml 'heightmaps'); the controller refuses any other
  height_grid_body: {rows: 17, cols: 11, resolution_m: 0.1}
  height_grid_foot: {rows: 9, cols: 9, resolution_m: 0.05}
  # T6_stones on the paper's 2-D curriculum (Table IV): axis 0 = gap spacing (entry gap, stone gap), axis 1 =
  # stone size, one playground column per size level; T5_gap uses axis 0 only. 4 m wide tiles keep the
  # 11-column height field at 5.6 M samples (12.5 cm stones need the 2.5 cm grid).
  # collision boxes for platforms, landings and gap edges (stones past the box budget stay hfield): ~2.3x on the
  # platforms, ~1.05x out on the stones (bench/bench_terrain_geoms.py)
  # 4 m start platforms, not the terrain default's 2 m: the spawn is at the platform's centre, and with the first
  # pit 1 m ahead it entered the body heightmap (0.8 m ahead) within the guide's window. The stage-2 guide never saw
  # a pit (T3/T4): with one in view its kick-up failed at ~1.1 s (illegal contact) in 64 of 64 level-0 episodes;
  # with 4 m, 4 of 64 ended within 3 s (tests/jumper_train/test_env.py checks the pit stays out of view). 10 m
  # tiles keep the default tiles' 5 m of gaps or stones between the platform and the 1 m goal strip.
  # Attempt 2 (session 9): the easy levels are trenches, as stage 2's gap ramp (stage2.yaml). Gaps: 5 x 5, 10 x 10,
  # then 10 cm wide 30 / 50 / 75 / 100 cm deep at levels 2-5 (level 5 = the paper's level 0), 22.5-60 cm wide at
  # 6-9. Stones: the floor under the stones 5 / 10 / 30 / 50 / 75 cm down at gap levels 0-4 and the 1 m pit from 5;
  # the stone sizes and gaps keep Table IV's ramps. Attempt 1's learner stopped at (or toppled into) the first 1 m
  # pit and never crossed one. The stage-2 guide 14750 alone in this env (32 episodes per row, 0.5 m/s towards the
  # goal): goal reached at gap levels 1 / 2 / 3 in 91 / 97 / 41 %, stones levels 0 / 1 / 2 in 16 / 6 / 0 %; with the
  # paper's 1 m pits under the level-0 stones 0 % (it fell 0.5 m before the stones, the pit in view)
  # Session 11 (from iteration 7800): levels 5-9 are the paper's levels 0-4 at both kinds, its own step per level
  # (Table IV: gap 10 -> 35 cm over levels 0-5, so 10 / 15 / 20 / 25 / 30 cm; stones 50 / 45 / 40 / 35 / 30 cm,
  # 5 / 7 / 9 / 11 / 13 cm apart, entry gap as the gap), and the stones of levels 0-4 are the paper's level 0 over
  # the shallower floors, as the trenches are its 10 cm gap. Before, levels 6-9 were 22.5-60 cm (12.5 cm per
  # level): at 7750 the learner crossed 94 % of level 5 and none of level 6 (32 of 32 fell at the first gap), and
  # the stone spacing (stone and entry gaps) grew with the floor depth, so the paper's level-0 spacing over the pit
  # was never trained. The stone size is its own curriculum axis here (stones_2d): 50 cm at size levels 0-5 then.
  # Session 12 (from iteration 9714): 11 m tiles with a 2 m goal strip (was 10 m, 1 m), where the robot must stay
  # (terminations: goal_reached hold_s). Up to 9714 the episode ended on entering the strip, as the paper: the
  # learner dived into it at ~2 m/s with the body pitched past vertical, and after the goal (a robot does not end)
  # it fell within 0.5 s in 8 of 8 sim2sim starts, with the policy itself or the stage-2 guide taking over.
  # kind_weights [1, 2] (session 18, from iteration 16000; equal shares before): two thirds of the envs on T6. From
  # 10000 to 16000 the 256 T6 envs sat at floor-depth levels 0-2 (mean level 0.3, ~30 % of their training episodes
  # held the goal) while the 256 T5 envs held 90-99 % of levels 1-8 in eval. In 800 iterations T6 did not move
  # (its envs at floor levels 0 / 1 / 2 in 112 / 184 / 42 of 340, eval at level 0 59-69 %).
  # Stone sizes 1.0 -> 0.5 m over size levels 0-5 (session 18, from iteration ~16800; 0.5 m at each before): the
  # size axis was six copies of one terrain, so half the T6 promotions and demotions changed nothing, and the
  # falls follow a foot in a slit (eval/stones/README.md): 1 m stones have half the slits. Levels 5-9 are as
  # before, so eval's T6 level 5 is still the paper's level 0; eval's levels 0-4 have the bigger stones.
  terrain: {kinds: [T5_gap, T6_stones], kind_weights: [1, 2], seed: 0, stones_2d: true,
            params: {tile_size_x_m: 11.0, tile_size_y_m: 4.0, collision: boxes,
                     goal_length_m: 2.0,
                     gap: {start_platform_m: 4.0, gap_m: [[0, 0.05], [1, 0.10], [5, 0.10], [9, 0.30]],
                           pit_depth_m: &trench_depth [[0, 0.05], [1, 0.10], [2, 0.30], [3, 0.50], [4, 0.75],
                                                       [5, 1.0], [9, 1.0]]},
                     stones: {start_platform_m: 4.0, pit_depth_m: *trench_depth,   # the same depth ramp
                              stone_size_m: [[0, 1.0], [5, 0.50], [9, 0.30]],
                              stone_gap_m: [[0, 0.05], [5, 0.05], [9, 0.13]],
                              entry_gap_m: [[0, 0.10], [5, 0.10], [9, 0.30]]}}}
  # solved_to_random_level (session 16, from iteration 13750): an env that succeeds twice at T5 level 9 moves to a
  # random level, as IsaacLab's terrain curriculum. Before, the envs piled up at the top: at 14000, 121 of the 256 T5
  # envs were at level 9 and 0 / 11 / 11 at levels 3 / 4 / 5, and the eval at levels 4 / 5 fell to 70 / 57 % (13750:
  # 98 / 99 %) while level 8 held 91 %. No T6 env is near its top (level 9 on both axes).
  curriculum: {enabled: true, n_levels: 10, axes: 2, init_max_level: 1, promote_after: 2, demote_after: 2,
               solved_to_random_level: true}
  # goal_offset_x_m (session 13, from iteration 11145): the goal region moves 0-2 m past the course's strip per
  # episode (over the strip and the next tile's start platform). With the goal always at the strip's centre, 10604
  # reached a goal moved D = 0 / 1 / 2 / 3 / 4 m further in 98 / 97 / 93 / 65 / 8 % (eval --goal-offset-m, level
  # 5, 100 episodes; at 4 m most toppled early): its goal distance was one number. A goal on /goal_pose can be
  # anywhere.
  # goal_speed_mps 0.75 (session 15, from iteration 12800; 0.5 before): the reward's speed cap. The course to the
  # goal strip is 7 m and the 5 s hold must end by 20 s, so 0.5 m/s arrives with 1 s to spare, and any speed above
  # 0.5 was paid the same. 12800 crossed T5 level 0 at ~0.85 m/s (strip entered at 10.0 s, median); the run resumed
  # from it drifted to ~0.6 m/s by 13202 (12.9 s), and 32 of its 34 level-0 failures were time-outs that entered
  # the strip late (median 16.4 s) or not at all. The stage-2 guide is asked for this speed too (it has left by now).
  commands: {type: goal, goal_speed_mps: 0.75, heading_gain: 1.0, ang_vel_z_radps: [-0.5, 0.5],
             goal_offset_x_m: [0.0, 2.0]}
  # true: the first episode of each env starts at a random step, so episodes are spread over the iterations. With
  # false all 512 envs started together and (a fresh learner) fell together 0.2 s after the guide's window: four
  # of every five iterations held guide steps only (stage-1 run of session 2, iterations 0-240).
  # half the episodes from the controller's settled hand-over, as stage 1 (its config says why)
  init: {joint_noise_rad: 0.05, yaw_range_rad: 0.2, random_initial_episode_step: true, settled_stand_fraction: 0.5}
  rewards:
    # full_in_goal: both are 1 inside the goal strip (nothing left to approach; past its centre the direction to
    # the goal turns round), so the hold is paid as the approach was; goal_still_exp pays for standing still there
    - {name: goal_velocity, weight: 1.5, params: {full_in_goal: true}}
    - {name: goal_heading_exp, weight: 0.5, params: {full_in_goal: true}}
    - {name: goal_still_exp, weight: 1.0, params: {std_mps: 0.5}}
    # the paper's -200. Tried -50 (session-6 run, iterations 2104-2290): with -200 the learner had hopped to the
    # first pit and held there (iteration 1947 on T5 level 0: 24 of 32 episodes 15-20 cm short of a 10 cm gap to
    # the time-out, none crossed); with -50 within 40 iterations it hopped to the edge, kept its foot there and
    # toppled forward over it (bad_orientation in 95 % of episodes at 5.3 s: leaning earns goal_velocity, a fall
    # costs 1). Neither crossed; the missing piece is a guide that has seen pits (stage2.yaml, T5_gap)
    - {name: termination, weight: -200.0}
    - {name: out_bound, weight: 200.0}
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
    # threshold 2 cm (session 14, from iteration 11962), not the term's default 5 cm: the easy levels' trenches and
    # the floor under level-0 stones are 5 cm deep, so a foot on the edge of a 5 cm slit never counted. On T6 level
    # 0 (11880, 24 episodes, 15 falls), in each of the 3 falls traced the stance foot landed in the 5 cm slits
    # between stones just before, hopping 10-15 cm at a time over 55 cm stones; the term took -0.16 of an episode's return (goal_velocity +11.7)
    - {name: feet_edge, weight: -1.0, params: {threshold_m: 0.02}}
  terminations:
    - {name: bad_orientation, params: {min_up_z: -0.25}}
    # The paper's rule (Sec. III-B): any contact "except for the single designated leg" ends the episode, so the
    # stance leg's hip, thigh and calf may touch (collision_count still costs each contact). Stages 1-2 and this
    # run up to iteration 3500 forbade them too: then the stance calf on a stone or trench edge ended 23 of 32
    # stone episodes at level 0 (probe-guide at 3400).
    - {name: illegal_contact, params: {groups: [base, FR_hip, RR_hip, RL_hip, FR_thigh, RR_thigh, RL_thigh, FR_calf, RR_calf, RL_calf]}}
    # Monopedal rule: any foot but FL ends the episode after a 150-step (3 s) grace, as in stage 1: episodes start
    # standing on four feet, the guide window (n0 = 4 patches = 2 s) covers the stand-up, and the learner needs
    # time of its own to settle onto FL. Once the guide is scheduled out, the same 3 s cover its own stand-up.
    - {name: non_stance_foot_contact, params: {grace_steps: 150}}
    - {name: fell_in_pit, params: {min_z_m: -0.3}}   # gap/stone tops at z 0, pits 1 m deep
    # success once the base has stayed 5 s in the goal strip (the +200 is paid then); the paper ends on entering.
    # 2 s (9714-10023) let it hop on through the 2 m strip at 0.5 m/s: at 10000 5 of 10 sim2sim starts left it by
    # its far end within 6 s
    - {name: goal_reached, params: {hold_s: 5.0}}
# the dense baselines (--baseline dense | dense-pretrained) add these (paper Table I "dense terms")
dense_rewards:
  - {name: out_platform, weight: 10.0, params: {distance_m: 3.0}}
  - {name: goal_proximity_exp, weight: 0.5}
# bf16_autocast: the update's matrix products in bfloat16 where the CPU has AMX / AVX512-BF16 (the Intel Xeon of
# bench/RESULTS.md: 1.7x faster update, full iteration 58 % -> 66 % of the physics ceiling; ratios within ~1 % of
# fp32, ppo.py). Elsewhere (the AMD EPYC of later sessions) the update runs in fp32 and the run's log says so.
# entropy_coef 0.005 from iteration 4368 (0.01 before, rsl_rl's default): the action std had grown from 0.80 at
# 1400 to 1.20 at 4350, and the mean action reached the goal ~3x as often as the noisy training episodes did
# (stones level 0: 47 % in probe-guide at 4250 against 13 % in training)
# entropy_coef 0.002 from 14508: at 0.005 the std held at 0.84 (x action_scale 0.3 = 0.25 rad per joint) while
# the eval of the mean action swung by up to 50 points between snapshots 125 iterations apart (in_training card)
ppo: {n_epochs: 5, n_minibatches: 4, clip: 0.2, gamma: 0.99, lam: 0.95, value_coef: 1.0, entropy_coef: 0.002,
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
