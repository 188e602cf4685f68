"""`jumper-train snapshots`: evaluate a run's snapshots (snapshots/policy_itNNNNN[_ema].onnx) at a few rows each,
and put the rows side by side (markdown table, JSON, plot), to pick the snapshot to ship.

Snapshots of one run swing: stage 3's held T5 level 9 in 39-93 % at iterations 125 apart while the training
metrics held steady. So a pick needs the eval of many snapshots, and the table records which command made it.
Each (snapshot, row) result is kept in <out>/<snapshot>/<row>.json, so running the command again (while training
goes on) evaluates only the new snapshots.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import pathlib
import re
from typing import Any, Callable

SNAPSHOT_RE = re.compile(r"^policy_it(\d+)(_ema)?\.onnx$")


@dataclasses.dataclass(frozen=True)
class Row:
    """One eval row: a terrain and level, and optionally the goal moved that far past the course's strip."""

    terrain: str
    level: int
    goal_offset_m: float | None = None

    @property
    def label(self) -> str:
        extra = "" if self.goal_offset_m is None else f" goal +{self.goal_offset_m:g} m"
        return f"{self.terrain} L{self.level}{extra}"

    @property
    def slug(self) -> str:
        extra = "" if self.goal_offset_m is None else f"_goal+{self.goal_offset_m:g}m"
        return f"{self.terrain}_L{self.level}{extra}"


def parse_row(text: str) -> Row:
    """'T5_gap:5' -> T5_gap level 5; 'T5_gap:5:2' -> the same with the goal 2 m past the strip."""
    parts = text.split(":")
    try:
        if len(parts) not in (2, 3) or not parts[0]:
            raise ValueError
        level = int(parts[1])
        offset = float(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise ValueError(f"row {text!r}: expected TERRAIN:LEVEL or TERRAIN:LEVEL:GOAL_OFFSET_M "
                         "(e.g. T5_gap:9, T5_gap:5:2)") from None
    if not 0 <= level <= 9:
        raise ValueError(f"row {text!r}: level must be in 0..9")
    if offset is not None and not (math.isfinite(offset) and offset >= 0.0):
        raise ValueError(f"row {text!r}: the goal offset must be >= 0 m")
    return Row(parts[0], level, offset)


def find_snapshots(run_dir: str | pathlib.Path, first_iteration: int = 0,
                   weights: tuple[str, ...] = ("learner", "ema")) -> list[tuple[int, str, pathlib.Path]]:
    """(iteration, 'learner' | 'ema', path) of <run>/snapshots/policy_itNNNNN[_ema].onnx, oldest first."""
    folder = pathlib.Path(run_dir) / "snapshots"
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} does not exist: the run kept no snapshots (snapshot_every_iterations 0?)")
    found = []
    for path in folder.iterdir():
        m = SNAPSHOT_RE.match(path.name)
        if m and int(m.group(1)) >= first_iteration:
            kind = "ema" if m.group(2) else "learner"
            if kind in weights:
                found.append((int(m.group(1)), kind, path))
    return sorted(found, key=lambda t: (t[0], t[1] != "learner"))


