"""Simulator throughput and solver-setting benchmark: prints a table and appends it to bench/RESULTS.md.

Rows:
  raw mj_step        one MjData, Python loop, control written once per control step (decimation substeps).
  mujoco.rollout     rollout.Rollout (persistent pool), open loop, 1 and 2 threads, N = 64 / 512.
  BatchedSim         what the trainer calls (mujoco.batch.Batch + numpy readouts), env-steps/s and physics steps/s.
  solver variants    BatchedSim N=64, 2 threads, for each candidate setting: throughput on a moving gait, and two
                     quality numbers of standing still for 2 s: base height and foot creep between t = 1 s and 2 s.
  terrains           raw mj_step and BatchedSim on every terrain kind at level 9 (jumper_sim.terrain hfields).
The moving gait: q* = home + 0.35 sin(2 pi 2 Hz t + phase_j): the legs swing, feet make and break contact.
Usage: python bench/bench_sim.py [--quick] [--no-write]   (one run: ~45 s on 2 idle cores)
Numbers move by +-30 % when other processes share the cores: compare rows of one run, not across runs.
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
from mujoco import rollout

from jumper_sim import robot
from jumper_sim.batch import BatchedSim
from jumper_sim.config import PhysicsConfig
from jumper_sim.model import ModelIndex, build_model, home_qpos

RESULTS = pathlib.Path(__file__).resolve().parent / "RESULTS.md"


def gait_targets(n_envs: int, n_steps: int, control_dt: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * np.pi, size=(n_envs, 12))
    t = np.arange(n_steps)[:, None, None] * control_dt
    return robot.DEFAULT_JOINT_POS + 0.35 * np.sin(2 * np.pi * 2.0 * t + phase)


def bench_raw(model: mujoco.MjModel, decimation: int, seconds: float,
              start: tuple[tuple[float, float], float] = ((0.0, 0.0), 0.0)) -> float:
    index = ModelIndex.of(model)
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model, xy=start[0], z=start[1] + robot.DEFAULT_BASE_HEIGHT_M)
    n_ctrl = int(seconds / (model.opt.timestep * decimation))
    targets = gait_targets(1, n_ctrl, model.opt.timestep * decimation)[:, 0]
    start = time.perf_counter()
    for k in range(n_ctrl):
        data.ctrl[index.pd_ctrl] = targets[k]
        for _ in range(decimation):
            mujoco.mj_step(model, data)
    return n_ctrl * decimation / (time.perf_counter() - start)


def bench_rollout(model: mujoco.MjModel, n_envs: int, n_threads: int, n_calls: int, nstep: int) -> float:
    index = ModelIndex.of(model)
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model)
    mujoco.mj_forward(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    states = np.tile(state, (n_envs, 1))
    control = np.zeros((n_envs, nstep, model.nu))
    control[:, :, index.pd_ctrl] = gait_targets(n_envs, 1, 0.0)[0][:, None, :]
    datas = [mujoco.MjData(model) for _ in range(n_threads)]
    with rollout.Rollout(nthread=n_threads) as pool:
        out_state, _ = pool.rollout(model, datas, states, control)  # warm-up
        start = time.perf_counter()
        for _ in range(n_calls):
            out_state, _ = pool.rollout(model, datas, states, control)
            states = np.ascontiguousarray(out_state[:, -1])
        elapsed = time.perf_counter() - start
    return n_calls * n_envs * nstep / elapsed


def bench_batched(model: mujoco.MjModel, n_envs: int, n_threads: int, decimation: int, n_steps: int,
                  start_xy: tuple[float, float] = (0.0, 0.0), start_z: float = 0.0) -> tuple[float, int, float]:
    """env-steps/s on the stress gait, the number of envs MuJoCo flagged unstable (reset to home), and the 99th
    percentile of the base height over the run (launch artefacts of a too-stiff contact show up there)."""
    sim = BatchedSim(model, n_envs, n_threads, decimation)
    home = home_qpos(model, xy=start_xy, z=start_z + robot.DEFAULT_BASE_HEIGHT_M)
    sim.set_state(np.arange(n_envs), np.tile(home, (n_envs, 1)))
    targets = gait_targets(n_envs, n_steps, sim.control_dt_s)
    sim.step(targets[0])
    n_unstable, z_p99 = 0, 0.0
    start = time.perf_counter()
    for k in range(n_steps):
        sim.step(targets[k])
        bad = np.flatnonzero(sim.unstable)
        if bad.size:
            n_unstable += bad.size
            sim.set_state(bad, np.tile(home, (bad.size, 1)))
        z_p99 = max(z_p99, float(np.percentile(sim.base_pos_w[:, 2], 99)) - start_z)
    return n_steps * n_envs / (time.perf_counter() - start), n_unstable, z_p99


def standing_quality(model: mujoco.MjModel, decimation: int) -> tuple[float, float, float]:
    """Base height after 2 s of PD at home, the largest foot creep (mm) between t = 1 s and t = 2 s, and the mean
    sinkage of the feet into the floor (mm)."""
    sim = BatchedSim(model, 1, 1, decimation)
    target = robot.DEFAULT_JOINT_POS[None]
    n = int(round(1.0 / sim.control_dt_s))
    for _ in range(n):
        sim.step(target)
    feet = sim.foot_pos_w[0, :, :2].copy()
    for _ in range(n):
        sim.step(target)
    creep = np.linalg.norm(sim.foot_pos_w[0, :, :2] - feet, axis=1).max()
    radius = float(model.geom_size[sim.index.foot_geoms[0], 0])
    sink = radius - float(sim.foot_pos_w[0, :, 2].mean())
    return float(sim.base_pos_w[0, 2]), float(creep * 1000.0), sink * 1000.0


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, MuJoCo {mujoco.__version__}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a third of the work per row (for a smoke run)")
    parser.add_argument("--no-write", action="store_true", help="print only, do not append to bench/RESULTS.md")
    args = parser.parse_args()
    scale = 1 / 3 if args.quick else 1.0
    base = PhysicsConfig()
    model = build_model(base)
    rows: list[tuple[str, str, str]] = []

    def add(name: str, value: str, note: str = "") -> None:
        rows.append((name, value, note))
        print(f"{name:<58} {value:>22}  {note}", flush=True)

    add("raw mj_step, 1 thread, flat", f"{bench_raw(model, base.decimation, 4 * scale):,.0f} steps/s",
        f"dt {base.timestep_s}, Python PD target per control step")
    for n_envs in (64, 512):
        for n_threads in (1, 2):
            calls = max(2, int((8 if n_envs == 64 else 1) * 10 * scale))
            rate = bench_rollout(model, n_envs, n_threads, calls, nstep=50)
            add(f"mujoco.rollout N={n_envs}, {n_threads} thread(s), flat", f"{rate:,.0f} steps/s",
                "open loop, 50 steps/call")
    for n_envs in (64, 512):
        for n_threads in (1, 2):
            steps = max(5, int((150 if n_envs == 64 else 20) * scale))
            rate, _, _ = bench_batched(model, n_envs, n_threads, base.decimation, steps)
            add(f"BatchedSim N={n_envs}, {n_threads} thread(s), flat", f"{rate:,.0f} env-steps/s",
                f"= {rate * base.decimation:,.0f} physics steps/s")

    variants = {
        "default: pyramidal, impratio 1, foot condim 3": {},
        "pyramidal, impratio 10, foot condim 3": dict(impratio=10.0),
        "pyramidal, impratio 1, foot condim 6": dict(foot_condim=6),
        "elliptic, impratio 1, foot condim 3": dict(cone="elliptic"),
        "Menagerie: elliptic, impratio 100, foot condim 6": dict(cone="elliptic", impratio=100.0, foot_condim=6),
        "Menagerie at dt 0.002, decimation 10": dict(cone="elliptic", impratio=100.0, foot_condim=6,
                                                     timestep_s=0.002, decimation=10),
        "default + iterations 4, ls_iterations 3": dict(iterations=4, ls_iterations=3),
        "default + Euler integrator": dict(integrator="Euler"),
        "default + CG solver": dict(solver="CG"),
        "default at dt 0.002, decimation 10": dict(timestep_s=0.002, decimation=10),
        "default + MuJoCo's default foot solimp (0.9 0.95 0.001)": dict(foot_solimp=(0.9, 0.95, 0.001)),
    }
    for label, overrides in variants.items():
        physics = dataclasses.replace(base, **overrides)
        variant_model = build_model(physics)
        rate, unstable, z_p99 = bench_batched(variant_model, 64, 2, physics.decimation, max(5, int(100 * scale)))
        height, creep, sink = standing_quality(variant_model, physics.decimation)
        add(f"solver: {label}", f"{rate:,.0f} env-steps/s",
            f"gait: {unstable} unstable, base z p99 {z_p99:.2f} m; stand z {height:.3f} m, creep {creep:.2f} mm/s, "
            f"feet sink {sink:.1f} mm")

    try:
        from jumper_sim import terrain
    except ImportError:
        terrain = None
    if terrain is not None:
        cfg = terrain.load_terrain_config()
        for kind in terrain.KINDS:
            tile = terrain.make_terrain(kind, 9, 0, cfg)
            hf_model = build_model(base, tile)
            raw = bench_raw(hf_model, base.decimation, 2 * scale, start=(tile.start_xy_m, tile.start_z_m))
            rate, unstable, _ = bench_batched(hf_model, 64, 2, base.decimation, max(5, int(60 * scale)),
                                              start_xy=tile.start_xy_m, start_z=tile.start_z_m)
            shape = tile.height_field.heights_m.shape
            add(f"{kind} level 9: raw mj_step 1 thread | BatchedSim N=64 2 threads",
                f"{raw:,.0f} | {rate:,.0f}",
                f"steps/s | env-steps/s; hfield {shape[1]}x{shape[0]} at {tile.height_field.resolution_m} m, "
                f"{unstable} unstable")

    if not args.no_write:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        lines = [f"\n## bench_sim.py, {stamp}{' (--quick)' if args.quick else ''}\n", f"Machine: {machine()}\n\n",
                 "| case | throughput | notes |\n", "|---|---:|---|\n"]
        lines += [f"| {name} | {value} | {note} |\n" for name, value, note in rows]
        new_file = not RESULTS.exists() or RESULTS.stat().st_size == 0
        with RESULTS.open("a") as stream:
            if new_file:
                stream.write("# Benchmark results (appended by the scripts in bench/)\n")
            stream.writelines(lines)
        print(f"appended to {RESULTS}")


if __name__ == "__main__":
    main()
