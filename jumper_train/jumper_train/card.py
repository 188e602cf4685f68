"""`jumper-train card`: ship a run as a model: policy.onnx, the resumable checkpoint, curves and a model card.

    jumper-train card runs/stage0 --eval runs/stage0/eval/eval_stage0_flat_L0.json \
        --command "jumper-train stage 0 --out runs/stage0" --notes notes.md --out models/policies/stage0

Everything in the card is read from the run (checkpoint, config, metrics history) and the `jumper-train eval`
reports given; nothing is typed in by hand except the command line and the free-text notes.
"""
from __future__ import annotations

import datetime
import hashlib
import json
import os
import pathlib
import platform
import shutil
from typing import Any

from .eval import markdown as eval_markdown


def machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "system": f"{platform.system()} {platform.release()}",
            "python": platform.python_version(), "gpu": None}


def config_hash(config: dict) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


def _atomic_copy(src: pathlib.Path, dst: pathlib.Path) -> None:
    tmp = dst.with_name(dst.name + ".tmp")
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


SHIPPED_POLICY = "policy.onnx"
IN_TRAINING_POLICY = "policy_in_training.onnx"  # not stage*/policy.onnx: the controller and demo never pick it
LEARNER_WEIGHTS = "the learner's (the weights PPO trained)"


def make_card(run_dir: str | pathlib.Path, out_dir: str | pathlib.Path, eval_reports: list[str | pathlib.Path],
              command: str, notes: str = "", in_training: bool = False, status: str | None = None,
              ema: bool = False) -> pathlib.Path:
    """in_training: a run that has not met its stage's bar yet is saved to resume (checkpoint, curves, card) and
    its ONNX written as policy_in_training.onnx, so the controller's default ("stage 3, else the highest
    stageN/policy.onnx") and `make demo` keep running the last shipped stage. status: the card's status line
    (default "shipped" / "in training (not shipped)"), e.g. for a finished baseline. ema: the ONNX holds the run's
    moving average of the actor's weights (actor_ema_decay > 0), not the learner's; the card says which."""
    import torch

    from .export import export_run
    from .logger import plot_history

    run_dir, out = pathlib.Path(run_dir), pathlib.Path(out_dir)
    ckpt_path = run_dir / "checkpoint.pt"
    if not ckpt_path.is_file():
        raise FileNotFoundError(f"{ckpt_path} does not exist: train the run first (jumper-train stage ...)")
    out.mkdir(parents=True, exist_ok=True)
    ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=False)
    config = ckpt["config"]
    history = ckpt.get("history") or []
    evals = []
    for path in eval_reports:
        report = json.loads(pathlib.Path(path).read_text())
        report.pop("per_episode", None)
        evals.append(report)

    policy_name = IN_TRAINING_POLICY if in_training else SHIPPED_POLICY
    stale = out / (SHIPPED_POLICY if in_training else IN_TRAINING_POLICY)
    if in_training and stale.exists():
        raise ValueError(f"{out} holds a shipped {SHIPPED_POLICY}: write an in-training card elsewhere")
    _atomic_copy(ckpt_path, out / "checkpoint.pt")
    export_run(out / "checkpoint.pt", out / policy_name, ema=ema)  # verified against torch as it is written
    if not in_training:
        stale.unlink(missing_ok=True)
    curves = plot_history(history, out / "training_curves.png")
    train_s = sum(r.get("perf/collect_s", 0.0) + r.get("perf/update_s", 0.0) for r in history)
    stage = int(config["stage"])
    card = {
        "id": f"stage{stage}-{config_hash(config)[:8]}-it{ckpt['iteration']}",
        "stage": stage,
        "status": status or ("in training (not shipped)" if in_training else "shipped"),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": command,
        "resume": f"jumper-train stage {stage} --resume {out / 'checkpoint.pt'} --out {run_dir}"
                  + (f" --guide {ckpt['guide']}" if ckpt.get("guide") else ""),
        "guide": ckpt.get("guide"),
        "seed": config.get("seed"),
        "iterations": int(ckpt["iteration"]),
        "iterations_planned": config.get("iterations"),
        "env_steps": int(ckpt["env_steps"]),
        "n_envs": config["env"]["n_envs"],
        "training_time_s": round(train_s, 1),
        "machine": machine(),
        "config_sha256": config_hash(config),
        "config": config,
        "evaluation": evals,
        "policy_weights": (f"moving average of the actor's weights (decay {config.get('actor_ema_decay')})"
                           if ema else LEARNER_WEIGHTS),
        "files": {"policy": policy_name, "checkpoint": "checkpoint.pt",
                  "curves": curves.name if curves else None},
        "notes": notes,
    }
    (out / "card.json").write_text(json.dumps(card, indent=1))
    (out / "card.md").write_text(card_markdown(card))
    return out / "card.md"


def card_markdown(card: dict[str, Any]) -> str:
    m = card["machine"]
    hours = card["training_time_s"] / 3600.0
    lines = [
        f"# Model card: stage {card['stage']} policy `{card['id']}`"
        + ("" if card.get("status", "shipped") == "shipped"
           else " (BASELINE, not shipped)" if card["status"].startswith("baseline") else " (IN TRAINING, not shipped)"),
        "",
        "| | |",
        "|---|---|",
        f"| status | {card.get('status', 'shipped')}: `{card['files']['policy']}` |",
        f"| trained with | `{card['command']}` |",
        f"| policy weights | {card.get('policy_weights', LEARNER_WEIGHTS)} |",
        f"| guide | {card['guide'] or 'none (plain PPO)'} |",
        f"| seed | {card['seed']} |",
        f"| iterations | {card['iterations']} of {card['iterations_planned']} planned |",
        f"| env steps | {card['env_steps']:,} ({card['n_envs']} envs) |",
        f"| training time | {hours:.2f} h (sum of iteration times) |",
        f"| machine | {m['cpu']}, {m['cores']} cores, {m['system']}, no GPU |",
        f"| config sha256 | `{card['config_sha256'][:16]}` (full config in card.json) |",
        f"| resume | `{card['resume']}` |",
        f"| created | {card['created']} |",
        "",
        "## Evaluation (`jumper-train eval`, held-out seeds)",
        "",
    ]
    if not card["evaluation"]:
        lines.append("No evaluation report was given.")
    for report in card["evaluation"]:
        lines += [eval_markdown(report), ""]
    if card["files"]["curves"]:
        lines += ["## Training curves", "", f"![training curves]({card['files']['curves']})", ""]
    if card["notes"]:
        lines += ["## Notes: what we tried and what we saw", "", card["notes"].strip(), ""]
    return "\n".join(lines) + "\n"
