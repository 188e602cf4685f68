"""A playground with a 2-D stepping-stone curriculum (paper Table IV: stone size and gap spacing as two axes).

jumper_sim.terrain ramps every T6_stones parameter with one level. Here each stone size level a gets its own
column of tiles, built by jumper_sim.terrain with the stone size held at the Table IV ramp's value for a, while the
gap spacing (entry gap and stone gap) ramps along the rows as usual. Columns are stacked along y next to the other
kinds' columns, so the result is an ordinary jumper_sim Playground: row = gap level, column = kind or stone size.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from jumper_sim.terrain import (GoalRegion, HeightField, Playground, TerrainConfig, level_value, make_playground,
                                with_border)

STONES = "T6_stones"


def stones_column_name(size_level: int) -> str:
    return f"{STONES}/size{size_level}"


def make_stones_2d_playground(kinds: tuple[str, ...], n_levels: int, seed: int, cfg: TerrainConfig) -> Playground:
    """Columns: each kind of `kinds` but T6_stones as one column, then one T6_stones column per size level."""
    if STONES not in kinds:
        raise ValueError(f"a 2-D stepping-stone playground needs {STONES} among the kinds, got {kinds}")
    border_m, cfg = cfg.border_m, dataclasses.replace(cfg, border_m=0.0)  # around the stacked columns, not each
    columns: list[tuple[str, Playground]] = []
    for kind in kinds:
        if kind != STONES:
            columns.append((kind, make_playground((kind,), n_levels, seed, cfg)))
    for a in range(n_levels):
        size = level_value(cfg.stones.stone_size_m, a)
        cfg_a = dataclasses.replace(cfg, stones=dataclasses.replace(cfg.stones, stone_size_m=((0, size), (9, size))))
        # a different seed per column: the stones' random phases differ between columns as between kinds
        columns.append((stones_column_name(a), make_playground((STONES,), n_levels, seed + 1000 * (a + 1), cfg_a)))

    ly = cfg.tile_size_y_m
    # each column's field has one padding row at its +y edge; the next column's first row replaces it
    blocks = [p.height_field.heights_m[:-1] for _, p in columns[:-1]] + [columns[-1][1].height_field.heights_m]
    field = with_border(HeightField(np.vstack(blocks), cfg.resolution_m, (0.0, 0.0), collision=cfg.collision), border_m)

    def shifted(c: int, xy) -> tuple[float, float]:
        return (float(xy[0]), float(xy[1]) + c * ly)

    tiles = []
    for level in range(n_levels):
        row = []
        for c, (name, p) in enumerate(columns):
            t = p.tiles[level][0]
            row.append(dataclasses.replace(
                t, kind=name, corner_xy_m=shifted(c, t.corner_xy_m), start_xy_m=shifted(c, t.start_xy_m),
                goal=GoalRegion(shifted(c, t.goal.centre_xy_m), t.goal.half_extents_xy_m)))
        tiles.append(tuple(row))

    def table(get) -> np.ndarray:
        out = np.array([[get(t) for t in row] for row in tiles], dtype=np.float64)
        out.setflags(write=False)
        return out

    return Playground(
        height_field=field, kinds=tuple(name for name, _ in columns), n_levels=n_levels, seed=seed,
        tile_size_xy_m=(cfg.tile_size_x_m, ly), tiles=tuple(tiles),
        origins_xy_m=table(lambda t: t.start_xy_m), goal_centres_xy_m=table(lambda t: t.goal.centre_xy_m),
        goal_half_extents_xy_m=table(lambda t: t.goal.half_extents_xy_m), corners_xy_m=table(lambda t: t.corner_xy_m))
