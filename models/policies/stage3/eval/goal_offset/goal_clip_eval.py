"""The experiment behind goal_command's max_distance_m: eval of the shipped 10604 with its goal seen at most R m away.

    .venv/bin/python models/policies/stage3/eval/goal_offset/goal_clip_eval.py D R

D: the goal that far past the goal strip's centre (eval --goal-offset-m); R: the distance the policy's goal
observation is cut to, as the goal_command term's max_distance_m does. 10604's contract has no such parameter,
so this patches the trainer env's goal vector for the run (100 episodes, T5 level 5, eval's held-out seed).
Session 13: D 4, R 8.5: 77 % (8 % without the cut); D 3, R 8.5: 90 % (65 %).
"""
import sys

from jumper_policy.observations import TERMS
from jumper_train import env as envmod
from jumper_train import eval as ev

offset_m, limit_m = float(sys.argv[1]), float(sys.argv[2])
goal_b = envmod.JumperEnv._goal_b
cut = TERMS["goal_command"].compute  # the term itself, with the parameter 10604's contract lacks


def goal_b_cut(self, yaw):
    return cut(goal_b(self, yaw), None, {"max_distance_m": limit_m})


envmod.JumperEnv._goal_b = goal_b_cut
r = ev.evaluate("models/policies/stage3/policy.onnx", terrain="T5_gap", level=5, episodes=100, goal_offset_m=offset_m)
print(f"goal {offset_m:g} m past the strip, seen at most {limit_m:g} m away: success {r['success_pct']['mean']:.0f} %,"
      f" ended by {ev.endings_words(r['ended_by'])}")
