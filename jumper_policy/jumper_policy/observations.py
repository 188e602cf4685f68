"""The one observation builder, called by the trainer (N robots) and by the controller (N = 1).

Terms are small pure functions registered by name; each declares its width from the joint count or a heightmap
grid, the parameters it accepts, and which ObservationInputs field it reads. Per term: out = clip(scale * raw),
then stacked over `history` steps (oldest first) by ObservationHistory, then terms concatenated in contract order.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable, Mapping, Sequence

import numpy as np

from jumper_policy.contract import GridSpec, ObservationTerm


class ObservationConfigError(ValueError):
    """Observation terms that cannot be built (unknown names or parameters, wrong sizes, missing grids)."""


@dataclass(slots=True)  # not frozen: built every control tick, and a frozen __init__ costs several us
class ObservationInputs:
    """Raw state, batched over N robots; joint arrays in contract joint order; quaternion w, x, y, z.

    Fields a policy does not observe may stay None. Heightmaps hold terrain height minus base height (m).
    """

    base_ang_vel_b: np.ndarray | None = None  # (N, 3) rad/s
    base_quat_wxyz: np.ndarray | None = None  # (N, 4)
    base_lin_vel_b: np.ndarray | None = None  # (N, 3) m/s
    joint_pos: np.ndarray | None = None  # (N, J) rad
    joint_vel: np.ndarray | None = None  # (N, J) rad/s
    last_action: np.ndarray | None = None  # (N, J)
    velocity_command: np.ndarray | None = None  # (N, 3) vx m/s, vy m/s, wz rad/s
    goal_b: np.ndarray | None = None  # (N, 3) dx, dy in the yaw frame, distance (m)
    height_body: np.ndarray | None = None  # (N, rows*cols) m
    height_foot: np.ndarray | None = None  # (N, rows*cols) m

    @classmethod
    def single(cls, **arrays: np.ndarray | None) -> ObservationInputs:
        """One robot's state given as unbatched arrays; adds the batch axis (N = 1)."""
        return cls(**{k: (None if v is None else np.asarray(v)[None, ...]) for k, v in arrays.items()})


INPUT_FIELDS = tuple(f.name for f in fields(ObservationInputs))


@dataclass(frozen=True)
class TermContext:
    """What term sizes and values depend on besides the inputs."""

    n_joints: int
    default_joint_pos: np.ndarray | None = None  # (J,)
    grid_body: GridSpec | None = None
    grid_foot: GridSpec | None = None


@dataclass(frozen=True)
class TermDef:
    name: str
    input_field: str
    size: Callable[[TermContext], int | None]  # None: the context lacks what the term needs (e.g. its grid)
    compute: Callable[[np.ndarray, TermContext, Mapping[str, float]], np.ndarray]
    params: Mapping[str, float]  # accepted parameter names and their defaults
    needs: str = ""  # what a None size means, for the error message
    input_width: int | None = None  # width of the input array when it differs from the term's size


TERMS: dict[str, TermDef] = {}


def register_term(
    name: str,
    input_field: str,
    size: Callable[[TermContext], int | None],
    params: Mapping[str, float] | None = None,
    needs: str = "",
    input_width: int | None = None,
) -> Callable:
    if input_field not in INPUT_FIELDS:
        raise ValueError(f"term {name!r} reads unknown input {input_field!r}")

    def decorate(fn: Callable) -> Callable:
        if name in TERMS:
            raise ValueError(f"observation term {name!r} registered twice")
        TERMS[name] = TermDef(name, input_field, size, fn, dict(params or {}), needs, input_width)
        return fn

    return decorate


def _identity(x: np.ndarray, ctx: TermContext, params: Mapping[str, float]) -> np.ndarray:
    return x


for _name, _field, _size in (
    ("base_ang_vel", "base_ang_vel_b", 3),
    ("base_lin_vel", "base_lin_vel_b", 3),
    ("velocity_command", "velocity_command", 3),
):
    register_term(_name, _field, (lambda s: lambda ctx: s)(_size))(_identity)


