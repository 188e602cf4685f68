"""Lean collision geometry for a HeightField: MuJoCo boxes where the terrain is made of flat pieces, hfields elsewhere.

Why: MuJoCo makes one contact per touched hfield triangle (~35 contacts for a Go2 standing on a 0.025 m hfield,
~3.4 on a plane), which makes terrains 3-5x dearer to simulate than the plane (bench/RESULTS.md). Stairs, gaps,
stepping stones and slopes are flat pieces, so boxes give the same surface with a few contacts per foot. The
HeightField stays the one source of heights (heightmaps, goals, features); this module only derives collision
geoms from it, and knows nothing of terrain kinds: it classifies the grid cells (MuJoCo's cell = the square between
four samples) by shape.

Cell classes (heights compared at 1 um):
  flat     four equal corners: a box top at that height.
  ramp     constant along y, a constant x slope over a run of cells (a run of >= 2 cells with one slope, or one cell
           no steeper than 45 deg): one tilted box per merged run rectangle, top face = the HeightField's plane.
  wall     two corner values more than one cell width apart in height (steeper than 45 deg): the one-cell slope that
           MuJoCo's triangulation makes of a vertical step (stair riser, gap or stone edge). It becomes part of the
           LOWER side (box top = its lowest corner), so every flat top keeps exactly its HeightField extent, gaps
           and stone gaps keep their width between the top edges (terrain.py's measure), and the wall is vertical.
  general  anything else (rough ground): covered by an hfield over the bounding box of such cells (merged), at the
           coarsest stride (8, 4, 2 or 1 samples) whose MuJoCo triangles reproduce every fine sample exactly (T3's
           noise lattice is 0.1 m and triangulated like MuJoCo, so at the default 0.025 m it is exact at stride 4).

Boxes are solid from their top down to the field's lowest point minus base_depth_m (like the hfield base). Cells of
one height h are covered by boxes of top h that may extend under higher flat or wall cells (they are hidden there),
so a stair hill is one box per step height and a pit under stepping stones is one box: the fewest boxes that keep
the surface (rectangles from merged row runs; not optimal, measured in bench/bench_terrain_geoms.py).
Inside an hfield region nothing else is added. Everything lies inside the grid's bounds, as the hfield does.
Past MAX_BOXES boxes (many small stepping stones), the densest 2 m blocks stay hfield: static geoms are not free.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

COLLISION_MODES = ("hfield", "boxes")
# Geom budget: MuJoCo spends ~10-15 ns per geom per step even on static ones (mj_kinematics places every geom, the
# broadphase visits world geoms), so ~15k stepping stones (the stage-3 playground) cost more than the hfield. Past the
# budget, the 2 m blocks with the most boxes go back to hfield, densest first (bench/bench_terrain_geoms.py).
MAX_BOXES = 1000
BLOCK_M = 2.0

_QUANTUM_M = 1e-6  # heights compared as integer micrometres: the generators' float32 values, exactly
_STRIDES = (8, 4, 2)  # coarser hfield strides tried for general regions, coarsest first
_SLOPE_TOL_Q = 4  # um per cell: cells of one ramp plane (float32 rounding); the box plane is fit end to end


def check_collision_mode(mode: str) -> str:
    if mode not in COLLISION_MODES:
        raise ValueError(f"terrain collision {mode!r} is not allowed; allowed: {', '.join(COLLISION_MODES)}")
    return mode


@dataclasses.dataclass(frozen=True)
class CollisionPlan:
    """Collision geoms that reproduce a HeightField: boxes (centre, half sizes, quaternion w x y z, each (B, 3|4))
    and the HeightFields of the hfield regions (possibly coarser than the source, same surface)."""

    box_pos: np.ndarray
    box_half: np.ndarray
    box_quat: np.ndarray
    n_flat_boxes: int
    n_ramp_boxes: int
    hfields: tuple[Any, ...]
    hfield_strides: tuple[int, ...]

    @property
    def n_geoms(self) -> int:
        return int(self.box_pos.shape[0]) + len(self.hfields)


def _runs(mask_row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the True runs of a 1-D bool array."""
    padded = np.concatenate(([False], mask_row, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return edges[0::2], edges[1::2]


def _rectangles_from_keys(keys: np.ndarray, valid: np.ndarray, row_range: tuple[int, int],
                          needed: np.ndarray | None = None) -> list[tuple[int, int, int, int, int]]:
    """Merge row runs of equal `keys` (int, (R, C)) where `valid` into rectangles (r0, r1, c0, c1, key), half-open.

    A run continues the rectangle above it when start, end and key are the same. With `needed`, a new rectangle
    opens only on a run holding a needed cell (others may only extend one)."""
    out: list[tuple[int, int, int, int, int]] = []
    open_rects: dict[tuple[int, int, int], int] = {}
    r_begin, r_end = row_range
    needed_rows = np.flatnonzero(needed.any(axis=1)) if needed is not None else np.array([r_end - 1])
    last_needed = int(needed_rows[-1]) if needed_rows.size else r_begin - 1
    for r in range(r_begin, r_end):
        row_valid = valid[r]
        seen: dict[tuple[int, int, int], int] = {}
        if row_valid.any():
            row_keys = keys[r]
            # a run breaks where validity or the key changes
            change = np.ones(row_valid.size + 1, dtype=bool)
            change[1:-1] = (row_keys[1:] != row_keys[:-1]) | (row_valid[1:] != row_valid[:-1])
            bounds = np.flatnonzero(change)
            starts, ends = bounds[:-1], bounds[1:]
            keep = row_valid[starts]
            starts, ends = starts[keep], ends[keep]
            if needed is not None:
                cum = np.concatenate(([0], np.cumsum(needed[r], dtype=np.int64)))
                has_needed = cum[ends] > cum[starts]
            for i, (c0, c1) in enumerate(zip(starts.tolist(), ends.tolist())):
                key = (c0, c1, int(row_keys[c0]))
                if key in open_rects:
                    seen[key] = open_rects[key]
                elif needed is None or has_needed[i]:
                    seen[key] = r
        for key, r0 in open_rects.items():
            if key not in seen:
                out.append((r0, r, key[0], key[1], key[2]))
        open_rects = seen
        if not open_rects and r >= last_needed:
            break
    else:
        for key, r0 in open_rects.items():
            out.append((r0, r_end, key[0], key[1], key[2]))
    return out


def _union_bboxes(mask: np.ndarray) -> list[list[int]]:
    """Bounding boxes [r0, r1, c0, c1) (cells, half-open) of the 8-connected components of mask, merged until no two
    overlap or touch."""
    parent: list[int] = []

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    boxes: list[list[int]] = []
    previous: list[tuple[int, int, int]] = []  # (c0, c1, id) of the row above
    for r in range(mask.shape[0]):
        starts, ends = _runs(mask[r])
        current = []
        for c0, c1 in zip(starts.tolist(), ends.tolist()):
            i = len(parent)
            parent.append(i)
            boxes.append([r, r + 1, c0, c1])
            for p0, p1, j in previous:
                if p0 <= c1 and c0 <= p1:  # overlapping or diagonal neighbours
                    a, b = find(i), find(j)
                    if a != b:
                        parent[b] = a
            current.append((c0, c1, i))
        previous = current
    merged: dict[int, list[int]] = {}
    for i, box in enumerate(boxes):
        root = find(i)
        if root in merged:
            m = merged[root]
            m[0], m[1], m[2], m[3] = min(m[0], box[0]), max(m[1], box[1]), min(m[2], box[2]), max(m[3], box[3])
        else:
            merged[root] = list(box)
    result = list(merged.values())
    changed = True
    while changed:  # bounding boxes of different components may overlap: one hfield each is wasteful and ambiguous
        changed = False
        for i in range(len(result)):
            for j in range(i + 1, len(result)):
                a, b = result[i], result[j]
                if a[0] <= b[1] and b[0] <= a[1] and a[2] <= b[3] and b[2] <= a[3]:
                    result[i] = [min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])]
                    del result[j]
                    changed = True
                    break
            if changed:
                break
    return result


