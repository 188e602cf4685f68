"""jumper-train: train, evaluate and export the JumpER policies (stage 0 handstand prior -> stage 3 goal reaching)."""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import sys

# torch's OpenMP threads spin-wait by default; on 2 cores shared with MuJoCo's stepping threads (and anything else
# running) that made one PPO update 5-7x slower here (21-33 s instead of 4.5 s, measured). Must be set before torch
# loads its OpenMP runtime, i.e. before the first `import torch` in this process.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

DEFAULT_CONFIG_DIR = pathlib.Path(__file__).resolve().parents[2] / "config" / "train"

BASELINE_HELP = """training variant (paper Table II), flags on the same configs:
  jumper            JumpER: frozen --guide acts in the first n_t patches of every episode, fresh learner (default)
  scratch           vanilla PPO from scratch: no guide
  pretrained        PPO (pre): learner initialised from --guide (a checkpoint.pt), no guide actions
  dense             PPO (dense): no guide, the config's dense_rewards added
  dense-pretrained  PPO (dense + pre): both of the above"""


def _add_stage_parser(sub) -> None:
    p = sub.add_parser("stage", help="train one stage", formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Train one curriculum stage with PPO (+ jump-start guide from stage 1 on).\n\n"
                                   "example: jumper-train stage 0 --out runs/stage0\n"
                                   "         jumper-train stage 1 --guide runs/stage0/policy.onnx --out runs/stage1",
                       epilog=BASELINE_HELP)
    p.add_argument("stage", type=int, choices=(0, 1, 2, 3))
    p.add_argument("--config", type=pathlib.Path, help="stage YAML (default config/train/stage<N>.yaml)")
    p.add_argument("--guide", help="previous stage's policy (.onnx export or .pt checkpoint)")
    p.add_argument("--resume", help="checkpoint.pt to continue from (networks, optimiser, env, curriculum, RNG)")
    p.add_argument("--envs", type=int, help="number of parallel envs (overrides env.n_envs)")
    p.add_argument("--iterations", type=int, help="total PPO iterations (overrides iterations)")
    p.add_argument("--seed", type=int, help="random seed (overrides seed)")
    p.add_argument("--baseline", choices=("jumper", "scratch", "pretrained", "dense", "dense-pretrained"))
    p.add_argument("--jump-interval", type=int, metavar="M",
                   help="iterations between guide-patch drops (default: the paper's m = 300 scaled by 4096/N)")
    p.add_argument("--final-patch-decay", type=int, metavar="K",
                   help="shrink the last guide patch one env step at a time over K iterations instead of dropping "
                        "it at once (overrides jumpstart.final_patch_decay_iterations)")
    p.add_argument("--no-progress", action="store_true", help="no tqdm bar (logs still go to TensorBoard)")
    p.add_argument("--no-video", action="store_true", help="skip the GIF of the finished policy")
    p.add_argument("--out", required=True, type=pathlib.Path, help="run directory")


def _load_cfg(args, stage: int):
    from .config import load_train_config, with_overrides

    path = args.config or DEFAULT_CONFIG_DIR / f"stage{stage}.yaml"
    cfg = load_train_config(path)
    if cfg.stage != stage:
        raise SystemExit(f"error: {path} is a stage-{cfg.stage} config, not stage {stage}")
    return with_overrides(cfg, n_envs=args.envs, iterations=args.iterations, seed=args.seed, baseline=args.baseline,
                          jump_interval=getattr(args, "jump_interval", None),
                          final_patch_decay=getattr(args, "final_patch_decay", None))


def cmd_stage(args) -> int:
    from .checkpoint import load_checkpoint
    from .config import train_config_from_dict, with_overrides
    from .export import export_run
    from .runner import Runner

    if args.resume and not args.config:
        ckpt = load_checkpoint(args.resume)
        cfg = with_overrides(train_config_from_dict(ckpt["config"]), iterations=args.iterations,
                             jump_interval=args.jump_interval, final_patch_decay=args.final_patch_decay)
        if args.envs or args.seed is not None:
            raise SystemExit("error: --envs/--seed cannot change on --resume (the saved env state fixes them)")
    else:
        cfg = _load_cfg(args, args.stage)
    runner = Runner(cfg, args.out, guide=args.guide, resume=args.resume, progress=not args.no_progress)
    ckpt = runner.learn()
    if runner.iteration >= cfg.iterations:
        onnx_path = export_run(ckpt, args.out / "policy.onnx")
        print(f"exported {onnx_path} (verified against torch)")
        if not args.no_video:
            _video(onnx_path, args.out / "policy.gif")
    print(f"checkpoint {ckpt} at iteration {runner.iteration}")
    return 0