@register_term("goal_command", "goal_b", lambda ctx: 3, params={"max_distance_m": 0.0})
def _goal_command(g: np.ndarray, ctx: TermContext, params: Mapping[str, float]) -> np.ndarray:
    """dx, dy (yaw frame), distance. max_distance_m > 0: a goal further away is seen at that distance along its
    direction, a point ahead that moves with the robot until the goal itself is nearer. A goal policy trained on
    goals at most about that far; further ones (an operator's /goal_pose) are then in what it knows: the stage-3
    policy of iteration 10604, trained on 8 m, held a goal 12 m away in 8 % of the episodes, and 77 % with the goal
    seen at 8.5 m (eval, T5 level 5, 100 episodes)."""
    limit = params["max_distance_m"]
    if limit <= 0.0:
        return g
    return g * np.minimum(1.0, limit / np.maximum(g[:, 2:3], 1e-9))

register_term("joint_vel", "joint_vel", lambda ctx: ctx.n_joints)(_identity)
register_term("last_action", "last_action", lambda ctx: ctx.n_joints)(_identity)


@register_term("joint_pos_rel", "joint_pos", lambda ctx: ctx.n_joints)
def _joint_pos_rel(q: np.ndarray, ctx: TermContext, params: Mapping[str, float]) -> np.ndarray:
    return q - ctx.default_joint_pos


def projected_gravity(quat_wxyz: np.ndarray) -> np.ndarray:
    """World gravity direction (0, 0, -1) in the base frame: -R(q)^T e_z = minus the third row of R(q)."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    g = np.empty(q.shape[:-1] + (3,))
    g[..., 0] = 2.0 * (w * y - x * z)
    g[..., 1] = -2.0 * (y * z + w * x)
    g[..., 2] = 2.0 * (x * x + y * y) - 1.0
    return g


def projected_gravity_one(quat_wxyz) -> tuple[float, float, float]:
    """projected_gravity for one quaternion in plain floats (the per-tick safety check; no array overhead)."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return 2.0 * (w * y - x * z), -2.0 * (y * z + w * x), 2.0 * (x * x + y * y) - 1.0


@register_term("projected_gravity", "base_quat_wxyz", lambda ctx: 3, input_width=4)
def _projected_gravity(q: np.ndarray, ctx: TermContext, params: Mapping[str, float]) -> np.ndarray:
    if q.shape[0] == 1:  # the controller: the same double-precision operations in plain floats, without ~10 array ops
        return (projected_gravity_one(q[0]),)
    return projected_gravity(q)


def _height(v: np.ndarray, ctx: TermContext, params: Mapping[str, float]) -> np.ndarray:
    # v = terrain - base (m); IsaacLab's scan is base - terrain - offset = (-offset) - v, clipped by the term's clip.
    return np.subtract(-params["offset_m"], v)


register_term(
    "height_body",
    "height_body",
    lambda ctx: None if ctx.grid_body is None else ctx.grid_body.n_points,
    params={"offset_m": 0.5},
    needs="height_grid_body",
)(_height)
register_term(
    "height_foot",
    "height_foot",
    lambda ctx: None if ctx.grid_foot is None else ctx.grid_foot.n_points,
    params={"offset_m": 0.5},
    needs="height_grid_foot",
)(_height)


def check_terms(
    terms: Sequence[ObservationTerm],
    n_joints: int,
    grid_body: GridSpec | None = None,
    grid_foot: GridSpec | None = None,
) -> list[str]:
    """Every problem with an ordered term list: unknown names, unknown parameters, sizes, missing grids."""
    ctx = TermContext(n_joints=n_joints, grid_body=grid_body, grid_foot=grid_foot)
    problems = []
    seen = set()
    for t in terms:
        if t.name in seen:
            problems.append(f"observation term {t.name!r} appears twice")
        seen.add(t.name)
        d = TERMS.get(t.name)
        if d is None:
            problems.append(f"unknown observation term {t.name!r} (allowed: {sorted(TERMS)})")
            continue
        bad = sorted(set(dict(t.params)) - set(d.params))
        if bad:
            problems.append(f"observation term {t.name!r}: unknown params {bad} (allowed: {sorted(d.params)})")
        size = d.size(ctx)
        if size is None:
            problems.append(f"observation term {t.name!r} needs {d.needs}, which is not set")
        elif size != t.size:
            problems.append(f"observation term {t.name!r}: size {t.size} declared, {size} expected")
    return problems


@dataclass(frozen=True)
class _Resolved:
    term: ObservationTerm
    definition: TermDef
    params: Mapping[str, float]


