"""JumpER's jump-start pieces: the patch schedule and the frozen guide policy (paper Alg. 1, Sec. III-C).

Every episode is a sequence of patches of `patch_len` env steps. The guide acts in the first n_t patches of each
episode, n_t = max(0, n0 - floor(it / m)), the learner after. Optionally the last patch is not dropped at once but
shrinks one env step at a time (`final_patch_decay_iterations`), so the learner takes the start of the episode over
backwards, as in jump-start RL's backward curriculum. The guide is a frozen exported policy with its own
observation spec (stage 2's learner sees heightmaps, its stage-1 guide does not).
"""
from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
import torch

from jumper_policy.contract import PolicyContract, contract_from_dict, read_from_onnx
from jumper_policy.observations import ActionMap, ObservationBuilder, ObservationInputs


@dataclasses.dataclass(frozen=True)
class JumpStartConfig:
    n0_patches: int = 2            # paper: 2 guide patches of 25 steps cover the stand-up phase
    patch_len: int = 25            # env steps per patch = env steps per env per PPO iteration
    m_paper_iterations: int = 300  # paper's schedule interval, at the paper's env count
    n_paper_envs: int = 4096       # IsaacLab default num_envs, the scale the paper's m refers to
    # Iterations between drops, replacing the env-count scaling below: for budgets far below the paper's (on 2
    # CPU cores the scaled m = 2400 iterations at N = 512 is ~1.5 h per drop). None: the paper's rule.
    interval_iterations: int | None = None
    # None: the paper's staircase, the last patch (n_t 1 -> 0) dropped at once at it = n0 * m. K: from it = (n0-1) * m,
    # when n_t reaches 1, the guide's window shrinks from patch_len env steps to 0 linearly over K iterations.
    final_patch_decay_iterations: int | None = None

    def __post_init__(self):
        if self.n0_patches < 0 or self.patch_len < 1 or self.m_paper_iterations < 1 or self.n_paper_envs < 1:
            raise ValueError("jumpstart: n0_patches >= 0, patch_len >= 1, m_paper_iterations >= 1, n_paper_envs >= 1")
        if self.interval_iterations is not None and self.interval_iterations < 1:
            raise ValueError("jumpstart.interval_iterations must be >= 1 or null")
        if self.final_patch_decay_iterations is not None and self.final_patch_decay_iterations < 1:
            raise ValueError("jumpstart.final_patch_decay_iterations must be >= 1 or null")


class JumpStartSchedule:
    """n_t = max(0, n0 - floor(it / m)), and the guide's window in env steps (n_t * patch_len, or the decaying last
    patch).

    m is scaled with the env count so that the number of env steps between two schedule drops equals the paper's:
    m * N * patch_len = m_paper * N_paper * patch_len  =>  m = m_paper * N_paper / N (rounded, >= 1).
    """

    def __init__(self, cfg: JumpStartConfig, n_envs: int):
        self.cfg = cfg
        if cfg.interval_iterations is not None:
            self.interval_iterations = cfg.interval_iterations
        else:
            self.interval_iterations = max(1, round(cfg.m_paper_iterations * cfg.n_paper_envs / n_envs))

    def n_guide_patches(self, iteration: int) -> int:
        """Patches the guide acts in, counting a partly decayed last patch as one."""
        return math.ceil(self.guide_steps(iteration) / self.cfg.patch_len)

    def guide_steps(self, iteration: int) -> int:
        """Env steps at the start of each episode in which the guide acts."""
        cfg, m = self.cfg, self.interval_iterations
        n_t = max(0, cfg.n0_patches - math.floor(iteration / m))
        decay = cfg.final_patch_decay_iterations
        if decay is None or cfg.n0_patches == 0 or n_t > 1:
            return n_t * cfg.patch_len
        since = iteration - (cfg.n0_patches - 1) * m  # iterations since n_t reached 1
        return max(0, cfg.patch_len - math.floor(since * cfg.patch_len / decay))

    def guide_mask(self, iteration: int, episode_step: np.ndarray) -> np.ndarray:
        """(N,) bool: envs whose current step lies in the guide's window at the start of their episode."""
        return np.asarray(episode_step) < self.guide_steps(iteration)