def _region_fields(field: Any, r0: int, r1: int, c0: int, c1: int) -> list[tuple[Any, int]]:
    """(HeightField, stride) pieces covering the samples [r0, r1] x [c0, c1] (inclusive): the largest leading block
    that the coarsest stride reproduces exactly (every fine sample on the coarse triangles, to 1 um), then the
    remaining strips at full resolution (the last cells of a T3 tile are not on its noise lattice: the next tile's
    first sample ends them)."""
    from jumper_sim.terrain import HeightField, _interp_triangles

    fine = field.heights_m[r0:r1 + 1, c0:c1 + 1].astype(np.float64)
    res = field.resolution_m
    n_r, n_c = r1 - r0, c1 - c0  # cells

    def piece(a0: int, a1: int, b0: int, b1: int, stride: int) -> tuple[Any, int]:
        origin = (field.origin_xy_m[0] + (c0 + b0) * res, field.origin_xy_m[1] + (r0 + a0) * res)
        return HeightField(fine[a0:a1 + 1:stride, b0:b1 + 1:stride], res * stride, origin), stride

    for stride in _STRIDES:
        kr, kc = n_r // stride, n_c // stride
        if kr < 1 or kc < 1:
            continue
        block = fine[:kr * stride + 1, :kc * stride + 1]
        coarse = block[::stride, ::stride]
        vv, uu = np.meshgrid(np.arange(block.shape[0]) / stride, np.arange(block.shape[1]) / stride, indexing="ij")
        error = np.abs(_interp_triangles(coarse, uu, vv) - block) > _QUANTUM_M
        # a coarse cell is bad if any fine sample of it is off; samples on a coarse edge count for both sides
        bad = np.zeros((kr, kc), dtype=bool)
        for dr in range(stride + 1):
            for dc in range(stride + 1):
                bad |= error[dr:dr + kr * stride:stride, dc:dc + kc * stride:stride][:kr, :kc]
        # shrink from the far edges until the block is exact: drop the last coarse row or column, the one with the
        # larger share of bad cells (interior bad cells are reached by dropping the longer side)
        kr_ok, kc_ok = kr, kc
        while kr_ok and kc_ok and bad[:kr_ok, :kc_ok].any():
            row_share = bad[kr_ok - 1, :kc_ok].mean()
            col_share = bad[:kr_ok, kc_ok - 1].mean()
            if row_share > col_share or (row_share == col_share and kr_ok >= kc_ok):
                kr_ok -= 1
            else:
                kc_ok -= 1
        if kr_ok == 0 or kc_ok == 0:
            continue
        rows_end, cols_end = kr_ok * stride, kc_ok * stride
        pieces = [piece(0, rows_end, 0, cols_end, stride)]
        if cols_end < n_c:
            pieces.append(piece(0, rows_end, cols_end, n_c, 1))
        if rows_end < n_r:
            pieces.append(piece(rows_end, n_r, 0, n_c, 1))
        return pieces
    return [piece(0, n_r, 0, n_c, 1)]