def _video(policy: pathlib.Path, path: pathlib.Path, **where) -> None:
    """A short video of the trained policy when offscreen rendering works; a note otherwise."""
    from jumper_sim.render import RenderError

    from .eval import record_video

    try:
        written = record_video(policy, path, **where)
        print(f"video {written}")
    except RenderError as exc:
        print(f"no video: {exc}")
    except Exception as exc:  # a video is a nicety: never fail a finished training or eval over it
        print(f"no video: rendering failed: {type(exc).__name__}: {exc}")


def cmd_pipeline(args) -> int:
    from .export import export_run
    from .runner import Runner

    guide = args.guide
    for stage in range(args.start, 4):
        stage_args = argparse.Namespace(config=None, envs=args.envs, iterations=args.iterations, seed=args.seed,
                                        baseline=None, jump_interval=args.jump_interval)
        cfg = _load_cfg(stage_args, stage)
        out = args.out / f"stage{stage}"
        runner = Runner(cfg, out, guide=guide if stage > 0 else None, progress=not args.no_progress)
        ckpt = runner.learn()
        if runner.iteration < cfg.iterations:
            print(f"stage {stage} interrupted at iteration {runner.iteration}; resume with "
                  f"jumper-train stage {stage} --resume {ckpt} --out {out}")
            return 1
        guide = str(export_run(ckpt, out / "policy.onnx"))
        _video(pathlib.Path(guide), out / "policy.gif")
        print(f"stage {stage} done: {guide}")
    return 0


def cmd_export(args) -> int:
    from .export import export_run

    path = export_run(args.checkpoint, args.out, ema=args.ema)
    print(f"exported {path}{' (the actor EMA)' if args.ema else ''} (verified against torch)")
    return 0


def cmd_eval(args) -> int:
    from .eval import evaluate, levels_markdown, parse_levels, write_report

    levels = parse_levels(args.level)
    results = []
    for level in levels:
        result = evaluate(args.policy, terrain=args.terrain, level=level, episodes=args.episodes,
                          config=args.config, seed=args.seed, n_envs=args.envs, goal_offset_m=args.goal_offset_m,
                          latency_ms=args.latency_ms)
        json_path, md_path = write_report(result, args.out)
        results.append(result)
        print(md_path.read_text())
        print(f"wrote {json_path} and {md_path}")
    if args.video:
        # the robot of the last evaluated level, on its terrain and held-out seed
        _video(pathlib.Path(args.policy), md_path.with_suffix(".gif"), terrain=args.terrain, level=levels[-1],
               seed=args.seed, seconds=args.video_s)
    if len(results) > 1:
        print(levels_markdown(results, args.reach_pct))  # its first line names the level reached
    return 0


def cmd_snapshots(args) -> int:
    import shlex

    from .snapshots import evaluate_snapshots, parse_row, write_summary

    rows = [parse_row(r) for r in args.rows]
    out = args.out or args.run / "snapshot_eval"
    weights = ("learner",) if args.learner_only else ("ema",) if args.ema_only else ("learner", "ema")
    records = evaluate_snapshots(args.run, rows, out, episodes=args.episodes, seed=args.seed,
                                 latency_ms=args.latency_ms, config=args.config, first_iteration=args.from_iteration,
                                 weights=weights, on_result=lambda line: print(line, flush=True))
    command = "jumper-train " + " ".join(shlex.quote(a) for a in args.argv)
    md, _, png = write_summary(records, rows, out, command, args.seed, args.episodes)
    print(md.read_text())
    print(f"wrote {md}, {md.with_suffix('.json')} and {png}")
    return 0