class ObservationHistory:
    """Per-term ring buffers (N, history, size) so both sides stack past terms identically.

    A robot whose history was reset (and every robot at the start) has its whole buffer filled with its first new
    value, so a fresh episode never sees another episode's past (IsaacLab's behaviour).
    """

    def __init__(self, terms: Sequence[ObservationTerm], n_envs: int) -> None:
        self._terms = tuple(terms)
        self.n_envs = int(n_envs)
        self._buffers = [np.zeros((self.n_envs, t.history, t.size), np.float32) for t in self._terms]
        self._head = 0  # slot the next push writes; shared by all terms since they are pushed together
        self._fresh = np.ones(self.n_envs, dtype=bool)
        self._max_history = max((t.history for t in self._terms), default=1)

    def reset(self, env_ids: np.ndarray | Sequence[int] | None = None) -> None:
        if env_ids is None:
            self._fresh[:] = True
        else:
            self._fresh[np.asarray(env_ids)] = True

    def push(self, values: Sequence[np.ndarray]) -> list[np.ndarray]:
        """Store one step of scaled, clipped term values; returns each term's (N, history*size), oldest first."""
        if len(values) != len(self._terms):
            raise ValueError(f"history holds {len(self._terms)} terms, got {len(values)} values")
        out = []
        fresh = self._fresh if self._fresh.any() else None
        for t, buf, v in zip(self._terms, self._buffers, values):
            if v.shape != (self.n_envs, t.size):
                raise ValueError(f"term {t.name!r}: history expects {(self.n_envs, t.size)}, got {v.shape}")
            h = t.history
            slot = self._head % h
            buf[:, slot] = v
            if fresh is not None:
                buf[fresh] = v[fresh][:, None, :]
            # oldest first: the slot after the newest, wrapping around
            order = (np.arange(1, h + 1) + slot) % h
            out.append(buf[:, order].reshape(self.n_envs, h * t.size))
        self._head += 1
        self._fresh[:] = False
        return out