def plan_collision(field: Any, base_depth_m: float = 0.1, max_boxes: int = MAX_BOXES) -> CollisionPlan:
    """Boxes and hfield regions that reproduce `field` (a jumper_sim.terrain.HeightField); see the module doc.
    Beyond max_boxes boxes, the densest BLOCK_M blocks become hfield until the rest fits."""
    if not base_depth_m > 0.0:
        raise ValueError(f"base_depth_m must be > 0, got {base_depth_m!r}")
    if max_boxes < 1:
        raise ValueError(f"max_boxes must be >= 1, got {max_boxes!r}")
    plan = _plan(field, base_depth_m, None)
    n_boxes = plan.box_pos.shape[0]
    if n_boxes <= max_boxes:
        return plan
    res = field.resolution_m
    block = max(1, int(round(BLOCK_M / res)))
    n_rows, n_cols = field.n_rows_y - 1, field.n_cols_x - 1
    grid = (-(-n_rows // block), -(-n_cols // block))
    bi = np.clip(((plan.box_pos[:, 1] - field.origin_xy_m[1]) / res // block).astype(np.int64), 0, grid[0] - 1)
    bj = np.clip(((plan.box_pos[:, 0] - field.origin_xy_m[0]) / res // block).astype(np.int64), 0, grid[1] - 1)
    counts = np.bincount(bi * grid[1] + bj, minlength=grid[0] * grid[1])
    order = np.argsort(-counts, kind="stable")
    # convert blocks until the boxes left fit (the boxes shared by several blocks, e.g. a pit floor, stay counted)
    remaining = n_boxes - np.cumsum(counts[order])
    n_convert = int(np.argmax(remaining <= max_boxes)) + 1 if np.any(remaining <= max_boxes) else order.size
    forced = np.zeros((n_rows, n_cols), dtype=bool)
    for flat_index in order[:n_convert].tolist():
        r, c = divmod(flat_index, grid[1])
        forced[r * block:(r + 1) * block, c * block:(c + 1) * block] = True
    return _plan(field, base_depth_m, forced)


def _plan(field: Any, base_depth_m: float, forced_hfield: np.ndarray | None) -> CollisionPlan:
    q = np.round(field.heights_m.astype(np.float64) / _QUANTUM_M).astype(np.int64)
    res = field.resolution_m
    res_q = int(round(res / _QUANTUM_M))
    h00, h10, h01, h11 = q[:-1, :-1], q[:-1, 1:], q[1:, :-1], q[1:, 1:]  # (r, c), (r, c+1), (r+1, c), (r+1, c+1)
    lo = np.minimum(np.minimum(h00, h10), np.minimum(h01, h11))
    hi = np.maximum(np.maximum(h00, h10), np.maximum(h01, h11))
    flat = lo == hi
    xramp = (h00 == h01) & (h10 == h11) & ~flat
    gx = np.where(xramp, h10 - h00, 0)
    same_next = np.zeros_like(xramp)
    # float32 heights of one plane differ from cell to cell by a few um of rounding
    same_next[:, :-1] = xramp[:, :-1] & xramp[:, 1:] & (np.abs(gx[:, :-1] - gx[:, 1:]) <= _SLOPE_TOL_Q)
    in_long_run = same_next.copy()
    in_long_run[:, 1:] |= same_next[:, :-1]
    ramp = xramp & (in_long_run | (np.abs(gx) <= res_q))
    two_valued = np.all([(h == lo) | (h == hi) for h in (h00, h10, h01, h11)], axis=0)
    wall = ~flat & ~ramp & two_valued & (hi - lo > res_q)
    general = ~(flat | ramp | wall)
    if forced_hfield is not None:
        general |= forced_hfield

    n_rows, n_cols = flat.shape
    in_hfield = np.zeros_like(flat)
    hfields, strides = [], []
    if general.any():
        align = _STRIDES[0]
        regions = []
        for r0, r1, c0, c1 in _union_bboxes(general):
            # snap outwards to the coarsest stride (clipped to the grid), so a coarse hfield can fit it
            regions.append([r0 // align * align, min(n_rows, -(-r1 // align) * align),
                            c0 // align * align, min(n_cols, -(-c1 // align) * align)])
        snapped = np.zeros_like(flat)
        for r0, r1, c0, c1 in regions:
            snapped[r0:r1, c0:c1] = True
        for r0, r1, c0, c1 in _union_bboxes(snapped):
            in_hfield[r0:r1, c0:c1] = True
            for sub, stride in _region_fields(field, r0, r1, c0, c1):
                hfields.append(sub)
                strides.append(stride)

    x0, y0 = field.origin_xy_m
    bottom = float(q.min()) * _QUANTUM_M - base_depth_m
    pos, half, quat = [], [], []

    # flat tops and walls: boxes of top h over cells with box height >= h, opened only on cells of height h
    boxable = (flat | wall) & ~in_hfield
    box_h = np.where(boxable, lo, np.iinfo(np.int64).min)
    rows_with = np.flatnonzero(boxable.any(axis=1))
    n_flat = 0
    if rows_with.size:
        cell_rows, _ = np.nonzero(boxable)
        levels, inverse = np.unique(box_h[boxable], return_inverse=True)
        # the rows each level occupies: its rectangles only need those (the masks of a 7M-cell playground are dear)
        first_row = np.full(levels.size, n_rows, dtype=np.int64)
        last_row = np.full(levels.size, -1, dtype=np.int64)
        np.minimum.at(first_row, inverse, cell_rows)
        np.maximum.at(last_row, inverse, cell_rows)
        for k, level in enumerate(levels.tolist()):
            ra, rb = int(first_row[k]), int(last_row[k]) + 1
            band = box_h[ra:rb]
            needed = boxable[ra:rb] & (band == level)
            allowed = boxable[ra:rb] & (band >= level)
            for r0, r1, c0, c1, _ in _rectangles_from_keys(np.zeros(band.shape, np.int64), allowed, (0, rb - ra),
                                                           needed):
                r0, r1 = r0 + ra, r1 + ra
                top = level * _QUANTUM_M
                pos.append((x0 + (c0 + c1) * res / 2.0, y0 + (r0 + r1) * res / 2.0, (top + bottom) / 2.0))
                half.append(((c1 - c0) * res / 2.0, (r1 - r0) * res / 2.0, (top - bottom) / 2.0))
                quat.append((1.0, 0.0, 0.0, 0.0))
                n_flat += 1

    # ramps: one tilted box per rectangle of cells sharing one plane (same run start, end and slope)
    ramp = ramp & ~in_hfield
    n_ramp = 0
    if ramp.any():
        # key: the slope; the run's start height is implied by (start column, row above's start height) because
        # runs only merge across rows when the cells are constant along y, which xramp guarantees
        rows = np.flatnonzero(ramp.any(axis=1))
        # a run of one plane breaks where the slope changes beyond rounding; its key is the slope at its first cell
        starts = ~ramp.copy()
        starts[:, 1:] |= ~same_next[:, :-1]
        starts[:, 0] = True
        first = np.maximum.accumulate(np.where(starts, np.arange(n_cols)[None, :], 0), axis=1)
        run_key = np.take_along_axis(gx, first, axis=1)
        for r0, r1, c0, c1, _ in _rectangles_from_keys(run_key, ramp, (int(rows[0]), int(rows[-1]) + 1)):
            z_start = q[r0, c0] * _QUANTUM_M
            g = (q[r0, c1] - q[r0, c0]) * _QUANTUM_M / ((c1 - c0) * res)
            length_x = (c1 - c0) * res
            a = math.atan(g)
            top_mid = np.array([x0 + (c0 + c1) * res / 2.0, y0 + (r0 + r1) * res / 2.0, z_start + g * length_x / 2.0])
            # thick enough that its lower edge reaches the bottom of the flat boxes
            thickness = max(top_mid[2] - abs(g) * length_x / 2.0 - bottom, base_depth_m)
            normal = np.array([-math.sin(a), 0.0, math.cos(a)])
            pos.append(tuple(top_mid - normal * thickness / 2.0))
            half.append((length_x / 2.0 * math.sqrt(1.0 + g * g), (r1 - r0) * res / 2.0, thickness / 2.0))
            # rotation about y by -a takes the box's x axis onto (cos a, 0, sin a)
            quat.append((math.cos(a / 2.0), 0.0, -math.sin(a / 2.0), 0.0))
            n_ramp += 1

    def array(rows: list, width: int) -> np.ndarray:
        return np.array(rows, dtype=np.float64).reshape(-1, width)

    return CollisionPlan(array(pos, 3), array(half, 3), array(quat, 4), n_flat, n_ramp, tuple(hfields),
                         tuple(strides))


def add_terrain_geoms(spec: Any, field: Any, name: str = "terrain", base_depth_m: float = 0.1,
                      max_boxes: int = MAX_BOXES) -> list[Any]:
    """Add the CollisionPlan of `field` to a mujoco.MjSpec as world geoms, the first one named `name`; hfield assets
    `name`_hf<i>. Returns the geoms (MjsGeom) for the caller to set friction, contype/conaffinity, material."""
    import mujoco

    plan = plan_collision(field, base_depth_m, max_boxes)
    # world geoms, not a static body of their own: MuJoCo pairs the world with every body without its SAP pass, which
    # loops over the geoms of every other body (measured 345 vs 43 us per step with 14.6k boxes)
    body = spec.worldbody
    geoms = []
    for i, sub in enumerate(plan.hfields):
        params = sub.to_mjcf_params(base_depth_m)
        asset = f"{name}_hf{i}"
        spec.add_hfield(name=asset, size=list(params.size), nrow=params.nrow, ncol=params.ncol,
                        userdata=params.data.tolist())
        geoms.append(body.add_geom(type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=asset, pos=list(params.geom_pos)))
    for p, h, qw in zip(plan.box_pos, plan.box_half, plan.box_quat):
        geoms.append(body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=h.tolist(), pos=p.tolist(), quat=qw.tolist()))
    if not geoms:
        raise AssertionError("a HeightField has at least one cell, so the plan has at least one geom")
    geoms[0].name = name
    return geoms