def cmd_probe_guide(args) -> int:
    from .eval import endings_words, parse_levels, probe_guide, tile_words

    for level in parse_levels(args.level):
        r = probe_guide(args.guide, args.stage, args.terrain, level, args.episodes, args.seed, args.config)
        q = r["x_max_m_quantiles"]
        print(f"{r['guide']} alone in the stage-{r['stage']} env, {r['terrain']} level {r['level']}, "
              f"{r['episodes']} episodes (seed {r['seed']}): success {r['success_pct']:.0f} %")
        print("  ended by: " + endings_words(r["ended_by"]))
        print("  furthest +x from the spawn (m), quantiles 10/25/50/75/90 %: "
              + " / ".join(f"{q[k]:.2f}" for k in sorted(q)))
        if r["tile_features"]:
            print("  tile: " + tile_words(r["tile_features"]))
    return 0


def _cmd_vel(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"--cmd-vel {text!r}: expected three numbers vx,vy,wz (m/s, m/s, rad/s)")
    return values


def _latency_range(text: str) -> tuple[float, float]:
    """eval --latency-ms: 'LOW,HIGH' or one number (ms)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) == 1:
        values = values * 2
    if len(values) != 2 or not all(math.isfinite(v) for v in values) or not 0.0 <= values[0] <= values[1]:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LOW,HIGH in ms with 0 <= LOW <= HIGH, or one number")
    return values


def cmd_sim2sim(args) -> int:
    from .sim2sim import Sim2SimConfig, run_cli

    config = Sim2SimConfig(episode_s=args.episode_s, jitter=args.jitter, physics_dt_s=args.physics_dt_s,
                           terrain=args.terrain, level=args.level, cmd_vel=_cmd_vel(args.cmd_vel),
                           grid_ticks=args.grid_ticks, sim2real=args.sim2real, goal_hold_s=args.goal_hold_s,
                           tick_delay_s=args.tick_delay_ms * 1e-3)
    return run_cli(args.policy, args.latency_ms, args.episodes, args.seed, config, args.json,
                   progress=not args.no_progress)


def cmd_card(args) -> int:
    from .card import make_card

    notes = args.notes.read_text() if args.notes else ""
    if args.baseline and args.in_training:
        raise SystemExit("error: --baseline is a finished comparison run, --in-training one still training: pick one")
    if args.baseline and pathlib.Path(args.out).resolve().parent.name == "policies":
        raise SystemExit(f"error: --baseline writes policy.onnx; {args.out} is where the controller looks for "
                         "shipped policies (use models/baselines/...)")
    path = make_card(args.run, args.out, args.eval or [], args.train_command, notes, in_training=args.in_training,
                     status="baseline (finished; a comparison run, not shipped)" if args.baseline else None,
                     ema=args.ema)
    policy = "policy_in_training.onnx" if args.in_training else "policy.onnx"
    print(f"wrote {path} (+ card.json, {policy}, checkpoint.pt, training_curves.png in {args.out})")
    return 0


def main(argv: list[str] | None = None) -> int:
    import os

    # MuJoCo picks its GL backend at import: headless machines need EGL for the optional videos
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(prog="jumper-train", formatter_class=argparse.RawDescriptionHelpFormatter,
                                     description=__doc__ + "\n\nstages: 0 handstand prior, 1 monopedal flat "
                                     "(T1/T2), 2 + heightmaps (T3/T4), 3 goal reaching (T5/T6)")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_stage_parser(sub)

    p = sub.add_parser("pipeline", help="stage 0 -> 3, each result the next stage's frozen guide")
    p.add_argument("--start", type=int, default=0, choices=(0, 1, 2, 3), help="first stage (needs --guide if > 0)")
    p.add_argument("--guide", help="guide for the first stage when --start > 0")
    p.add_argument("--envs", type=int)
    p.add_argument("--iterations", type=int, help="iterations per stage")
    p.add_argument("--jump-interval", type=int, metavar="M", help="iterations between guide-patch drops")
    p.add_argument("--seed", type=int)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--out", required=True, type=pathlib.Path)

    p = sub.add_parser("export", help="checkpoint.pt -> policy.onnx (normaliser inside, contract in metadata)")
    p.add_argument("checkpoint")
    p.add_argument("--out", required=True, type=pathlib.Path)
    p.add_argument("--ema", action="store_true",
                   help="export the run's moving average of the actor's weights (actor_ema_decay > 0)")

    p = sub.add_parser("eval", help="paper Table II metrics on held-out seeds -> JSON + markdown")
    p.add_argument("policy", help="policy.onnx")
    p.add_argument("--terrain", default="flat", help="flat or a jumper_sim terrain kind (T3_rough, T5_gap, ...)")
    p.add_argument("--level", default="0", help="terrain difficulty 0-9 (both axes for 2-D stones); a list "
                   "(0,3,6,9) or range (0-9) evaluates each and reports the level reached")
    p.add_argument("--reach-pct", type=float, default=50.0,
                   help="a level counts as reached at this success %% (with every evaluated level below it)")
    p.add_argument("--episodes", type=int, default=20, help="episodes, one per parallel env (max 512)")
    p.add_argument("--config", type=pathlib.Path, help="stage YAML (default: the policy's stage)")
    p.add_argument("--envs", type=int, default=None, help="parallel envs (default: --episodes)")
    p.add_argument("--seed", type=int, default=10_000, help="held-out seed (training uses small seeds)")
    p.add_argument("--goal-offset-m", type=float, default=None,
                   help="goal policies: the goal this far past the centre of the course's goal strip (default: at "
                        "it); the next level's tile is built too, so levels up to 8")
    p.add_argument("--latency-ms", type=_latency_range, default=None, metavar="LOW,HIGH",
                   help="command latency drawn per episode in whole physics steps from LOW-HIGH ms (one number: "
                        "fixed); default: the config's env.action_latency_s")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("eval_out"), help="report directory")
    p.add_argument("--video", action="store_true",
                   help="also write a GIF of one episode on the evaluated terrain at the last level")
    p.add_argument("--video-s", type=float, default=5.0, help="length of that GIF in sim seconds (default 5)")

    p = sub.add_parser("snapshots", help="eval every snapshot of a run at a few rows: table + plot, to pick one",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog="example: jumper-train snapshots runs/stage3 --rows T5_gap:5 T5_gap:9 T6_stones:0 "
                              "T5_gap:5:2 --latency-ms 0,8\n(T5_gap:5:2: level 5 with the goal 2 m past the strip). "
                              "Results are kept per snapshot and row:\nrun it again as training goes on and only "
                              "the new snapshots are evaluated.")
    p.add_argument("run", type=pathlib.Path, help="run directory (holds snapshots/policy_itNNNNN[_ema].onnx)")
    p.add_argument("--rows", nargs="+", required=True, metavar="TERRAIN:LEVEL[:GOAL_OFFSET_M]")
    p.add_argument("--episodes", type=int, default=100, help="episodes per row (default 100)")
    p.add_argument("--seed", type=int, default=10_000, help="held-out seed (default 10000)")
    p.add_argument("--latency-ms", type=_latency_range, default=None, metavar="LOW,HIGH",
                   help="command latency as eval's --latency-ms (default: the config's)")
    p.add_argument("--config", help="stage YAML (default config/train/stage<N>.yaml, as eval)")
    p.add_argument("--from", dest="from_iteration", type=int, default=0, metavar="ITERATION",
                   help="only snapshots from this iteration on")
    only = p.add_mutually_exclusive_group()
    only.add_argument("--learner-only", action="store_true", help="skip the moving-average snapshots (_ema)")
    only.add_argument("--ema-only", action="store_true", help="only the moving-average snapshots (_ema)")
    p.add_argument("--out", type=pathlib.Path, help="results folder (default <run>/snapshot_eval)")

    p = sub.add_parser("probe-guide", help="an earlier stage's policy alone in a later stage's env: can it guide?")
    p.add_argument("guide", help="policy .onnx (or checkpoint .pt) of an earlier stage")
    p.add_argument("--stage", type=int, choices=(1, 2, 3), required=True, help="the stage whose env it runs in")
    p.add_argument("--terrain", default="flat", help="flat, T1_balancing ... T6_stones")
    p.add_argument("--level", default="0", help="curriculum level 0-9, or several: '1,3' or '1-4' (one probe each)")
    p.add_argument("--episodes", type=int, default=48)
    p.add_argument("--seed", type=int, default=10_000)
    p.add_argument("--config", help="stage YAML (default config/train/stage<N>.yaml)")

    p = sub.add_parser("sim2sim", help="closed loop without ROS: the controller core drives sim_node's physics "
                       "under command latency -> survival table",
                       description="ControllerCore (STAND -> POLICY by autostart, supervisor) drives RobotSim\n"
                       "(config/sim.yaml physics and sensor rates); each command arrives U[L(1-jitter), L(1+jitter)]\n"
                       "late. Definitions: jumper_train/sim2sim.py.\n\n"
                       "example: jumper-train sim2sim models/policies/stage0/policy.onnx --episodes 30 "
                       "--latency-ms 0,3,6,10\n"
                       "         jumper-train sim2sim runs/stage2/snapshots/*.onnx --grid-ticks   # compare, to pick one",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("policy", nargs="+", help="policy.onnx (several: run each, then a comparison table)")
    p.add_argument("--episodes", type=int, default=30, help="episodes per latency (episode i: seed --seed + i)")
    p.add_argument("--latency-ms", default="0,3,6,10", help="comma-separated sensor->command latencies (ms)")
    p.add_argument("--jitter", type=float, default=0.5, help="per-command latency spread, a fraction of it")
    p.add_argument("--grid-ticks", action="store_true",
                   help="controller ticks on physics steps (as lockstep sim_node) instead of a random phase")
    p.add_argument("--tick-delay-ms", type=float, default=0.0,
                   help="each tick late by U[0, this) ms, as the ROS loop's on a busy machine (make demo: ~8)")
    p.add_argument("--physics-dt-s", type=float, default=None, help="physics step (default: config/sim.yaml's)")
    p.add_argument("--sim2real", action="store_true",
                   help="sensor noise, extra action latency and per-episode domain randomisation "
                        "(config/sim.yaml sim.sim2real)")
    p.add_argument("--terrain", default=None, help="plane or a jumper_sim terrain kind (default: config/sim.yaml's)")
    p.add_argument("--level", type=int, default=None, help="terrain level (default: config/sim.yaml's)")
    p.add_argument("--episode-s", type=float, default=12.0, help="sim seconds per episode, STAND included")
    p.add_argument("--goal-hold-s", type=float, default=None,
                   help="goal policies: the goal counts once held this long (default: the contract's "
                        "goal_hold_s, the rule it trained under; 0 there: config/sim.yaml's)")
    p.add_argument("--seed", type=int, default=0, help="first episode seed")
    p.add_argument("--cmd-vel", default="0,0,0", help="velocity policies: vx,vy,wz sent as /cmd_vel (default 0,0,0)")
    p.add_argument("--json", help="also write rows and per-episode outcomes to this JSON file")
    p.add_argument("--no-progress", action="store_true", help="no tqdm bar")

    p = sub.add_parser("card", help="ship a run: policy.onnx + checkpoint + curves + model card (md + json)")
    p.add_argument("run", type=pathlib.Path, help="run directory (holds checkpoint.pt)")
    p.add_argument("--eval", nargs="*", type=pathlib.Path, help="jumper-train eval JSON reports to include")
    p.add_argument("--command", dest="train_command", required=True,
                   help="the command line that trained the run, as typed")
    p.add_argument("--notes", type=pathlib.Path, help="markdown file: what was tried, what was seen")
    p.add_argument("--ema", action="store_true",
                   help="ship the run's moving average of the actor's weights (actor_ema_decay > 0)")
    p.add_argument("--out", required=True, type=pathlib.Path, help="e.g. models/policies/stage0")
    p.add_argument("--in-training", action="store_true",
                   help="not shipped yet: save checkpoint + card, ONNX as policy_in_training.onnx (no default)")
    p.add_argument("--baseline", action="store_true",
                   help="a finished comparison run (e.g. --baseline scratch): ONNX as policy.onnx, status baseline; "
                        "not under models/policies/")

    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # as typed, for the reports that name their command
    handlers = {"stage": cmd_stage, "pipeline": cmd_pipeline, "export": cmd_export, "eval": cmd_eval, "card": cmd_card,
                "probe-guide": cmd_probe_guide, "snapshots": cmd_snapshots, "sim2sim": cmd_sim2sim}
    try:
        return handlers[args.command](args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"jumper-train {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
