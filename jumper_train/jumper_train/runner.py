"""The JumpER training loop (paper Alg. 1 with rsl_rl's on-policy runner): every iteration collects one patch of
every env with the mixed guide/learner policy, computes GAE returns, runs the PPO update, logs and checkpoints.
"""
from __future__ import annotations

import copy
import dataclasses
import json
import pathlib
import shutil
import signal
import sys
import time

import numpy as np
import torch

from jumper_policy.contract import contract_to_dict

from .checkpoint import load_checkpoint, save_atomic
from .config import TrainConfig, train_config_from_dict
from .configio import to_dict
from .env import JumperEnv
from .gae import compute_gae
from .jumpstart import GuidePolicy, JumpStart, JumpStartSchedule
from .logger import TrainLogger
from .networks import ActorCritic, PolicyModule, average_actor
from .ppo import PPO
from .pretrained import init_from_pretrained
from .storage import RolloutStorage


def kind_success_stats(episodes: list[dict], kinds: tuple[str, ...], endings: tuple[str, ...] = ()) -> dict[str, float]:
    """Per terrain kind, the success of its finished episodes (success_kind/<kind>) and of those among them with a
    moving command (success_moving_kind/<kind>): a zero-command episode passes by standing, on a gap tile too.
    With `endings` (termination names), the share of the kind's episodes each ended (ended_kind/<kind>/<name>;
    several may end one episode): what the robots on one kind fail at."""
    stats = {}
    for kind in kinds:
        done = [e for e in episodes if e["kind"] == kind]
        if done:
            stats[f"success_kind/{kind}"] = float(np.mean([e["success"] for e in done]))
            for name in endings:
                stats[f"ended_kind/{kind}/{name}"] = float(np.mean([name in e["ended_by"] for e in done]))
        moving = [e["success"] for e in done if not e.get("standing", False)]
        if moving:
            stats[f"success_moving_kind/{kind}"] = float(np.mean(moving))
    return stats


