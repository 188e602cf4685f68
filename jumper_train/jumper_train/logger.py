"""Training log: TensorBoard scalars, a JSON-lines history (kept in checkpoints) and the final PNG of curves."""
from __future__ import annotations

import json
import pathlib

import numpy as np


class TrainLogger:
    def __init__(self, out_dir: pathlib.Path, history: list[dict] | None = None):
        self.out_dir = out_dir
        self.history: list[dict] = list(history or [])
        self._writer = None
        try:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(out_dir / "tb"))
        except ImportError:  # tensorboard is in the lock file; without it we still keep the JSON history
            self._writer = None
        # rewritten from the (checkpointed) history, so a resumed run does not repeat the iterations it lost
        self._jsonl = open(out_dir / "metrics.jsonl", "w")
        for row in self.history:
            self._jsonl.write(json.dumps(row) + "\n")
        self._jsonl.flush()

    def log(self, iteration: int, scalars: dict[str, float]) -> None:
        row = {"iteration": iteration, **{k: float(v) for k, v in scalars.items()}}
        self.history.append(row)
        self._jsonl.write(json.dumps(row) + "\n")
        self._jsonl.flush()
        if self._writer is not None:
            for k, v in scalars.items():
                if np.isfinite(v):
                    self._writer.add_scalar(k, v, iteration)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.flush()
            self._writer.close()
        self._jsonl.close()

    def plot(self, path: pathlib.Path) -> pathlib.Path | None:
        return plot_history(self.history, path)


def plot_history(history: list[dict], path: pathlib.Path) -> pathlib.Path | None:
    """Training curves: mean episode return, length, level, success, per-term episode sums, losses."""
    if not history:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it = np.array([r["iteration"] for r in history])

    def series(key, fallback=None):
        return np.array([r.get(key, r.get(fallback, np.nan)) for r in history], dtype=float)

    panels = [("episode/return", "mean episode return"), ("episode/length_s", "episode length (s)"),
              ("curriculum/level", "mean level"), ("episode/success", "success rate"),
              ("jumpstart/guide_window_patches", "guide window (patches)"), ("perf/env_steps_per_s", "env-steps/s")]
    term_keys = sorted({k for r in history for k in r if k.startswith("episode_terms/")})
    fig, axes = plt.subplots(2, 4, figsize=(18, 8))
    for ax, (key, title) in zip(axes.flat, panels):
        # runs from before the decaying last patch logged whole patches only
        ax.plot(it, series(key, "jumpstart/guide_patches" if key.startswith("jumpstart/") else None))
        ax.set_title(title)
        ax.set_xlabel("iteration")
    ax = axes.flat[6]
    for k in term_keys:
        ax.plot(it, series(k), label=k.split("/", 1)[1])
    ax.set_title("per-term episode sums")
    if term_keys:
        ax.legend(fontsize=6)
    ax = axes.flat[7]
    for k in ("loss/value", "loss/surrogate", "loss/entropy"):
        ax.plot(it, series(k), label=k)
    ax.set_title("losses")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
