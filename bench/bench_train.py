"""Trainer throughput, side by side in one run on the same model and contacts (stage-0 env, N robots):

  ceiling     BatchedSim.step alone (mujoco.batch, native threads, no Python per substep) on the states and
              joint targets of a real collection: what physics allows
  collection  Runner.collect(): policy inference + env step (physics, observations, rewards, terminations,
              resets) + storage, one patch of every env
  iteration   collect + GAE + PPO update (5 epochs x 4 minibatches): what training gets

and the share of the full iteration spent in each part. Goal (issue 5): iteration >= 60 % of the ceiling at
N = 512 on 2 cores. Prints a markdown table and appends it to bench/RESULTS.md.

  python bench/bench_train.py [--envs 512] [--threads 2] [--iterations 3]
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import pathlib
import platform
import sys
import tempfile
import time

import numpy as np

# passive OpenMP waits, as jumper_train.cli: spinning torch threads steal the cores MuJoCo's threads step on
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import torch  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
for sub in ("jumper_train", "jumper_sim", "jumper_policy"):
    sys.path.insert(0, str(ROOT / sub))

from jumper_train.config import load_train_config, with_overrides  # noqa: E402
from jumper_train.gae import compute_gae  # noqa: E402
from jumper_train.runner import Runner  # noqa: E402


class Timer:
    """Wraps a bound method and accumulates its wall time (the wrapped call is the real one)."""

    def __init__(self, obj, name: str):
        self.total = 0.0
        self._fn = getattr(obj, name)

        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                return self._fn(*args, **kwargs)
            finally:
                self.total += time.perf_counter() - t

        setattr(obj, name, timed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", type=int, default=512)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--torch-threads", type=int, default=1, help="torch intra-op threads (config torch_threads)")
    ap.add_argument("--precision", choices=("config", "fp32", "bf16"), default="config",
                    help="PPO update precision (default: the stage-0 config's ppo.bf16_autocast)")
    ap.add_argument("--iterations", type=int, default=3, help="timed training iterations (after one warm-up)")
    ap.add_argument("--no-write", action="store_true", help="do not append to bench/RESULTS.md")
    args = ap.parse_args()
    torch.set_num_threads(1)

    cfg = with_overrides(load_train_config(ROOT / "config/train/stage0.yaml"), n_envs=args.envs, iterations=10**6)
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, n_threads=args.threads), checkpoint_every_s=1e9,
                              torch_threads=args.torch_threads,
                              ppo=cfg.ppo if args.precision == "config"
                              else dataclasses.replace(cfg.ppo, bf16_autocast=args.precision == "bf16"))
    out = tempfile.mkdtemp(prefix="bench_train_")
    runner = Runner(cfg, out, progress=False)
    env = runner.env
    patch = cfg.jumpstart.patch_len
    steps_per_iter = env.n * patch

    def iterate() -> None:
        runner.collect()
        with torch.no_grad():
            last = runner.policy.value(torch.from_numpy(runner.critic_obs))
        s = runner.storage
        s.advantages, s.returns = compute_gae(s.rewards, s.values, s.dones, s.timeout_values, last,
                                              cfg.ppo.gamma, cfg.ppo.lam)
        runner.ppo.update(s, runner.generator)
        runner.policy.update_normalizers(s.obs.flatten(0, 1), s.critic_obs.flatten(0, 1))
        s.clear()

    iterate()  # warm-up: caches, allocator, first normaliser statistics

    # Each round: a timed collection that records its joint targets, then the ceiling: the same targets replayed
    # from the same start states with BatchedSim.step alone, then the timed GAE + update. Interleaving keeps the
    # three measurements under the same background load.
    backend_step = env.backend.step
    physics = Timer(env.backend, "step")
    env_step = Timer(env, "step")
    update = Timer(runner.ppo, "update")
    timed_step = env.backend.step
    ceiling_s = collect_total = total = 0.0
    for _ in range(args.iterations):
        snap = env.state_dict()
        targets = []

        def recording_step(q):
            targets.append(np.array(q))
            timed_step(q)

        env.backend.step = recording_step
        t0 = time.perf_counter()
        runner.collect()
        t1 = time.perf_counter()
        env.backend.step = timed_step
        after = env.state_dict()
        env.load_state_dict(snap)
        t = time.perf_counter()
        for q in targets:
            backend_step(q)
        ceiling_s += time.perf_counter() - t
        runner.obs, runner.critic_obs = env.load_state_dict(after)
        t2 = time.perf_counter()
        with torch.no_grad():
            last = runner.policy.value(torch.from_numpy(runner.critic_obs))
        s = runner.storage
        s.advantages, s.returns = compute_gae(s.rewards, s.values, s.dones, s.timeout_values, last,
                                              cfg.ppo.gamma, cfg.ppo.lam)
        runner.ppo.update(s, runner.generator)
        runner.policy.update_normalizers(s.obs.flatten(0, 1), s.critic_obs.flatten(0, 1))
        s.clear()
        t3 = time.perf_counter()
        collect_total += t1 - t0
        total += (t1 - t0) + (t3 - t2)
    n = args.iterations
    update_s = update.total
    ceiling = steps_per_iter * n / ceiling_s
    collection = steps_per_iter * n / collect_total
    full = steps_per_iter * n / total
    physics_s = physics.total  # the collections' physics only (the replays call the unwrapped step)
    env_python_s = env_step.total - physics_s
    other_collect_s = collect_total - env_step.total
    rest_s = total - collect_total - update_s
    rows = [
        ("raw stepping ceiling (BatchedSim.step only)", ceiling, 100.0),
        ("collection (policy + env + storage)", collection, 100.0 * collection / ceiling),
        ("full iteration (collection + GAE + PPO update)", full, 100.0 * full / ceiling),
    ]
    shares = [
        ("physics (BatchedSim.step)", physics_s), ("env Python (obs, rewards, terminations, resets)", env_python_s),
        ("policy inference + storage (collection)", other_collect_s), ("PPO update (5 x 4 minibatches)", update_s),
        ("GAE + normaliser", rest_s),
    ]
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        f"### bench_train.py — {stamp}",
        "",
        f"stage-0 env (flat, Go2, 250 Hz physics x 5 = 50 Hz control), N = {env.n}, {args.threads} MuJoCo threads, "
        f"{args.torch_threads} torch thread(s), PPO update {'bf16 autocast' if cfg.ppo.bf16_autocast else 'fp32'}, "
        f"patch {patch} steps ({steps_per_iter} env-steps per iteration), networks {cfg.network.actor_hidden}, "
        f"{n} timed iterations; {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"load average at start {load:.2f} (other processes share the cores).",
        "",
        "| measurement | env-steps/s | % of ceiling |",
        "|---|---:|---:|",
        *[f"| {name} | {v:,.0f} | {p:.0f} % |" for name, v, p in rows],
        "",
        "| share of the full iteration | s per iteration | % |",
        "|---|---:|---:|",
        *[f"| {name} | {sec / n:.3f} | {100 * sec / total:.0f} % |" for name, sec in shares],
        "",
        f"goal full iteration >= 60 % of the ceiling: {'met' if full >= 0.6 * ceiling else 'NOT met'} "
        f"({100 * full / ceiling:.0f} %)",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        results = ROOT / "bench" / "RESULTS.md"
        with open(results, "a") as f:
            f.write("\n" + text)
        print(f"appended to {results}")


if __name__ == "__main__":
    main()