class Runner:
    def __init__(self, cfg: TrainConfig, out_dir: str | pathlib.Path, guide: str | None = None,
                 resume: str | None = None, progress: bool = True):
        self.resume_ckpt = load_checkpoint(resume) if resume else None
        if self.resume_ckpt is not None:
            cfg = train_config_from_dict(self.resume_ckpt["config"]) if cfg is None else cfg
            guide = guide or self.resume_ckpt.get("guide")
        self.cfg = cfg
        self.out_dir = pathlib.Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.progress = progress
        torch.set_num_threads(max(1, cfg.torch_threads))
        torch.manual_seed(cfg.seed)
        env_cfg = cfg.env
        if cfg.baseline in ("dense", "dense-pretrained"):
            env_cfg = dataclasses.replace(env_cfg, rewards=env_cfg.rewards + cfg.dense_rewards)
        uses_guide = cfg.baseline == "jumper" and cfg.jumpstart.n0_patches > 0
        if uses_guide and guide is None:
            raise ValueError(f"stage {cfg.stage} with jumpstart.n0_patches = {cfg.jumpstart.n0_patches} needs "
                             "--guide <previous stage's policy.onnx or checkpoint.pt> (or --baseline scratch)")
        if cfg.baseline in ("pretrained", "dense-pretrained") and guide is None:
            raise ValueError(f"--baseline {cfg.baseline} initialises the learner from --guide; none given")
        self.guide_path = guide
        self.env = JumperEnv(env_cfg, cfg.stage, cfg.seed)
        self.guide = GuidePolicy(guide, self.env.contract) if uses_guide else None
        n, patch = self.env.n, cfg.jumpstart.patch_len
        self.policy = ActorCritic(self.env.obs_dim, self.env.critic_obs_dim, 12, cfg.network)
        if cfg.baseline in ("pretrained", "dense-pretrained"):
            init_from_pretrained(self.policy, self.env.contract, guide)
        self.ppo = PPO(self.policy, cfg.ppo)
        self.actor_ema = self._fresh_actor_ema() if cfg.actor_ema_decay > 0 else None
        self.storage = RolloutStorage(patch, n, self.env.obs_dim, self.env.critic_obs_dim, 12)
        self.schedule = JumpStartSchedule(cfg.jumpstart, n)
        self.jumpstart = JumpStart(self.schedule, self.guide, n)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.iteration = 0
        self.env_steps = 0
        self.obs, self.critic_obs = self.env.reset()
        history = None
        if self.resume_ckpt is not None:
            history = self._restore(self.resume_ckpt)
        self.logger = TrainLogger(self.out_dir, history)
        (self.out_dir / "config.json").write_text(json.dumps(to_dict(cfg), indent=1))
        self._stop = False
        self._last_ckpt_time = time.monotonic()

    # ---------------------------------------------------------------------------------------------- the loop
    def learn(self) -> pathlib.Path:
        cfg = self.cfg
        old_handlers = {s: signal.signal(s, self._on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
        bar = self._progress_bar()
        try:
            while self.iteration < cfg.iterations and not self._stop:
                t0 = time.perf_counter()
                stats = self.collect()
                t1 = time.perf_counter()
                with torch.no_grad():
                    last_values = self.policy.value(torch.from_numpy(self.critic_obs))
                s = self.storage
                s.advantages, s.returns = compute_gae(s.rewards, s.values, s.dones, s.timeout_values, last_values,
                                                      cfg.ppo.gamma, cfg.ppo.lam)
                losses = self.ppo.update(s, self.generator)
                # Normaliser statistics move only between iterations: updating them while collecting (rsl_rl) makes
                # the stored old means disagree with the network at the same weights, which the adaptive-KL
                # schedule reads as a huge policy step and answers by collapsing the learning rate.
                self.policy.update_normalizers(s.obs.flatten(0, 1), s.critic_obs.flatten(0, 1))
                if self.actor_ema is not None:
                    average_actor(self.actor_ema, self.policy.policy_module(), cfg.actor_ema_decay)
                s.clear()
                t2 = time.perf_counter()
                self.iteration += 1
                self.env_steps += self.env.n * cfg.jumpstart.patch_len
                steps = self.env.n * cfg.jumpstart.patch_len
                stats.update(losses)
                stats.update({"perf/env_steps_per_s": steps / (t2 - t0), "perf/collect_s": t1 - t0,
                              "perf/update_s": t2 - t1, "perf/env_steps": self.env_steps})
                self.logger.log(self.iteration, stats)
                self._update_bar(bar, stats)
                if cfg.snapshot_every_iterations and self.iteration % cfg.snapshot_every_iterations == 0:
                    self.export_snapshot()
                if time.monotonic() - self._last_ckpt_time >= cfg.checkpoint_every_s:
                    self.checkpoint()
        finally:
            for sig, handler in old_handlers.items():
                signal.signal(sig, handler)
            if bar is not None:
                bar.close()
        path = self.checkpoint()
        self.logger.plot(self.out_dir / "training_curves.png")
        return path

    def collect(self) -> dict[str, float]:
        """One patch (patch_len steps) of every env with the mixed policy; fills the storage."""
        env, cfg = self.env, self.cfg
        n_guide = self.jumpstart.n_guide_patches(self.iteration)
        n_guide_steps = self.jumpstart.guide_steps(self.iteration)
        reward_sum = np.zeros(env.n)
        term_sums: dict[str, float] = {}
        episodes: list[dict] = []
        guide_steps = 0
        for _ in range(cfg.jumpstart.patch_len):
            obs = torch.from_numpy(self.obs)
            critic_obs = torch.from_numpy(self.critic_obs)
            with torch.no_grad():
                dist = self.policy.distribution(obs)
                actions = dist.sample()
                log_prob = dist.log_prob(actions).sum(-1)
                values = self.policy.value(critic_obs)
            executed, guide_mask = self.jumpstart.mix(self.iteration, env, actions.numpy())
            result = env.step(executed)
            self.jumpstart.episodes_ended(result.done)
            timeout_values = torch.zeros(env.n)
            if result.time_out.any():
                ids = np.flatnonzero(result.time_out)
                with torch.no_grad():
                    timeout_values[ids] = self.policy.value(torch.from_numpy(result.terminal_critic_obs[ids]))
            self.storage.add(obs=obs, critic_obs=critic_obs, actions=torch.from_numpy(executed).float(),
                             mean=dist.mean, std=dist.stddev, log_prob=log_prob, values=values,
                             rewards=torch.from_numpy(result.reward).float(),
                             dones=torch.from_numpy(result.done).float(), timeout_values=timeout_values,
                             learner_mask=torch.from_numpy(~guide_mask).float())
            self.obs, self.critic_obs = result.obs, result.critic_obs
            reward_sum += result.reward
            for k, v in result.reward_terms.items():
                term_sums[k] = term_sums.get(k, 0.0) + float(v.mean())
            episodes.extend(result.episodes)
            guide_steps += int(guide_mask.sum())
        stats = {"reward/total": float(reward_sum.mean() / cfg.jumpstart.patch_len),
                 "jumpstart/guide_patches": float(n_guide),
                 "jumpstart/guide_window_patches": n_guide_steps / cfg.jumpstart.patch_len,
                 "jumpstart/guide_step_fraction": guide_steps / (env.n * cfg.jumpstart.patch_len),
                 "curriculum/level": float(env.curriculum.level.mean())}
        kinds = env.cfg.terrain.kinds
        if len(kinds) > 1:  # per terrain kind: its envs' mean level, and the success of its finished episodes
            for k, kind in enumerate(kinds):
                if not np.any(env.kind_ids == k):  # fewer envs than kinds
                    continue
                stats[f"curriculum_kind/{kind}"] = float(env.curriculum.level[env.kind_ids == k].mean())
            stats.update(kind_success_stats(episodes, kinds, tuple(env.terminations.names) + ("time_out",)))
        stats.update({f"reward/{k}": v / cfg.jumpstart.patch_len for k, v in term_sums.items()})
        if episodes:
            stats["episode/count"] = float(len(episodes))
            stats["episode/return"] = float(np.mean([e["return"] for e in episodes]))
            stats["episode/length_s"] = float(np.mean([e["length"] for e in episodes])) * env.dt
            stats["episode/success"] = float(np.mean([e["success"] for e in episodes]))
            for key in ("R_rear", "R_front", "P_base", "P_mono", "T_vel", "T_reach"):
                stats[f"metrics/{key}"] = float(np.mean([e[key] for e in episodes]))
            for name in episodes[0]["terms"]:
                stats[f"episode_terms/{name}"] = float(np.mean([e["terms"][name] for e in episodes]))
            # share of finished episodes ended by each termination term (several may fire together)
            for name in [t for t in env.terminations.names] + ["time_out", "unstable"]:
                stats[f"termination/{name}"] = float(np.mean([name in e["ended_by"] for e in episodes]))
        return stats

    # --------------------------------------------------------------------------------------------- checkpoints
    def snapshot(self) -> dict:
        return {
            "config": to_dict(self.cfg), "contract": contract_to_dict(self.export_contract()),
            "dims": (self.env.obs_dim, self.env.critic_obs_dim, 12), "network": to_dict(self.cfg.network),
            "policy": self.policy.state_dict(), "ppo": self.ppo.state_dict(), "iteration": self.iteration,
            "actor_ema": None if self.actor_ema is None else self.actor_ema.state_dict(),
            "env_steps": self.env_steps, "env": self.env.state_dict(), "torch_rng": torch.get_rng_state(),
            "generator": self.generator.get_state(), "guide": self.guide_path, "history": self.logger.history
            if hasattr(self, "logger") else [],
        }

    def checkpoint(self) -> pathlib.Path:
        snap = self.snapshot()
        path = save_atomic(snap, self.out_dir / "checkpoint.pt")
        # continue from exactly what was saved (MuJoCo's warm start is not part of it), so resuming repeats us
        self.obs, self.critic_obs = self.env.load_state_dict(snap["env"])
        self._last_ckpt_time = time.monotonic()
        return path

    def export_snapshot(self) -> pathlib.Path:
        """The current deterministic policy as <out>/snapshots/policy_itNNNNN.onnx, for picking by eval/sim2sim,
        and the resumable checkpoint of the same iteration beside it (checkpoint_itNNNNN.pt), so a run can be
        continued from a picked snapshot, e.g. one from before a collapse."""
        from .export import ExportParityError, export_policy

        path = self.out_dir / "snapshots" / f"policy_it{self.iteration:05d}.onnx"
        path.parent.mkdir(parents=True, exist_ok=True)
        exports = [(self.policy.policy_module(), path)]
        if self.actor_ema is not None:
            exports.append((self.actor_ema, path.with_name(f"{path.stem}_ema.onnx")))
        for module, onnx_path in exports:
            try:
                export_policy(copy.deepcopy(module), self.export_contract(), onnx_path)
            except ExportParityError as exc:
                # a snapshot is for picking later; losing the run to it is worse than a missing ONNX (export or
                # card makes one from the checkpoint below, and verifies it again)
                print(f"snapshot {self.iteration}: no ONNX written, training goes on: {exc}", file=sys.stderr,
                      flush=True)
        shutil.copyfile(self.checkpoint(), path.with_name(f"checkpoint_it{self.iteration:05d}.pt"))
        return path

    def _restore(self, ckpt: dict) -> list[dict]:
        self.policy.load_state_dict(ckpt["policy"])
        self.ppo.load_state_dict(ckpt["ppo"])
        if self.actor_ema is not None:
            if ckpt.get("actor_ema") is not None:
                self.actor_ema.load_state_dict(ckpt["actor_ema"])
            else:
                self.actor_ema = self._fresh_actor_ema()
                print("resume: the checkpoint has no actor EMA; it starts from the resumed weights", flush=True)
        elif ckpt.get("actor_ema") is not None:
            print("resume: actor_ema_decay is 0, so the checkpoint's moving average of the actor is dropped "
                  "(it is no longer updated, saved or exported)", flush=True)
        self.iteration = int(ckpt["iteration"])
        self.env_steps = int(ckpt["env_steps"])
        self.obs, self.critic_obs = self.env.load_state_dict(ckpt["env"])
        if self.env.resume_note:
            print(f"resume: {self.env.resume_note}", flush=True)
        torch.set_rng_state(ckpt["torch_rng"])
        self.generator.set_state(ckpt["generator"])
        return ckpt.get("history", [])

    def _fresh_actor_ema(self) -> PolicyModule:
        """A copy of the learner's deterministic policy, averaged from here on (never trained directly)."""
        return copy.deepcopy(self.policy.policy_module()).requires_grad_(False).eval()

    def export_contract(self):
        from jumper_policy.contract import Provenance

        prov = Provenance(config_hash=self.cfg.hash(), iteration=self.iteration, env_steps=self.env_steps,
                          created_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
        return dataclasses.replace(self.env.contract, provenance=prov)

    def _on_signal(self, signum, frame) -> None:
        # first signal: finish the current iteration, then the loop writes the checkpoint and returns;
        # a second one means "now": the last periodic checkpoint is still intact (writes are atomic)
        if self._stop:
            raise KeyboardInterrupt
        self._stop = True

    # ------------------------------------------------------------------------------------------------ display
    def _progress_bar(self):
        if not self.progress:
            return None
        from tqdm import tqdm

        return tqdm(total=self.cfg.iterations, initial=self.iteration, desc=f"stage {self.cfg.stage}",
                    dynamic_ncols=True)

    def _update_bar(self, bar, stats: dict) -> None:
        if bar is None:
            return
        bar.update(1)
        bar.set_postfix({"steps/s": f"{stats['perf/env_steps_per_s']:.0f}",
                         "return": f"{stats.get('episode/return', float('nan')):.2f}",
                         "level": f"{stats['curriculum/level']:.2f}",
                         "n_t": int(stats["jumpstart/guide_patches"])}, refresh=False)
