# The stage-3 courses (T5_gap, T6_stones) as the stage-3 trainer builds them (config/train/stage3.yaml,
# env.terrain.params; tests/jumper_train/test_env.py checks the two agree). Keys not given take the defaults of
# config/terrain.yaml. sim_node: --ros-args -p terrain:=T5_gap -p terrain_config_path:=<this file>; `make demo`
# passes it for a stage-3 policy.
# Why 4 m start platforms on 10 m tiles: the spawn is at the platform's centre, and the stage-2 guide (which never
# saw a pit) failed once one entered its heightmap; 10 m keep the default tiles' 5 m of gaps or stones.
terrain:
  tile_size_x_m: 10.0
  tile_size_y_m: 4.0
  collision: boxes
  gap:
    start_platform_m: 4.0
  stones:
    start_platform_m: 4.0
