# The stage-3 courses (T5_gap, T6_stones) as the stage-3 trainer builds them (config/train/stage3.yaml,
# env.terrain.params; tests/jumper_train/test_env.py checks the two agree). Keys not given take the defaults of
# config/terrain.yaml. sim_node: --ros-args -p terrain:=T5_gap -p terrain_config_path:=<this file>; `make demo`
# passes it for a stage-3 policy.
# Why 4 m start platforms on 10 m tiles: the spawn is at the platform's centre, and the stage-2 guide (which never
# saw a pit) failed once one entered its heightmap; 11 m keep the default tiles' 5 m of gaps or stones before a
# 2 m goal strip (session 12: the robot stops and stays in it, config/train/stage3.yaml says why).
terrain:
  tile_size_x_m: 11.0
  goal_length_m: 2.0
  tile_size_y_m: 4.0
  collision: boxes
  # trenches at the easy levels (session 9; stage3.yaml says why): gaps 5 x 5 and 10 x 10 cm, then 10 cm wide and
  # 30 / 50 / 75 / 100 cm deep at levels 2-5; the paper's level-0 stones over a floor 5-75 cm down at levels 0-4.
  # Levels 5-9 are the paper's levels 0-4 (session 11): gaps 10-30 cm, stones 50-30 cm 5-13 cm apart, 1 m pits
  gap:
    start_platform_m: 4.0
    gap_m: [[0, 0.05], [1, 0.10], [5, 0.10], [9, 0.30]]
    pit_depth_m: &trench_depth [[0, 0.05], [1, 0.10], [2, 0.30], [3, 0.50], [4, 0.75], [5, 1.0], [9, 1.0]]
  stones:
    start_platform_m: 4.0
    pit_depth_m: *trench_depth   # the same depth ramp
    stone_size_m: [[0, 1.0], [5, 0.50], [9, 0.30]]   # 1 m stones at level 0 since session 18
    stone_gap_m: [[0, 0.05], [5, 0.05], [9, 0.13]]
    entry_gap_m: [[0, 0.10], [5, 0.10], [9, 0.30]]
