"""Terrain collision as one hfield vs boxes (config/terrain.yaml `collision`): prints a table, appends to RESULTS.md.

Rows:
  mj_step        one Go2, one MjData, the leg-swinging gait of bench_heightmap.py over the feature zone of each kind
                 at level 9, collision hfield vs boxes: physics steps/s, mean contacts, terrain geoms.
  BatchedSim     N = 64 envs, 2 threads, decimation 5, the same gait; an env that falls 0.5 m (into a pit) starts
                 again at once, all every 5 s of sim time. env-steps/s on the T4_stairs and T6_stones level-9 tiles
                 and on the stage-2 and stage-3 playgrounds (config/train/stage2.yaml: T3/T4 kinds at 0.05 m;
                 stage3.yaml: T5_gap + 2-D stepping stones, 4 m tiles), envs on the tiles' spawn points or over the
                 features (random tile, 0-4 m past the spawn point), hfield vs boxes.
  build          geoms and plan + compile time of the box model of the full stage-3 playground and of all 7 kinds.
Each rate is the best of three short runs (the CPU is shared with other work).
Usage: python bench/bench_terrain_geoms.py [--quick] [--no-write]    (about 2 min; --quick about 40 s)
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bench_heightmap import RESULTS, bench_step, best_of, machine, spawn_height  # noqa: E402

from jumper_sim import robot, terrain  # noqa: E402
from jumper_sim.batch import BatchedSim  # noqa: E402
from jumper_sim.config import PhysicsConfig  # noqa: E402
from jumper_sim.model import ModelIndex, build_model, home_qpos  # noqa: E402

MODES = ("hfield", "boxes")
# spawn x over each kind's feature zone (tile spawn at the origin, platforms 2-3 m long)
FEATURE_XY = {"T3_rough": (3.0, 0.0), "T4_slope": (3.0, 0.0), "T4_stairs": (2.2, 0.0), "T5_gap": (1.5, 0.0),
              "T6_stones": (2.0, 0.0)}


def bench_batched(model, starts_xy: np.ndarray, field: terrain.HeightField, seconds: float,
                  n_envs: int = 64) -> tuple[float, float, float]:
    """(env-steps per second, share of unstable env-steps, share of env-steps that ended in a fall reset)."""
    physics = PhysicsConfig()
    sim = BatchedSim(model, n_envs, n_threads=2, decimation=physics.decimation)
    xy = starts_xy[np.arange(n_envs) % len(starts_xy)]
    qpos = np.stack([home_qpos(model, xy=tuple(p), z=spawn_height(field, tuple(p))) for p in xy])
    sim.set_state(np.arange(n_envs), qpos)
    phase = np.random.default_rng(0).uniform(0, 2 * np.pi, (n_envs, 12))
    steps, unstable, falls, k = 0, 0, 0, 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        sim.step(robot.DEFAULT_JOINT_POS + 0.35 * np.sin(2 * np.pi * 2.0 * k * sim.control_dt_s + phase))
        steps += n_envs
        unstable += int(sim.unstable.sum())
        k += 1
        # as training does: an env that fell (into a pit) or went unstable starts again at once
        fallen = np.flatnonzero((sim.base_pos_w[:, 2] < qpos[:, 2] - 0.5) | sim.unstable)
        falls += fallen.size
        if k % 250 == 0:
            fallen = np.arange(n_envs)
        if fallen.size:
            sim.set_state(fallen, qpos[fallen])
    return steps / (time.perf_counter() - start), unstable / steps, falls / steps


def stage_playgrounds(cfg: terrain.TerrainConfig) -> dict[str, terrain.Playground]:
    """The playgrounds of config/train/stage2.yaml and stage3.yaml (their terrain params over config/terrain.yaml)."""
    stage2 = terrain.make_playground(("T3_rough", "T4_slope", "T4_stairs"), terrain.N_LEVELS, 0,
                                     dataclasses.replace(cfg, resolution_m=0.05))
    cfg3 = dataclasses.replace(cfg, tile_size_y_m=4.0)
    try:
        from jumper_train.stones2d import make_stones_2d_playground

        stage3 = make_stones_2d_playground(("T5_gap", "T6_stones"), terrain.N_LEVELS, 0, cfg3)
    except ImportError:  # jumper_train not installed: the 1-D stone curriculum has the same kinds of geometry
        stage3 = terrain.make_playground(("T5_gap", "T6_stones"), terrain.N_LEVELS, 0, cfg3)
    return {"stage-2 playground": stage2, "stage-3 playground": stage3}


def with_collision(field: terrain.HeightField, mode: str) -> terrain.HeightField:
    return dataclasses.replace(field, collision=mode)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a third of the time per row (smoke run)")
    parser.add_argument("--no-write", action="store_true", help="print only, do not append to bench/RESULTS.md")
    args = parser.parse_args()
    seconds = 1.0 if args.quick else 3.0
    cfg = terrain.load_terrain_config()
    physics = PhysicsConfig()
    rows: list[tuple[str, str, str]] = []

    def add(name: str, value: str, note: str = "") -> None:
        rows.append((name, value, note))
        print(f"{name:<58} {value:>20}  {note}", flush=True)

    for kind, xy in FEATURE_XY.items():
        field = terrain.make_terrain(kind, 9, 0, cfg).height_field
        for mode in MODES:
            model = build_model(physics, field, collision=mode)
            n_geoms = ModelIndex.of(model).terrain_geoms.size
            rate, ncon = best_of(3, bench_step, model, xy, spawn_height(field, xy), physics.decimation, seconds / 3)
            add(f"mj_step, {kind} level 9, {mode}", f"{rate:,.0f} steps/s",
                f"{ncon:.1f} contacts, {n_geoms} terrain geoms, {model.nhfield} hfields")

    cases = []
    for kind in ("T4_stairs", "T6_stones"):
        t = terrain.make_terrain(kind, 9, 0, cfg)
        cases.append((f"{kind} level 9 tile", t.height_field, np.array([FEATURE_XY[kind]])))
    rng = np.random.default_rng(0)
    for name, pg in stage_playgrounds(cfg).items():
        # two placements: the tiles' spawn points (start platforms, where episodes begin), and over the features (a
        # random tile each, 0-4 m past its spawn point; over a pit it falls in and starts again, again and again)
        origins = pg.origins_xy_m.reshape(-1, 2)
        picks = origins[rng.integers(0, len(origins), 64)]
        cases.append((f"{name}, spawn points", pg.height_field, origins))
        cases.append((f"{name}, over the features", pg.height_field,
                      picks + np.stack([rng.uniform(0.0, 4.0, 64), np.zeros(64)], 1)))
    for name, field, starts in cases:
        for mode in MODES:
            model = build_model(physics, with_collision(field, mode))
            rate, bad, falls = best_of(3, bench_batched, model, starts, field, seconds / 2)
            add(f"BatchedSim N=64, 2 threads, {name}, {mode}", f"{rate:,.0f} env-steps/s",
                f"{ModelIndex.of(model).terrain_geoms.size} terrain geoms, {bad:.2%} unstable, "
                f"{falls:.1%} of env-steps end in a fall reset")

    full = terrain.make_playground(terrain.KINDS, terrain.N_LEVELS, 0, cfg).height_field
    for name, field in (("stage-3 playground", stage_playgrounds(cfg)["stage-3 playground"].height_field),
                        ("playground, 7 kinds x 10 levels", full)):
        for mode in MODES:
            start = time.perf_counter()
            model = build_model(physics, with_collision(field, mode))
            elapsed = time.perf_counter() - start
            index = ModelIndex.of(model)
            add(f"build_model, {name}, {mode}", f"{elapsed:.2f} s",
                f"{index.terrain_geoms.size} terrain geoms (ngeom {model.ngeom}), {model.nhfield} hfields, "
                f"field {field.n_cols_x}x{field.n_rows_y}")

    if not args.no_write:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        lines = [f"\n## bench_terrain_geoms.py, {stamp}{' (--quick)' if args.quick else ''}\n",
                 f"Machine: {machine()}\n\n", "| case | result | notes |\n", "|---|---:|---|\n"]
        lines += [f"| {name} | {value} | {note} |\n" for name, value, note in rows]
        with RESULTS.open("a") as stream:
            stream.writelines(lines)
        print(f"appended to {RESULTS}")


if __name__ == "__main__":
    main()
