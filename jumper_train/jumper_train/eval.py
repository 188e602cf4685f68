"""`jumper-train eval`: paper Table II metrics of an exported policy on held-out seeds, as JSON and a markdown table.

The policy runs through onnxruntime (the deployed artifact) in the training env of its stage, on one terrain kind
at one fixed level, with env and terrain seeds never used in training (training uses seed 1 and terrain seed 0).
Each of the K envs contributes its first full episode (taking the first K finished episodes would favour short,
failed ones). Per-step quantities are averaged over the episode's steps, then mean +- std over episodes.

Metrics, all normalised to [0, 1] (paper Table II notes) except level and success:
  R_rear   leg-on-air reward of the rear legs: mean over steps and both rear feet of
           1{foot not in contact} * min(1, foot height above terrain / metrics.rear_target_height_m).
  R_front  the same for the front foot that is not the stance foot (target metrics.front_target_height_m): the
           paper's "monoped posture" leg-on-air column.
  P_base   base collision penalty: share of steps in which any of base, hips, thighs or calves touches.
  P_mono   hand collision penalty: share of steps after the stand-up grace period (the non_stance_foot_contact
           termination's grace_steps, 50 by default) in which any foot but the stance foot touches.
  T_vel    velocity-tracking return: mean over steps of exp(-||min(v, v_cmd) - v_cmd||^2 / 0.25) (Table I's
           track_lin_vel kernel, heading frame); velocity stages only.
  T_reach  goal-reaching progress: clip(1 - final distance to the goal / initial distance, 0, 1); terrains with a
           goal only.
  H_hold   stage 0 only: share of the steps of the episode's last metrics.hold_window_s (5 s) in which the handstand
           is held: both rear feet off the ground and the body x axis >= metrics.hold_min_pitch_deg (45 deg: closer
           to vertical than to horizontal) below the horizon.
  level    the terrain level evaluated (0-9).
  success  % of episodes that ended without a failure termination and, for velocity stages, made good at least
           metrics.min_progress_fraction of the commanded distance (the integral of the heading-frame velocity
           along the commanded direction against that of the commanded speed; a zero command passes) (goal
           stages: reached the goal region; stage 0:
           ran the full episode and held the handstand in every step of the last 5 s, H_hold = 1).
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib
from typing import Any

import numpy as np

from jumper_policy.contract import read_from_onnx
from jumper_sim.terrain import N_LEVELS

from .config import load_train_config

METRICS = ("R_rear", "R_front", "P_base", "P_mono", "T_vel", "T_reach", "H_hold")
REPO = pathlib.Path(__file__).resolve().parents[2]
CONFIG_DIR = REPO / "config" / "train"
MAX_EVAL_ENVS = 512
# The two flat tasks of stage 1 differ by their command (paper Sec. V): T1 balancing holds still on the stance foot
# (every command zero), T2 upward hopping tracks the stage's velocity commands, which one foot can only do by hopping
# (every command drawn from the config's ranges). "flat" keeps the config's mix (commands.zero_fraction). The
# stage-2 terrains are velocity-tracking tasks (paper T3, T4): moving commands only, whatever share of standing
# episodes the config trains with. T5/T6 for a velocity policy (stage 2 trains on gaps too): moving as well.
TASK_ZERO_FRACTION = {"T1_balancing": 1.0, "T2_hopping": 0.0, "T3_rough": 0.0, "T4_slope": 0.0, "T4_stairs": 0.0,
                      "T5_gap": 0.0, "T6_stones": 0.0}
FLAT_TASKS = ("T1_balancing", "T2_hopping")


def task_commands(commands: Any, terrain: str) -> Any:
    """The stage's CommandConfig for one evaluated task: T1-T4 fix the share of zero commands (TASK_ZERO_FRACTION)."""
    if terrain in TASK_ZERO_FRACTION and commands.type == "velocity":
        return dataclasses.replace(commands, zero_fraction=TASK_ZERO_FRACTION[terrain])
    return commands


