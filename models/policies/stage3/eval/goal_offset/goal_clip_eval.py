"""The experiment behind goal_command's max_distance_m: eval of the shipped 10604 with its goal seen at most R m away.

    .venv/bin/python models/policies/stage3/eval/goal_offset/goal_clip_eval.py D R

D: the goal that far past the goal strip's centre (eval --goal-offset-m); R: the distance the policy's goal
observation is cut to, as the goal_command term's max_distance_m does. 10604's contract has no such parameter,
so this patches the trainer env's goal vector for the run (100 episodes, T5 level 5, eval's held-out seed).
Session 13: D 4, R 8.5: 77 % (8 % without the cut); D 3, R 8.5: 90 % (65 %).
"""
import sys

import numpy as np

from jumper_train import env as envmod
from jumper_train import eval as ev

offset_m, limit_m = float(sys.argv[1]), float(sys.argv[2])
goal_b = envmod.JumperEnv._goal_b


def goal_b_cut(self, yaw):
    g = goal_b(self, yaw)
    return g * np.minimum(1.0, limit_m / np.maximum(g[:, 2], 1e-9))[:, None]


envmod.JumperEnv._goal_b = goal_b_cut
r = ev.evaluate("models/policies/stage3/policy.onnx", terrain="T5_gap", level=5, episodes=100, goal_offset_m=offset_m)
print(f"goal {offset_m:g} m past the strip, seen at most {limit_m:g} m away: success {r['success_pct']['mean']:.0f} %,"
      f" ended by {ev.endings_words(r['ended_by'])}")
