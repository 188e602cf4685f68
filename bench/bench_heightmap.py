"""Heightmap sampling speed and the mj_step cost of hfield terrains: prints a table and appends it to bench/RESULTS.md.

Rows:
  sample_grid         jumper_sim.heightmap on N = 512 robots: body grid (17 x 11 at 0.1 m) + foot grid (9 x 9 at
                      0.05 m) per call, on one 8 m tile and on the full playground (7 kinds x 10 levels in one
                      HeightField, to show that the field's size does not matter); ms per call for both grids.
  mj_step             one Go2 (jumper_sim.model.build_model), one MjData, a leg-swinging gait (feet make and break
                      contact), robot placed over the feature zone of an 8 m x 8 m tile: a flat plane, the flat
                      tile as an hfield, T3 rough / T4 stairs at hfield resolutions 0.1 / 0.05 / 0.025 m, and the
                      full playground hfield. Physics steps per second and the mean number of contacts.
Each row is the best of three runs (the CPU is shared with other work).
Usage: python bench/bench_heightmap.py [--quick] [--no-write]    (about 30 s; --quick about 10 s)
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import pathlib
import platform
import time

import mujoco
import numpy as np

from jumper_sim import heightmap, robot, terrain
from jumper_sim.config import PhysicsConfig
from jumper_sim.model import ModelIndex, build_model, home_qpos

RESULTS = pathlib.Path(__file__).resolve().parent / "RESULTS.md"


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, MuJoCo {mujoco.__version__}"


def bench_sampling(field: terrain.HeightField, n_envs: int, seconds: float) -> tuple[float, float]:
    """(ms per call of body + foot grids for n_envs robots, million points per second)."""
    cfg = heightmap.HeightmapConfig()
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = field.bounds_xy_m
    centres = np.stack([rng.uniform(x0 + 1, x1 - 1, n_envs), rng.uniform(y0 + 1, y1 - 1, n_envs)], axis=-1)
    foot = centres + rng.uniform(-0.2, 0.2, centres.shape)
    yaw = rng.uniform(-np.pi, np.pi, n_envs)
    base_z = np.full(n_envs, 0.3)
    calls = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        heightmap.sample_grid_relative(field, centres, yaw, base_z, cfg.body)
        heightmap.sample_grid_relative(field, foot, yaw, base_z, cfg.foot)
        calls += 1
    per_call = (time.perf_counter() - start) / calls
    points = n_envs * (cfg.body.n_points + cfg.foot.n_points)
    return per_call * 1e3, points / per_call / 1e6


def bench_step(model: mujoco.MjModel, xy: tuple[float, float], z: float, decimation: int,
               seconds: float) -> tuple[float, float]:
    """(physics steps per second, mean contacts) of one robot swinging its legs at xy."""
    index = ModelIndex.of(model)
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model, xy=xy, z=z)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    phase = rng.uniform(0, 2 * np.pi, 12)
    control_dt = model.opt.timestep * decimation
    steps, contacts, k = 0, 0, 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        data.ctrl[index.pd_ctrl] = robot.DEFAULT_JOINT_POS + 0.35 * np.sin(2 * np.pi * 2.0 * k * control_dt + phase)
        for _ in range(decimation):
            mujoco.mj_step(model, data)
            contacts += data.ncon
        steps += decimation
        k += 1
        if k % 250 == 0:  # every 5 s of sim time: back to the start, so the robot stays over the feature zone
            mujoco.mj_resetData(model, data)
            data.qpos[:] = home_qpos(model, xy=xy, z=z)
    return steps / (time.perf_counter() - start), contacts / steps


def best_of(runs: int, bench, *args) -> tuple[float, float]:
    """The fastest of a few short runs: the CPU is shared, and the slow runs measure the neighbours."""
    return max((bench(*args) for _ in range(runs)), key=lambda result: result[0])


def spawn_height(field: terrain.HeightField, xy: tuple[float, float]) -> float:
    """Base height that clears the terrain under the robot's footprint."""
    around = np.array(xy) + np.stack(np.meshgrid(np.linspace(-0.4, 0.4, 9), np.linspace(-0.3, 0.3, 7)), -1)
    return float(field.sample(around).max()) + robot.DEFAULT_BASE_HEIGHT_M + 0.02


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a third of the time per row (smoke run)")
    parser.add_argument("--no-write", action="store_true", help="print only, do not append to bench/RESULTS.md")
    args = parser.parse_args()
    seconds = 1.0 if args.quick else 4.5
    cfg = terrain.load_terrain_config()
    physics = PhysicsConfig()
    rows: list[tuple[str, str, str]] = []

    def add(name: str, value: str, note: str = "") -> None:
        rows.append((name, value, note))
        print(f"{name:<52} {value:>20}  {note}", flush=True)

    tile = terrain.make_terrain("T6_stones", 9, 0, cfg).height_field
    playground = terrain.make_playground(terrain.KINDS, terrain.N_LEVELS, 0, cfg).height_field
    for label, field in (("8 m tile", tile), ("playground 7 x 10 tiles", playground)):
        mpts, ms = best_of(3, lambda *a: bench_sampling(*a)[::-1], field, 512, seconds / 3)
        shape = field.heights_m.shape
        add(f"sample_grid N=512 body+foot, {label}", f"{ms:.2f} ms/call",
            f"{mpts:.1f} M points/s, field {shape[1]}x{shape[0]}")

    plane = build_model(physics)
    rate, ncon = best_of(3, bench_step, plane, (0.0, 0.0), robot.DEFAULT_BASE_HEIGHT_M + 0.02, physics.decimation,
                         seconds / 3)
    add("mj_step, flat plane", f"{rate:,.0f} steps/s", f"{ncon:.1f} contacts")
    cases = [("T1_balancing", 0, (0.0, 0.0)), ("T3_rough", 9, (3.0, 0.0)), ("T4_stairs", 9, (2.2, 0.0))]
    for kind, level, xy in cases:
        resolutions = (cfg.resolution_m,) if kind == "T1_balancing" else (0.1, 0.05, cfg.resolution_m)
        for res in resolutions:
            cfg_res = dataclasses.replace(cfg, resolution_m=res)
            field = terrain.make_terrain(kind, level, 0, cfg_res).height_field
            model = build_model(physics, field)
            rate, ncon = best_of(3, bench_step, model, xy, spawn_height(field, xy), physics.decimation, seconds / 3)
            add(f"mj_step, {kind} level {level}, hfield {res} m", f"{rate:,.0f} steps/s",
                f"{ncon:.1f} contacts, {field.n_cols_x}x{field.n_rows_y} samples")
    model = build_model(physics, playground)
    xy = (5 * cfg.tile_size_x_m + 3.0, terrain.KINDS.index("T3_rough") * cfg.tile_size_y_m + 4.0)
    rate, ncon = best_of(3, bench_step, model, xy, spawn_height(playground, xy), physics.decimation, seconds / 3)
    add("mj_step, playground hfield (on T3_rough level 5)", f"{rate:,.0f} steps/s",
        f"{ncon:.1f} contacts, {playground.n_cols_x}x{playground.n_rows_y} samples")

    if not args.no_write:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        lines = [f"\n## bench_heightmap.py, {stamp}{' (--quick)' if args.quick else ''}\n",
                 f"Machine: {machine()}\n\n", "| case | result | notes |\n", "|---|---:|---|\n"]
        lines += [f"| {name} | {value} | {note} |\n" for name, value, note in rows]
        new_file = not RESULTS.exists() or RESULTS.stat().st_size == 0
        with RESULTS.open("a") as stream:
            if new_file:
                stream.write("# Benchmark results (appended by the scripts in bench/)\n")
            stream.writelines(lines)
        print(f"appended to {RESULTS}")


if __name__ == "__main__":
    main()
