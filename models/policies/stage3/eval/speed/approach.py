"""How fast stage-3 policies cross a T5 course: the base's distance along the course over time, per policy.

    .venv/bin/python models/policies/stage3/eval/speed/approach.py LEVEL OUT.png LABEL=POLICY.onnx [LABEL=...]

Runs eval's env (stage3.yaml's terrain, eval's held-out seed 10000, 100 episodes) with each policy and plots the
median and the 10-90 % band of the base's x (from the spawn point) against time, until each episode ends. The goal
strip's near edge and the last entry time from which the 5 s hold still ends within the episode are marked. Prints
per policy the median time to enter the strip and to pass each metre.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import onnxruntime as ort  # noqa: E402

from jumper_train import eval as ev  # noqa: E402
from jumper_train.config import load_train_config  # noqa: E402
from jumper_train.env import JumperEnv  # noqa: E402

EPISODES = 100


def trajectories(policy: str, level: int) -> tuple[np.ndarray, float, float]:
    """Base x from the spawn point per control step (NaN after the episode ended), the strip's near edge, dt."""
    cfg = load_train_config(ev.CONFIG_DIR / "stage3.yaml")
    env = JumperEnv(ev.task_env_config(cfg.env, "T5_gap", level, 10_000, EPISODES), 3, 10_000)
    env.curriculum.levels[:] = level
    obs, _ = env.reset()
    session = ort.InferenceSession(policy, providers=["CPUExecutionProvider"])
    xs = np.full((env.max_episode_steps + 1, EPISODES), np.nan)
    running = np.ones(EPISODES, dtype=bool)
    strip_x = float(np.median(env.goal_w[:, 0] - env.goal_half[:, 0] - env.origin_w[:, 0]))
    for step in range(env.max_episode_steps + 1):
        xs[step, running] = (env.backend.base_pos_w[:, 0] - env.origin_w[:, 0])[running]
        actions = session.run(["actions"], {"obs": obs.astype(np.float32)})[0]
        result = env.step(actions)
        running &= ~result.done
        obs = result.obs
        if not running.any():
            break
    return xs, strip_x, env.dt


def main() -> None:
    level, out = int(sys.argv[1]), sys.argv[2]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for spec in sys.argv[3:]:
        label, policy = spec.split("=", 1)
        xs, strip_x, dt = trajectories(policy, level)
        t = np.arange(xs.shape[0]) * dt
        alive = np.sum(~np.isnan(xs), axis=1) >= EPISODES // 2  # the median over the episodes still running
        med = np.nanmedian(xs[alive], axis=1)
        lo, hi = np.nanpercentile(xs[alive], 10, axis=1), np.nanpercentile(xs[alive], 90, axis=1)
        line, = ax.plot(t[alive], med, label=label)
        ax.fill_between(t[alive], lo, hi, color=line.get_color(), alpha=0.2)
        past = [np.flatnonzero(np.nan_to_num(xs[:, i], nan=-1.0) >= strip_x) for i in range(EPISODES)]
        entry = [p[0] * dt for p in past if p.size]
        metres = []
        for m in range(1, int(strip_x) + 1):
            first = [np.flatnonzero(np.nan_to_num(xs[:, i], nan=-1.0) >= m) for i in range(EPISODES)]
            metres.append(f"{m} m {np.median([f[0] * dt for f in first if f.size]):.1f}")
        print(f"{label}: strip entered in {len(entry)} of {EPISODES}, median {np.median(entry):.1f} s; "
              f"median time past " + ", ".join(metres) + " s", flush=True)
    ax.axhline(strip_x, color="k", ls="--", lw=0.8, label="goal strip's near edge")
    ax.axvline(15.0, color="r", ls=":", lw=0.8, label="last entry for a 5 s hold by 20 s")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("base x from the spawn (m)")
    ax.set_title(f"stage 3 on T5 level {level}: median and 10-90 % of {EPISODES} episodes")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