class GuidePolicy:
    """A frozen exported policy: ONNX (onnxruntime) or a jumper_train checkpoint (torch), with its own contract.

    `act` returns the guide's actions mapped into the learner's action space through the joint targets they command
    (q* = offset + scale * clip(a)), so guide and learner may differ in action scale; gains, control period and
    joint order must agree because they are physics, not policy.
    """

    def __init__(self, path: str | pathlib.Path, learner: PolicyContract):
        path = pathlib.Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"guide policy {path} does not exist")
        if path.suffix == ".onnx":
            import onnxruntime as ort

            self.contract = read_from_onnx(path)
            opts = ort.SessionOptions()
            opts.intra_op_num_threads = 1
            opts.inter_op_num_threads = 1
            session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
            self._run = lambda obs: session.run(["actions"], {"obs": obs})[0]
        elif path.suffix == ".pt":
            from .checkpoint import policy_from_checkpoint

            module, contract_dict = policy_from_checkpoint(path)
            self.contract = contract_from_dict(contract_dict)

            def run(obs: np.ndarray) -> np.ndarray:
                with torch.no_grad():
                    return module(torch.from_numpy(obs)).numpy()

            self._run = run
        else:
            raise ValueError(f"guide policy {path}: expected a .onnx export or a .pt checkpoint")
        self.path = path
        self._check_compatible(learner)
        self.learner = learner
        self._guide_targets, self._learner_targets = ActionMap(self.contract), ActionMap(learner)
        self.builder = ObservationBuilder.from_contract(self.contract)
        self.history = None

    def _check_compatible(self, learner: PolicyContract) -> None:
        g = self.contract
        problems = []
        if g.joint_names != learner.joint_names:
            problems.append(f"joint order {g.joint_names} != learner's {learner.joint_names}")
        if not np.allclose(g.kp, learner.kp) or not np.allclose(g.kd, learner.kd):
            problems.append(f"PD gains kp={g.kp[:3]}.. kd={g.kd[:3]}.. differ from the learner's")
        if not math.isclose(g.control_period_s, learner.control_period_s, rel_tol=1e-6):
            problems.append(f"control period {g.control_period_s} s != learner's {learner.control_period_s} s")
        if problems:
            raise ValueError(f"guide policy {self.path} cannot drive this env: " + "; ".join(problems))

    def reset_history(self, n_envs: int, env_ids: np.ndarray | None = None) -> None:
        if self.builder.needs_history:
            if self.history is None or self.history.n_envs != n_envs:
                self.history = self.builder.make_history(n_envs)
            self.history.reset(env_ids)

    def to_guide_actions(self, learner_actions: np.ndarray) -> np.ndarray:
        """Learner-space actions -> the guide's action space, for its last_action input. Not clipped: the env and
        the controller both feed a policy its own raw last action, beyond the clip too (the targets are clipped)."""
        lrn, g = self._learner_targets, self._guide_targets
        return (lrn.offset + lrn.scale * np.asarray(learner_actions) - g.offset) / g.scale

    def act(self, inputs: ObservationInputs) -> np.ndarray:
        """Guide actions for all N envs of `inputs` (last_action in learner space), in learner space."""
        guide_inputs = dataclasses.replace(inputs, last_action=self.to_guide_actions(inputs.last_action))
        if self.contract.stage == 0 and inputs.velocity_command is not None:
            # The stage-0 prior only ever saw a zero command; its normaliser has ~zero variance there, so a
            # stage-1 command would reach its network amplified ~10x. It is asked to do what it knows: stand up.
            guide_inputs = dataclasses.replace(guide_inputs, velocity_command=np.zeros_like(inputs.velocity_command))
        obs = self.builder.build(guide_inputs, self.history).astype(np.float32)
        a_g = np.asarray(self._run(obs), dtype=np.float64)
        return self.to_learner_actions(a_g).astype(np.float32)

    def to_learner_actions(self, guide_actions: np.ndarray) -> np.ndarray:
        """The guide's actions in learner space, commanding the guide's joint targets. Where the guide's clip binds
        the raw action is kept if the learner's own clip gives the same targets (the same action space: a policy
        probed alone sees its raw last action, as in training), else the clipped one."""
        g, lrn = self._guide_targets, self._learner_targets
        targets = g(guide_actions)  # the guide's clip applied
        raw = (g.offset + g.scale * guide_actions - lrn.offset) / lrn.scale
        clipped = (targets - lrn.offset) / lrn.scale
        same_targets = np.isclose(lrn(raw), targets, rtol=0.0, atol=1e-9)
        return np.where(same_targets, raw, clipped)


class JumpStart:
    """The mixed policy of Alg. 1: per env, the guide's action in the first n_t patches of its episode, the
    learner's after. With guide None (stage 0, baselines) it passes the learner's actions through."""

    def __init__(self, schedule: JumpStartSchedule, guide: GuidePolicy | None, n_envs: int):
        self.schedule = schedule
        self.guide = guide
        self.n_envs = n_envs
        if guide is not None:
            guide.reset_history(n_envs)

    def n_guide_patches(self, iteration: int) -> int:
        return self.schedule.n_guide_patches(iteration) if self.guide is not None else 0

    def guide_steps(self, iteration: int) -> int:
        return self.schedule.guide_steps(iteration) if self.guide is not None else 0

    def mix(self, iteration: int, env, learner_actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(executed actions, guide mask (N,) bool) for the env's current step."""
        executed = np.array(learner_actions, dtype=np.float64)
        mask = np.zeros(self.n_envs, dtype=bool)
        if self.guide is None:
            return executed, mask
        keeps_history = self.guide.builder.needs_history  # its history must see every step
        if self.guide_steps(iteration) > 0 or keeps_history:
            mask = self.schedule.guide_mask(iteration, env.episode_step)
            if mask.any() or keeps_history:
                grids = (self.guide.contract.height_grid_body, self.guide.contract.height_grid_foot)
                guide_actions = self.guide.act(env.observation_inputs(*grids))
                executed[mask] = guide_actions[mask]
        return executed, mask

    def episodes_ended(self, done: np.ndarray) -> None:
        if self.guide is not None and done.any():
            self.guide.reset_history(self.n_envs, np.flatnonzero(done))