class ObservationBuilder:
    """Ordered terms resolved once (names, parameters, sizes checked at construction), then built every step."""

    def __init__(
        self,
        terms: Sequence[ObservationTerm],
        default_joint_pos: Sequence[float] | np.ndarray,
        grid_body: GridSpec | None = None,
        grid_foot: GridSpec | None = None,
    ) -> None:
        default = np.asarray(default_joint_pos, dtype=np.float64).reshape(-1)
        problems = check_terms(terms, default.size, grid_body, grid_foot)
        if problems:
            raise ObservationConfigError("; ".join(problems))
        self.terms = tuple(terms)
        self.ctx = TermContext(n_joints=default.size, default_joint_pos=default, grid_body=grid_body, grid_foot=grid_foot)
        self._resolved = tuple(
            _Resolved(t, TERMS[t.name], {**TERMS[t.name].params, **dict(t.params)}) for t in self.terms
        )
        self.obs_dim = sum(t.dim for t in self.terms)
        self.needs_history = any(t.history > 1 for t in self.terms)
        # per-term constants of the no-history path, resolved once; the same float32 operations as _scale_clip
        plan, col = [], 0
        for r in self._resolved:
            plan.append((
                r.definition.input_field, r.definition.input_width or r.term.size, r.definition.compute, r.params,
                col, col + r.term.size, None if r.term.scale == 1.0 else np.float32(r.term.scale),
                None if r.term.clip is None else np.float32(r.term.clip), r,
            ))
            col += r.term.size
        self._plan = tuple(plan)
        # ... and the same scale and clip as whole-row vectors, applied once after every term is written: per
        # element the same float32 multiply, minimum and maximum as term by term (x * 1 and min(x, inf) are exact),
        # three numpy calls per tick instead of up to three per term
        scale = np.concatenate([np.full(t.size, t.scale, np.float32) for t in self.terms]) if self.terms else None
        self._scale_row = None if scale is None or np.all(scale == 1.0) else scale
        clip = np.concatenate([np.full(t.size, np.inf if t.clip is None else t.clip, np.float32) for t in self.terms]) \
            if self.terms else None
        self._clip_row = None if clip is None or np.all(np.isinf(clip)) else clip
        self._neg_clip_row = None if self._clip_row is None else -self._clip_row

    @classmethod
    def from_contract(cls, contract) -> ObservationBuilder:
        return cls(contract.observation_terms, contract.default_joint_pos, contract.height_grid_body, contract.height_grid_foot)

    def make_history(self, n_envs: int) -> ObservationHistory:
        return ObservationHistory(self.terms, n_envs)

    def _raw(self, r: _Resolved, inputs: ObservationInputs, n: int | None) -> np.ndarray:
        raw = getattr(inputs, r.definition.input_field)
        if raw is None:
            raise ValueError(f"observation term {r.term.name!r} needs inputs.{r.definition.input_field}, got None")
        if type(raw) is not np.ndarray:
            raw = np.asarray(raw)
        width = r.definition.input_width or r.term.size
        if raw.ndim != 2 or raw.shape[1] != width or (n is not None and raw.shape[0] != n):
            raise ValueError(
                f"observation term {r.term.name!r}: inputs.{r.definition.input_field} has shape {raw.shape}, "
                f"expected ({'N' if n is None else n}, {width})"
            )
        return raw

    @staticmethod
    def _scale_clip(r: _Resolved, v: np.ndarray) -> None:
        """In place on a float32 array (both build paths do exactly these operations, so they agree bit for bit)."""
        if r.term.scale != 1.0:
            np.multiply(v, np.float32(r.term.scale), out=v)
        if r.term.clip is not None:
            c = np.float32(r.term.clip)
            np.minimum(v, c, out=v)  # ufuncs with out=: np.clip's wrapper costs several us per call
            np.maximum(v, -c, out=v)

    def term_values(self, inputs: ObservationInputs) -> list[np.ndarray]:
        """Each term's current scaled, clipped value, (N, size) float32."""
        values = []
        n = None
        for r in self._resolved:
            raw = self._raw(r, inputs, n)
            n = raw.shape[0]
            v = np.asarray(r.definition.compute(raw, self.ctx, r.params), dtype=np.float32).copy()
            self._scale_clip(r, v)
            values.append(v)
        return values

    def build(
        self, inputs: ObservationInputs, history: ObservationHistory | None = None, out: np.ndarray | None = None
    ) -> np.ndarray:
        """The observation, (N, obs_dim) float32. Terms with history > 1 need the caller's ObservationHistory.

        out: an (N, obs_dim) float32 array to write into (the policy runner's bound input buffer).
        """
        if self.needs_history:
            if history is None:
                raise ValueError("some observation terms have history > 1: pass an ObservationHistory")
            obs = np.concatenate(history.push(self.term_values(inputs)), axis=1)
            if out is None:
                return obs
            out[...] = obs
            return out
        # no history to keep: write every term straight into its columns (the controller's per-tick path)
        n = None if out is None else out.shape[0]
        ctx = self.ctx
        for field_name, width, compute, params, start, stop, scale, clip, r in self._plan:
            raw = getattr(inputs, field_name)
            if type(raw) is not np.ndarray or raw.ndim != 2 or raw.shape[1] != width or (n is not None and raw.shape[0] != n):
                raw = self._raw(r, inputs, n)  # converts, or raises naming the field
            if out is None:
                n = raw.shape[0]
                out = np.empty((n, self.obs_dim), dtype=np.float32)
            out[:, start:stop] = compute(raw, ctx, params)
        if self._scale_row is not None:
            np.multiply(out, self._scale_row, out=out)
        if self._clip_row is not None:
            np.minimum(out, self._clip_row, out=out)
            np.maximum(out, self._neg_clip_row, out=out)
        return out


def build_observation(
    terms: Sequence[ObservationTerm],
    inputs: ObservationInputs,
    default_joint_pos: Sequence[float] | np.ndarray,
    history: ObservationHistory | None = None,
    grid_body: GridSpec | None = None,
    grid_foot: GridSpec | None = None,
) -> np.ndarray:
    """One-shot form of ObservationBuilder(...).build(...); loops should keep a builder instead."""
    return ObservationBuilder(terms, default_joint_pos, grid_body, grid_foot).build(inputs, history)


class ActionMap:
    """q* = action_offset + action_scale * clip(action, +-action_clip), with the contract's arrays made once."""

    def __init__(self, contract) -> None:
        self.offset = np.asarray(contract.action_offset, dtype=np.float64)
        self.scale = np.asarray(contract.action_scale, dtype=np.float64)
        self.clip = float(contract.action_clip)

    def __call__(self, action: np.ndarray) -> np.ndarray:
        a = np.minimum(np.maximum(np.asarray(action, dtype=np.float64), -self.clip), self.clip)
        return self.offset + self.scale * a


def action_to_joint_targets(contract, action: np.ndarray) -> np.ndarray:
    """q* = action_offset + action_scale * clip(action, +-action_clip); (J,) or (N, J). Loops keep an ActionMap."""
    return ActionMap(contract)(action)