def terrain_kinds(terrain: str) -> tuple[str, ...]:
    """The playground of one evaluated task: () = the trainer's plane (flat, T1, T2), else that one terrain kind."""
    return () if terrain == "flat" or terrain in FLAT_TASKS else (terrain,)


def task_env_config(env: Any, terrain: str, level: int, seed: int, n_envs: int, n_threads: int | None = None,
                    goal_offset_m: float | None = None, latency_ms: tuple[float, float] | None = None) -> Any:
    """A stage's EnvConfig narrowed to one evaluated task: its terrain kind alone (T1/T2: the plane) at one fixed
    level, its commands (task_commands), a held-out terrain seed, no curriculum, every env starting at step 0.

    Goals: at the centre of the course's goal strip (the training's commands.goal_offset_x_m is not drawn), or with
    goal_offset_m that far past it in every episode; the playground then has the next level's tile as well, so
    that the goal region has ground under it (levels 0..N_LEVELS - 2).

    Action latency: the training's env.action_latency_s (drawn per episode), or latency_ms (low, high) instead, so
    that rows stay comparable when training's range moves on."""
    kinds = terrain_kinds(terrain)
    latency_s = env.action_latency_s
    if latency_ms is not None:  # EnvConfig checks the range (finite, 0 <= low <= high)
        latency_s = tuple(float(v) / 1e3 for v in latency_ms)
    offset = 0.0 if goal_offset_m is None else float(goal_offset_m)
    if not (math.isfinite(offset) and offset >= 0.0):
        raise ValueError(f"--goal-offset-m must be >= 0 (past the strip along the course), got {goal_offset_m}")
    n_levels = level + 1 if goal_offset_m is None else level + 2
    if n_levels > N_LEVELS:
        raise ValueError(f"--goal-offset-m needs the tile after the evaluated one: level must be <= {N_LEVELS - 2}")
    commands = task_commands(env.commands, terrain)
    if commands.type == "goal":
        commands = dataclasses.replace(commands, goal_offset_x_m=(offset, offset))
    return dataclasses.replace(
        env, n_envs=n_envs, n_threads=env.n_threads if n_threads is None else n_threads,
        commands=commands, action_latency_s=latency_s,
        terrain=dataclasses.replace(env.terrain, kinds=kinds, seed=seed, kind_weights=(),
                                    stones_2d=env.terrain.stones_2d and kinds == ("T6_stones",)),
        curriculum=dataclasses.replace(env.curriculum, enabled=False, n_levels=n_levels, init_max_level=0),
        init=dataclasses.replace(env.init, random_initial_episode_step=False))


