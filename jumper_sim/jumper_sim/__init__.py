"""JumpER simulator: MuJoCo Go2, terrains, batched physics for training, and sim_node (ROS only in node.py).

Modules: robot (names, order, limits), config (frozen YAML configs), model (MjSpec assembly, ModelIndex), batch
(BatchedSim, the trainer's physics), randomize (domain randomisation), physics (RobotSim, sim_node's core),
render (offscreen video), pacing (sim_node's real-time pacing), node (sim_node), terrain + heightmap (terrains and
heightmap sampling), rotations.

Choices made where the issue is silent (each module's docstring has the details):
- Model: our MJCF from Menagerie's parameters with primitive visual geoms; lean collision geoms (base box + head
  sphere, hip cylinder, one capsule per thigh and calf, foot spheres); the head cylinder is dropped; the robot does
  not collide with itself (contype/conaffinity), which saves pair tests and matters little for this gait.
- Actuation: PD inside MuJoCo (`general` actuator) + feed-forward `motor`, their sum clamped by the joint's
  actuatorfrcrange to 23.7/23.7/45.43 Nm: no Python per physics step, exactly Unitree's LowCmd law.
- Solver: pyramidal cones, impratio 1, foot condim 3, implicitfast, Newton 10/6 iterations (bench/bench_sim.py:
  about 2x faster than Menagerie's elliptic/impratio 100/condim 6, which was unstable at the 4 ms training step).
- Contacts: MuJoCo 4 `contact` sensors (data "found"), one per foot and per forbidden group (base, each hip,
  thigh, calf), so termination reads sensordata; BatchedSim ORs them over the substeps of a control step.
- Batched stepping: mujoco.batch.Batch rather than mujoco.rollout (keeps warm starts, so batched == mj_step loop
  bit for bit; per-env model fields for domain randomisation; faster in the benchmark).
- sim_node: starts by PD-holding the start pose until the first JointCommand of an episode (the policies' stages
  start standing); a stale command (command_timeout_s of sim time) means damping; "plane" is an extra terrain
  kind (an infinite MuJoCo plane: 3x cheaper than a flat heightfield); /clock is monotonic across resets while
  EpisodeStatus.sim_time restarts per episode; lockstep_period_s makes the sim wait for the command computed at
  each control-period boundary, from the first one on (deterministic closed loop faster than real time); video
  as GIF/WebP (no FFmpeg).
"""
