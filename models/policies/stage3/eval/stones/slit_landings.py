"""Where stage 3 falls on T6 stepping stones: how often the stance foot stands in a slit between stones.

    .venv/bin/python models/policies/stage3/eval/stones/slit_landings.py POLICY LEVEL [EPISODES] [KIND]

Runs eval's env (stage3.yaml's terrain, eval's held-out seed 10000) with the policy for one episode per env and
counts, per control step, whether the stance foot is in contact with its centre over ground lower than where it
would stand on a stone top (more than 1 cm down: a slit, a gap or the floor under the stones). For each fall it
says whether the foot stood in one during the last 0.5 s, and how far along the course the base was.
"""
import sys

import numpy as np
import onnxruntime as ort

from jumper_train import eval as ev
from jumper_train.config import load_train_config
from jumper_train.env import JumperEnv

policy, level = sys.argv[1], int(sys.argv[2])
n = int(sys.argv[3]) if len(sys.argv) > 3 else 100
kind = sys.argv[4] if len(sys.argv) > 4 else "T6_stones"
cfg = load_train_config(ev.CONFIG_DIR / "stage3.yaml")
env = JumperEnv(ev.task_env_config(cfg.env, kind, level, 10_000, n), 3, 10_000)
env.curriculum.levels[:] = level
obs, _ = env.reset()
session = ort.InferenceSession(policy, providers=["CPUExecutionProvider"])
backend, stance = env.backend, env.stance_foot
tile = env.playground.tiles[level][0]
course_start_x = tile.features.get("first_stone_x_local_m", tile.features.get("first_gap_x_local_m", 0.0)) \
    - (tile.start_xy_m[0] - tile.corner_xy_m[0])   # from the spawn point

in_slit = [[] for _ in range(n)]   # per env: a bool per control step
ended: dict[int, dict] = {}
window = int(round(0.5 / env.dt))
for step in range(env.max_episode_steps + 1):
    foot = backend.foot_pos_w[:, stance]
    ground = env.terrain_height(foot[:, None, :2])[:, 0]
    slit = backend.foot_contact[:, stance] & (ground < -0.01)
    base_x = backend.base_pos_w[:, 0] - env.origin_w[:, 0] - course_start_x
    for i in range(n):
        if i not in ended:
            in_slit[i].append(bool(slit[i]))
    actions = session.run(["actions"], {"obs": obs.astype(np.float32)})[0]
    result = env.step(actions)
    for rec, i in zip(result.episodes, np.flatnonzero(result.done)):
        if int(i) not in ended:
            ended[int(i)] = dict(rec, base_x=float(base_x[i]))
    obs = result.obs
    if len(ended) == n:
        break

falls = [i for i in sorted(ended) if not ended[i]["success"]]
held = [i for i in sorted(ended) if ended[i]["success"]]
print(f"{policy} on {kind} level {level} ({ev.tile_words(dict(tile.features))}): goal held in {len(held)} of {n}")
for label, ids in (("held", held), ("fell", falls)):
    steps = [s for i in ids for s in in_slit[i]]
    if steps:
        print(f"  {label}: the stance foot stood in a slit in {100 * np.mean(steps):.1f} % of the control steps")
late = [i for i in falls if any(in_slit[i][-window:])]
print(f"  falls with the foot in a slit in their last 0.5 s: {len(late)} of {len(falls)}")
# the base rate: 0.5 s windows of the held episodes (on the course) that hold a step in a slit
windows = [any(in_slit[i][k:k + window]) for i in held for k in range(0, len(in_slit[i]) - window + 1, window)]
if windows:
    print(f"  held episodes, 0.5 s windows with the foot in a slit: {100 * np.mean(windows):.0f} % of {len(windows)}")
print("  falls, base along the course (m past its start):",
      " ".join(f"{ended[i]['base_x']:.1f}" for i in falls))