def evaluate(policy: str | pathlib.Path, terrain: str = "flat", level: int = 0, episodes: int = 20,
             config: str | pathlib.Path | None = None, seed: int = 10_000, n_envs: int | None = None,
             goal_offset_m: float | None = None, latency_ms: tuple[float, float] | None = None) -> dict[str, Any]:
    import onnxruntime as ort

    from .env import JumperEnv

    policy = pathlib.Path(policy)
    contract = read_from_onnx(policy)
    config_path = pathlib.Path(config) if config else CONFIG_DIR / f"stage{contract.stage}.yaml"
    cfg = load_train_config(config_path)
    if episodes < 1 or episodes > MAX_EVAL_ENVS:
        raise ValueError(f"--episodes must be in 1..{MAX_EVAL_ENVS}, got {episodes}")
    if not 0 <= level <= 9:
        raise ValueError(f"--level must be in 0..9, got {level}")
    # T1/T2 are flat ground: the trainer's plane (stage 1 trains on it); every task with its own commands
    kinds = terrain_kinds(terrain)
    env_cfg = task_env_config(cfg.env, terrain, level, seed, episodes if n_envs is None else max(n_envs, episodes),
                              goal_offset_m=goal_offset_m, latency_ms=latency_ms)
    env = JumperEnv(env_cfg, contract.stage, seed)
    config_label = _display_path(config_path)
    mismatch = _contract_mismatch(env.contract, contract)
    card = policy.parent / "card.json"
    if mismatch and config is None and card.is_file():
        # a shipped policy whose stage config has moved on (training goes on with new terms): its card holds the
        # config it trained under
        from .config import train_config_from_dict

        own = train_config_from_dict(json.loads(card.read_text())["config"])
        own_env = JumperEnv(task_env_config(own.env, terrain, level, seed, env_cfg.n_envs,
                                            goal_offset_m=goal_offset_m, latency_ms=latency_ms),
                            contract.stage, seed)
        if not _contract_mismatch(own_env.contract, contract):
            print(f"eval: {_display_path(config_path)} has moved on from {policy} ({', '.join(mismatch)} differ): "
                  f"evaluating under the config in {_display_path(card)}", flush=True)
            env, config_label, mismatch = own_env, _display_path(card), []
    if mismatch:
        raise ValueError(f"{policy} does not match the stage-{contract.stage} config ({config or 'default'}): "
                         f"{', '.join(mismatch)} differ")
    env.curriculum.levels[:] = level
    obs, _ = env.reset()
    session = ort.InferenceSession(str(policy), providers=["CPUExecutionProvider"])
    first: dict[int, dict] = {}
    max_steps = env.max_episode_steps + 1
    for _ in range(max_steps):
        actions = session.run(["actions"], {"obs": obs.astype(np.float32)})[0]
        before = env.episode_step.copy()
        result = env.step(actions)
        done_ids = np.flatnonzero(result.done)
        for rec, i in zip(result.episodes, done_ids):
            if i not in first and i < episodes:
                first[int(i)] = dict(rec, length=int(before[i]) + 1)
        obs = result.obs
        if len(first) >= episodes:
            break
    records = [first[i] for i in sorted(first)]
    velocity = contract.command_type == "velocity"
    summary: dict[str, Any] = {}
    for key in METRICS:
        if (key == "T_vel" and not velocity or key == "T_reach" and not kinds
                or key == "P_mono" and contract.stage == 0 or key == "H_hold" and contract.stage != 0):
            summary[key] = None
            continue
        values = np.array([r[key] for r in records])
        summary[key] = {"mean": float(values.mean()), "std": float(values.std())}
    success = np.array([r["success"] for r in records], dtype=float)
    goal_entry = None
    if contract.command_type == "goal" and kinds:
        goal_entry = entry_times(records, env.max_episode_steps * env.dt, env.contract.goal_hold_s)
    return {
        "policy": str(policy), "stage": contract.stage, "terrain": terrain, "level": level, "seed": seed,
        # which config built the terrain, and what its tile at this level is (a level means what the config says)
        "config": config_label,
        "goal_offset_m": goal_offset_m,  # None: the goal strip's centre
        # the command latency drawn per episode (the config's, or --latency-ms), as the whole physics steps it ran
        "action_latency_ms": [float(k * env.physics.timestep_s * 1e3) for k in env.latency_range_substeps],
        "tile_features": dict(env.playground.tiles[level][0].features) if env.playground is not None else {},
        "episodes": len(records), "metrics": summary,
        "success_pct": {"mean": float(100 * success.mean()), "std": float(100 * success.std())},
        "mean_episode_length_s": float(np.mean([r["length"] for r in records]) * env.dt),
        "ended_by": endings(records),
        "goal_entry": goal_entry,
        "per_episode": records,
    }


