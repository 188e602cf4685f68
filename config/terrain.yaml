# Terrains and heightmap grids (jumper_sim/terrain.py, jumper_sim/heightmap.py). Lengths in metres.
# Per-level parameters are [level, value] anchors from level 0 to level 9, linear in between; the paper's Table IV
# fixes levels 0, 5 and 9 of the stepping-stone curriculum, so those ramps carry a level-5 anchor.
terrain:
  resolution_m: 0.025        # 12.5 cm stones get 5 cells of flat top
  tile_size_x_m: 8.0         # IsaacLab tile size; each tile is a track along +x
  tile_size_y_m: 8.0
  goal_length_m: 1.0         # flat goal strip at the far (+x) end, full tile width
  pit_depth_m: 1.0           # gaps and the pit under the stones: falling in ends the episode
  base_depth_m: 0.1          # MuJoCo's solid hfield base below the lowest point
  # hfield: one MuJoCo hfield; boxes: boxes for flat pieces (flat tracks, stairs, slopes, gaps, stones), hfield only
  # for rough ground: ~3x faster on those kinds (bench/bench_terrain_geoms.py). boxes, as the trainer's stage 2/3
  # configs: a foot on a flat hfield sinks ~5 mm less than on a plane or a box (MuJoCo makes a contact per touched
  # triangle), and the stage-1 policy, trained on the plane, brushed a calf on a flat hfield 0.4 s into its kick-up
  # in every start (jumper-train sim2sim --terrain T1_balancing: 0 % with hfield, 100 % with boxes).
  collision: boxes
  flat:                      # T1_balancing, T2_hopping
    start_platform_m: 2.0
  rough:                     # T3_rough (IsaacLab random uniform)
    amplitude_m: [[0, 0.02], [9, 0.10]]   # peak-to-peak, rounded to whole steps
    step_m: 0.02
    cell_m: 0.1              # noise lattice spacing
    start_platform_m: 2.0
  slope:                     # T4_slope: ridge up then down, slope = rise / run
    slope: [[0, 0.0], [9, 0.2]]
    start_platform_m: 2.0
  stairs:                    # T4_stairs: straight stairs up then down
    step_height_m: [[0, 0.05], [9, 0.20]]
    tread_m: 0.3
    start_platform_m: 3.0
  gap:                       # T5_gap: paper Table IV Gap column
    gap_m: [[0, 0.10], [5, 0.35], [9, 0.60]]
    landing_m: 1.0
    start_platform_m: 2.0
  stones:                    # T6_stones: paper Table IV
    stone_size_m: [[0, 0.50], [5, 0.25], [9, 0.125]]
    stone_gap_m: [[0, 0.05], [5, 0.15], [9, 0.25]]
    entry_gap_m: [[0, 0.10], [5, 0.35], [9, 0.60]]   # start platform to the first stones
    start_platform_m: 2.0

# Robot-centred, yaw-aligned grids: row-major, rows along the base x (forward), cols along y (left).
heightmaps:
  body:                      # IsaacLab height scan: 1.6 m x 1.0 m around the base
    rows: 17
    cols: 11
    resolution_m: 0.1
    offset_x_m: 0.0
    offset_y_m: 0.0
  foot:                      # 0.4 m x 0.4 m around the stance foot: the next foothold at 12.5 cm stones
    rows: 9
    cols: 9
    resolution_m: 0.05
    offset_x_m: 0.0
    offset_y_m: 0.0