def evaluate_snapshots(run_dir: str | pathlib.Path, rows: list[Row], out_dir: str | pathlib.Path,
                       episodes: int = 100, seed: int = 10_000, latency_ms: tuple[float, float] | None = None,
                       config: str | None = None, first_iteration: int = 0,
                       weights: tuple[str, ...] = ("learner", "ema"),
                       evaluate: Callable[..., dict[str, Any]] | None = None,
                       on_result: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Every snapshot at every row; a kept result is reused when it was asked for with the same seed, episodes,
    latency and config, and the env eval builds from that config for the row is still the same (a terrain ramp
    edited in the stage YAML is another eval under the same file name: env_fingerprint). Returns one record per
    snapshot: iteration, weights, policy, success per row label.
    evaluate: jumper_train.eval.evaluate unless given (tests pass a stand-in to count the calls)."""
    if evaluate is None:
        from .eval import evaluate as run_eval
    else:
        run_eval = evaluate
    out = pathlib.Path(out_dir)
    snaps = find_snapshots(run_dir, first_iteration, weights)
    if not snaps:
        raise FileNotFoundError(f"no snapshots in {pathlib.Path(run_dir) / 'snapshots'} from iteration "
                                f"{first_iteration}")
    asked = {"seed": seed, "episodes": episodes, "latency_ms": None if latency_ms is None else list(latency_ms),
             "config": config}
    env_sha = {row: env_fingerprint(run_dir, config, row, seed, episodes, latency_ms) for row in rows}
    records = []
    for iteration, kind, path in snaps:
        record: dict[str, Any] = {"iteration": iteration, "weights": kind, "policy": str(path), "success_pct": {}}
        for row in rows:
            kept = out / path.stem / f"{row.slug}.json"
            result = json.loads(kept.read_text()) if kept.is_file() else None
            if result is None or result.get("asked") != {**asked, "env_sha": env_sha[row]}:
                result = run_eval(path, terrain=row.terrain, level=row.level, episodes=episodes, config=config,
                                  seed=seed, goal_offset_m=row.goal_offset_m, latency_ms=latency_ms)
                result.pop("per_episode", None)
                result["asked"] = {**asked, "env_sha": env_sha[row]}
                kept.parent.mkdir(parents=True, exist_ok=True)
                tmp = kept.with_name(f".{kept.name}.tmp")
                tmp.write_text(json.dumps(result, indent=1, default=_plain))
                tmp.replace(kept)
                if on_result is not None:
                    on_result(f"{path.name} {row.label}: {result['success_pct']['mean']:.0f} %")
            record["success_pct"][row.label] = float(result["success_pct"]["mean"])
            record.setdefault("action_latency_ms", result.get("action_latency_ms"))
        records.append(record)
    return records


# EnvConfig fields added after the first fingerprints were kept (session 18): they count only off their default
FIELDS_SINCE_FINGERPRINTS = ("action_latency_per_step",)


def env_fingerprint(run_dir: str | pathlib.Path, config: str | None, row: Row, seed: int, episodes: int,
                    latency_ms: tuple[float, float] | None) -> str | None:
    """sha256 (16 hex digits) of the env that eval builds for this row (eval.task_env_config) from `config`, or
    from the stage's default config/train/stage<N>.yaml as eval picks it (N from the run's config.json). None when
    neither is known (a run folder without config.json and no --config). Training-only settings that eval
    replaces (kind weights, the curriculum) do not count; a terrain ramp does."""
    from .config import EnvConfig, load_train_config
    from .eval import CONFIG_DIR, task_env_config

    if config is None:
        run_config = pathlib.Path(run_dir) / "config.json"
        if not run_config.is_file():
            return None
        config = CONFIG_DIR / f"stage{json.loads(run_config.read_text())['stage']}.yaml"
    env = task_env_config(load_train_config(config).env, row.terrain, row.level, seed, episodes,
                          goal_offset_m=row.goal_offset_m, latency_ms=latency_ms)
    fields = dataclasses.asdict(env)
    for name in FIELDS_SINCE_FINGERPRINTS:  # at their default they change no env: kept results stay valid
        if fields[name] == getattr(EnvConfig, name):
            del fields[name]
    text = json.dumps(fields, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(x: Any) -> Any:
    """numpy scalars and arrays as JSON numbers and lists."""
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"{type(x).__name__} is not JSON serialisable")


def table_markdown(records: list[dict[str, Any]], rows: list[Row], command: str, seed: int, episodes: int) -> str:
    """Rows: snapshots; columns: the eval rows (goal reached and held, %); the best value of each column in bold."""
    labels = [row.label for row in rows]
    best = {lab: max(r["success_pct"][lab] for r in records) for lab in labels}
    lines = [f"Snapshots: success (%) over {episodes} episodes per cell, seed {seed}. Made by `{command}`.", "",
             "| iteration | weights | " + " | ".join(labels) + " | mean |",
             "|---:|---|" + "---:|" * (len(labels) + 1)]
    for r in records:
        cells = [f"**{r['success_pct'][lab]:.0f}**" if r["success_pct"][lab] == best[lab]
                 else f"{r['success_pct'][lab]:.0f}" for lab in labels]
        mean = sum(r["success_pct"][lab] for lab in labels) / len(labels)
        lines.append(f"| {r['iteration']} | {r['weights']} | " + " | ".join(cells) + f" | {mean:.1f} |")
    return "\n".join(lines) + "\n"


def plot_snapshots(records: list[dict[str, Any]], rows: list[Row], path: str | pathlib.Path) -> pathlib.Path:
    """One panel per row: success against iteration, the learner's weights solid, their moving average dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(rows), figsize=(3.2 * len(rows), 3.0), squeeze=False, sharey=True)
    for ax, row in zip(axes[0], rows):
        for kind, style in (("learner", "-o"), ("ema", "--s")):
            pts = [(r["iteration"], r["success_pct"][row.label]) for r in records if r["weights"] == kind]
            if pts:
                ax.plot(*zip(*pts), style, ms=3, label="learner" if kind == "learner" else "moving average")
        ax.set_title(row.label, fontsize=9)
        ax.set_xlabel("iteration")
        ax.set_ylim(0, 102)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success (%)")
    axes[0][0].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    path = pathlib.Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_summary(records: list[dict[str, Any]], rows: list[Row], out_dir: str | pathlib.Path, command: str,
                  seed: int, episodes: int) -> tuple[pathlib.Path, pathlib.Path, pathlib.Path]:
    """<out>/snapshots.md, .json and .png."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "snapshots.md"
    md.write_text(table_markdown(records, rows, command, seed, episodes))
    js = out / "snapshots.json"
    js.write_text(json.dumps({"command": command, "seed": seed, "episodes": episodes,
                              "rows": [dataclasses.asdict(r) for r in rows], "snapshots": records}, indent=1))
    return md, js, plot_snapshots(records, rows, out / "snapshots.png")