def entry_times(records, episode_s: float, hold_s: float) -> dict[str, Any]:
    """When the episodes first entered the goal region: how many did, the median and 90th-percentile time, and how
    many time-outs entered too late to finish the hold (after episode_s - hold_s) or never entered."""
    entry = np.array([r["goal_entry_s"] for r in records if r.get("goal_entry_s") is not None], dtype=float)
    time_outs = [r for r in records if r["time_out"] and not r["success"]]
    late = sum(1 for r in time_outs if r.get("goal_entry_s") is not None and r["goal_entry_s"] > episode_s - hold_s)
    return {
        "entered": int(entry.size), "median_s": float(np.median(entry)) if entry.size else None,
        "p90_s": float(np.percentile(entry, 90)) if entry.size else None,
        "latest_in_time_s": float(episode_s - hold_s),
        "time_outs_entered_late": late,
        "time_outs_never_entered": sum(1 for r in time_outs if r.get("goal_entry_s") is None),
    }


def entry_words(entry: dict[str, Any], episodes: int) -> str:
    if not entry["entered"]:
        return f"Goal region entered in 0 of {episodes} episodes."
    return (f"Goal region entered in {entry['entered']} of {episodes} episodes, {entry['median_s']:.1f} s after the "
            f"start (median; 90 % by {entry['p90_s']:.1f} s; the hold ends in time from an entry by "
            f"{entry['latest_in_time_s']:.1f} s). Time-outs: {entry['time_outs_entered_late']} entered too late, "
            f"{entry['time_outs_never_entered']} never.")


def endings(records) -> dict[str, int]:
    """How the episodes ended, most frequent first: the termination terms joined by '+', an illegal contact with the
    bodies that touched ('illegal_contact (FL_calf)'), '?' for one that ended on none (an eval cut off early)."""
    counts: dict[str, int] = {}
    for rec in records:
        names = []
        for name in rec["ended_by"]:
            bodies = rec.get("forbidden_contacts") if name == "illegal_contact" else None
            names.append(f"{name} ({', '.join(bodies)})" if bodies else name)
        key = "+".join(names) or "?"
        counts[key] = counts.get(key, 0) + 1
    return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def endings_words(counts: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in counts.items())


def tile_words(features: dict[str, float]) -> str:
    """A tile's realised features as 'gap_m 0.1, n_gaps 4, ...'."""
    return ", ".join(f"{k} {v:g}" for k, v in features.items())


def _contract_mismatch(env_contract: Any, policy_contract: Any) -> list[str]:
    """The contract fields that make a policy's observations or actions mean something else in this env."""
    return [f for f in ("observation_terms", "action_scale", "action_offset", "kp", "kd", "control_period_s",
                        "height_grid_body", "height_grid_foot", "command_type")
            if getattr(env_contract, f) != getattr(policy_contract, f)]


def _display_path(path: pathlib.Path) -> str:
    """The path relative to the repository when it is inside it (reports stay the same across checkouts)."""
    resolved = path.resolve()
    try:
        return str(resolved.relative_to(REPO))
    except ValueError:
        return str(resolved)


