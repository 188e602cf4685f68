"""Short real simulation of our Go2 model: what `make demo` runs until the closed-loop demo (scripts/demo.py) exists.

Loads models/go2/go2.xml with MuJoCo, puts it on a flat floor in its `home` keyframe, holds the home joint targets
with the model's own PD actuators for a couple of simulated seconds and reports how the base settled. Exits 1 with
the reason if the model is missing or the robot does not stand.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import mujoco
import numpy as np

REPO = pathlib.Path(__file__).resolve().parent.parent
MODEL = REPO / "models" / "go2" / "go2.xml"
# Standing in the home pose puts the base near 0.27 m; well below that, the legs gave way.
MIN_STANDING_HEIGHT_M = 0.15


def load_on_floor(path: pathlib.Path) -> mujoco.MjModel:
    """The robot MJCF plus a flat floor: the MJCF has none (jumper_sim adds the terrain when it builds a model)."""
    spec = mujoco.MjSpec.from_file(str(path))
    spec.worldbody.add_geom(name="demo_floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05],
                            contype=1, conaffinity=1)
    return spec.compile()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated time to run (s)")
    args = parser.parse_args(argv)

    if not MODEL.is_file():
        print(f"demo_sim_check: {MODEL.relative_to(REPO)} does not exist yet: nothing to simulate", file=sys.stderr)
        return 1
    model = load_on_floor(MODEL)
    data = mujoco.MjData(model)
    home = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if home < 0:
        print("demo_sim_check: the model has no 'home' keyframe to start from", file=sys.stderr)
        return 1
    # The keyframe sets qpos and ctrl: the PD actuators then hold the home joint targets.
    mujoco.mj_resetDataKeyframe(model, data, home)
    mujoco.mj_forward(model, data)
    start_z = float(data.qpos[2])

    n_steps = int(round(args.seconds / model.opt.timestep))
    began = time.perf_counter()
    for _ in range(n_steps):
        mujoco.mj_step(model, data)
    wall_s = time.perf_counter() - began

    end_z = float(data.qpos[2])
    up_z = float(data.xmat[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")][8])
    finite = bool(np.all(np.isfinite(data.qpos)))
    print(f"demo_sim_check: Go2 ({model.nq} qpos, {model.nu} actuators) held its home pose for {data.time:.2f} s "
          f"of sim time ({n_steps} steps of {model.opt.timestep * 1e3:.1f} ms, {n_steps / wall_s:,.0f} steps/s): "
          f"base z {start_z:.3f} -> {end_z:.3f} m, body up-vector z {up_z:.3f}, {data.ncon} contacts")
    if not finite or end_z < MIN_STANDING_HEIGHT_M or up_z < 0.9:
        print("demo_sim_check: the robot did not stand (fell, tipped or diverged)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