def parse_levels(text: str | int) -> tuple[int, ...]:
    """'3' -> (3,), '0,3,6' -> (0, 3, 6), '0-9' -> (0, ..., 9); each level in 0..9, listed once, ascending."""
    levels: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            if "-" in part[1:]:
                lo, hi = (int(v) for v in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                levels.extend(range(lo, hi + 1))
            else:
                levels.append(int(part))
        except ValueError:
            raise ValueError(f"--level {text!r}: expected a level 0-9, a list (0,3,6) or a range (0-9)") from None
    bad = [v for v in levels if not 0 <= v <= 9]
    if bad:
        raise ValueError(f"--level {text!r}: levels must be in 0..9, got {bad}")
    return tuple(sorted(set(levels)))


def level_reached(results: list[dict[str, Any]], min_success_pct: float) -> int | None:
    """The highest evaluated level whose success, and that of every evaluated level below it, is at least
    min_success_pct; None when the lowest evaluated level already falls short."""
    reached = None
    for result in sorted(results, key=lambda r: r["level"]):
        if result["success_pct"]["mean"] < min_success_pct:
            break
        reached = result["level"]
    return reached


def levels_markdown(results: list[dict[str, Any]], min_success_pct: float) -> str:
    """One line per level (success, mean episode length) and the level reached."""
    results = sorted(results, key=lambda r: r["level"])
    reached = level_reached(results, min_success_pct)
    lines = [f"Level sweep of `{results[0]['policy']}` on {results[0]['terrain']}: {results[0]['episodes']} "
             f"episodes per level, seed {results[0]['seed']}; level reached (success >= {min_success_pct:g} % there "
             f"and at every level below): {'none' if reached is None else reached}", "",
             "| level | success | mean episode length | goal entered (median) |", "|---|---|---|---|"]
    lines += [f"| {r['level']} | {r['success_pct']['mean']:.0f}% | {r['mean_episode_length_s']:.1f} s | "
              f"{_entry_cell(r.get('goal_entry'))} |" for r in results]
    return "\n".join(lines) + "\n"


def _entry_cell(entry: dict[str, Any] | None) -> str:
    """'93 at 13.5 s' ('-' for a policy without a goal, or a report from before goal_entry was recorded)."""
    if not entry:
        return "-"
    return f"{entry['entered']} at {entry['median_s']:.1f} s" if entry["entered"] else "0"


def _fmt(m: dict | None) -> str:
    if m is None:
        return "-"
    return f"{m['mean']:.2f} ± {m['std']:.2f}"


def markdown(result: dict[str, Any]) -> str:
    head = ("| stage | terrain | R_rear ↑ | R_front ↑ | P_base ↓ | P_mono ↓ | T_vel ↑ | T_reach ↑ | H_hold ↑ | level "
            "| success |")
    sep = "|" + "---|" * 11
    m = result["metrics"]
    row = (f"| {result['stage']} | {result['terrain']} | " + " | ".join(_fmt(m[k]) for k in METRICS)
           + f" | {result['level']} | {result['success_pct']['mean']:.0f}% |")
    # reports written before the config was recorded have neither key
    source = f", config `{result['config']}`" if result.get("config") else ""
    if result.get("goal_offset_m") is not None:
        source += f", the goal {result['goal_offset_m']:g} m past the strip's centre"
    if result.get("action_latency_ms") is not None:  # recorded since session 16
        low, high = result["action_latency_ms"]
        source += f", command latency {low:g}-{high:g} ms (drawn per episode)"
    tile = result.get("tile_features") or {}
    tile_line = f"Tile at this level: {tile_words(tile)}\n\n" if tile else ""
    ends = result.get("ended_by")  # reports written before the endings were recorded have none
    ends_line = f"Episodes ended by: {endings_words(ends)}\n\n" if ends else ""
    entry = result.get("goal_entry")  # goal policies only (and reports written since session 15)
    if entry:
        ends_line += entry_words(entry, result["episodes"]) + "\n\n"
    return (f"Evaluation of `{result['policy']}`: {result['episodes']} episodes, seed {result['seed']}{source}, mean "
            f"episode length {result['mean_episode_length_s']:.2f} s (definitions: jumper_train/eval.py)\n\n"
            f"{tile_line}{ends_line}{head}\n{sep}\n{row}\n")


def write_report(result: dict[str, Any], out_dir: str | pathlib.Path) -> tuple[pathlib.Path, pathlib.Path]:
    """eval_stage<N>_<terrain>_L<level>.json and .md under out_dir; with a config other than the stage's own, its
    name is appended (..._L0_stage3_paper_ramps.json), so rows of two configs can share a folder."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = f"eval_stage{result['stage']}_{result['terrain']}_L{result['level']}"
    config = result.get("config")
    if config and config != f"config/train/stage{result['stage']}.yaml":
        name += f"_{pathlib.Path(config).stem}"  # another config's level is another terrain: its own file
    if result.get("goal_offset_m") is not None:
        name += f"_goal{result['goal_offset_m']:+g}m"
    json_path = out / f"{name}.json"
    md_path = out / f"{name}.md"
    json_path.write_text(json.dumps(result, indent=1, default=lambda x: None if isinstance(x, float)
                                    and not math.isfinite(x) else x))
    md_path.write_text(markdown(result))
    return json_path, md_path


def record_video(policy: str | pathlib.Path, path: str | pathlib.Path, seconds: float = 5.0,
                 terrain: str | None = None, level: int = 0, seed: int = 10_000) -> pathlib.Path | None:
    """A short GIF/WebP of one robot run by the exported policy (jumper_sim.render; needs MUJOCO_GL=egl).
    terrain None: the stage config's first terrain kind (flat for stages 0 and 1)."""
    import onnxruntime as ort

    from jumper_sim.render import VideoRecorder

    from .env import JumperEnv

    policy = pathlib.Path(policy)
    contract = read_from_onnx(policy)
    cfg = load_train_config(CONFIG_DIR / f"stage{contract.stage}.yaml")
    if terrain is None:
        terrain = cfg.env.terrain.kinds[0] if cfg.env.terrain.kinds else "flat"
    env = JumperEnv(task_env_config(cfg.env, terrain, level, seed, n_envs=1, n_threads=1), contract.stage, seed)
    env.curriculum.levels[:] = level
    obs, _ = env.reset()
    session = ort.InferenceSession(str(policy), providers=["CPUExecutionProvider"])
    recorder = VideoRecorder(env.backend.model, path, fps=25.0)
    for k in range(int(round(seconds / env.dt))):
        t = k * env.dt
        if recorder.due(t):
            recorder.maybe_capture(env.backend.model, env.backend.get_data(0), t)
        obs = env.step(session.run(["actions"], {"obs": obs.astype(np.float32)})[0]).obs
    return recorder.close()


def probe_guide(guide: str | pathlib.Path, stage: int, terrain: str, level: int = 0, episodes: int = 48,
                seed: int = 10_000, config: str | pathlib.Path | None = None) -> dict[str, Any]:
    """A policy of an earlier stage alone, for whole episodes, in `stage`'s env (its terminations, commands fed
    through the guide adapter as in training): can it guide that stage? How episodes end, how many succeed, and
    how far along +x the base got (m, from the spawn). Stage 3's first run needed this: its stage-2 guide fell
    whenever a pit came into view, which no eval of stage 2 on its own terrains could show."""
    from .env import JumperEnv
    from .jumpstart import GuidePolicy

    cfg = load_train_config(config or CONFIG_DIR / f"stage{stage}.yaml")
    if not 1 <= episodes <= MAX_EVAL_ENVS:
        raise ValueError(f"--episodes must be in 1..{MAX_EVAL_ENVS}, got {episodes}")
    env = JumperEnv(task_env_config(cfg.env, terrain, level, seed, episodes), stage, seed)
    env.curriculum.levels[:] = level
    policy = GuidePolicy(guide, env.contract)
    policy.reset_history(env.n)
    env.reset()
    x0 = env.origin_w[:, 0].copy()
    alive = np.ones(env.n, dtype=bool)
    x_max = np.zeros(env.n)
    records: dict[int, dict] = {}
    for _ in range(env.max_episode_steps + 1):
        actions = policy.act(env.observation_inputs(policy.contract.height_grid_body, policy.contract.height_grid_foot))
        x = env.backend.base_pos_w[:, 0] - x0
        x_max = np.where(alive, np.maximum(x_max, x), x_max)
        result = env.step(actions)
        for rec, i in zip(result.episodes, np.flatnonzero(result.done)):
            if alive[i]:
                alive[i] = False
                records[int(i)] = rec
        if not alive.any():
            break
    return {"guide": str(guide), "stage": stage, "terrain": terrain, "level": level, "seed": seed,
            "episodes": len(records), "success_pct": 100.0 * float(np.mean([r["success"] for r in records.values()])),
            "ended_by": endings(records.values()),
            "x_max_m_quantiles": {q: float(np.quantile(x_max, q)) for q in (0.1, 0.25, 0.5, 0.75, 0.9)},
            "tile_features": dict(env.playground.tiles[level][0].features) if env.playground is not None else {}}
