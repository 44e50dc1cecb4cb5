"""The pymunk world: static rectangles, the movers and the ego as kinematic bodies, contacts, rays.

* Static obstacles: the blocked cells merged into few axis-aligned rectangles
  (:func:`bjadwa_env.core.geometry.merge_blocked_cells`) plus four walls around the map, all
  ``pymunk.Poly`` shapes on the space's static body (``collision_type`` :data:`STATIC`).
* Movers: one kinematic body each (a ``Circle`` or a box ``Poly``, ``collision_type``
  :data:`MOVING`), driven by :class:`bjadwa_env.core.traffic.Traffic`, which sets their velocities;
  ``Space.step(dt)`` integrates their positions.
* The ego: a kinematic body whose pose is set from the bicycle model each step (velocity 0 in
  pymunk, so the step does not move it again) — ``collision_type`` :data:`EGO`.

All bodies are written and read in one batch per step (``pymunk.batch``) instead of one
Python-level property access per body and field. Collisions are a shape query of the ego's
shape after the step (kinematic bodies do not generate arbiters with static shapes or with each
other, so callbacks would not see them); the overlapping shapes' ``collision_type`` tells static
from moving.
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as pb
from numba import njit

from bjadwa_env.core.geometry import merge_blocked_cells
from bjadwa_env.core.traffic import DISC, Traffic
from planners.geometry import wrap_angle
from planners.grid import GridMap

if not (hasattr(pb, "set_space_bodies") and hasattr(pb.Buffer, "set_float_buf")):   # pragma: no cover
    raise ImportError("bjadwa_env needs pymunk >= 7.4 (pymunk.batch.set_space_bodies), "
                      f"found {pymunk.version}")

STATIC, MOVING, EGO = 1, 2, 3
_CAT_STATIC, _CAT_MOVING, _CAT_EGO = 0b001, 0b010, 0b100
_SET_FIELDS = pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_GET_FIELDS = pb.BodyFields.POSITION
#: a ray filter that sees static and moving obstacles but not the ego
RAY_FILTER = pymunk.ShapeFilter(mask=_CAT_STATIC | _CAT_MOVING)


def static_rectangles(grid: GridMap) -> np.ndarray:
    """Axis-aligned rectangles ``(R, 4)`` ``(x0, y0, x1, y1)`` in metres: the merged blocked cells and
    four walls enclosing the map (one cell thick)."""
    r = grid.resolution
    cells = merge_blocked_cells(grid.blocked).astype(np.float64) * r
    w, h = grid.extent
    t = r
    walls = np.array([[-t, -t, w + t, 0.0], [-t, h, w + t, h + t], [-t, 0.0, 0.0, h], [w, 0.0, w + t, h]])
    return np.vstack([cells, walls])


class World:
    """A pymunk ``Space`` holding one scenario's static geometry, movers and ego."""

    def __init__(self, grid: GridMap, ego_length: float, ego_width: float, traffic: Traffic):
        self.grid = grid
        self.space = pymunk.Space()
        self.rects = static_rectangles(grid)
        for x0, y0, x1, y1 in self.rects:
            shape = pymunk.Poly(self.space.static_body, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
            shape.collision_type = STATIC
            shape.filter = pymunk.ShapeFilter(categories=_CAT_STATIC)
            self.space.add(shape)
        self.ego_body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.ego_shape = pymunk.Poly.create_box(self.ego_body, (ego_length, ego_width))
        self.ego_shape.collision_type = EGO
        self.ego_shape.filter = pymunk.ShapeFilter(categories=_CAT_EGO, mask=_CAT_STATIC | _CAT_MOVING)
        self.space.add(self.ego_body, self.ego_shape)
        self.mover_bodies: list[pymunk.Body] = []
        for i in range(len(traffic)):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = tuple(traffic.pos[i])
            if traffic.kind[i] == DISC:
                shape = pymunk.Circle(body, float(traffic.ext[i, 0]))
            else:
                size = (2 * float(traffic.ext[i, 0]), 2 * float(traffic.ext[i, 1]))
                shape = pymunk.Poly.create_box(body, size)
            shape.collision_type = MOVING
            shape.filter = pymunk.ShapeFilter(categories=_CAT_MOVING)
            self.space.add(body, shape)
            self.mover_bodies.append(body)
        self._kind = traffic.kind.copy()
        self._ext = traffic.ext.copy()
        self._index_bodies()

    def _index_bodies(self) -> None:
        """Map the batch API's native body order to our rows and make the batch buffers."""
        buf = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).tolist()
        row_of = {bid: k for k, bid in enumerate(ids)}
        self.n_rows = len(ids)
        self.ego_row = row_of[self.ego_body.id]
        self.mover_rows = np.array([row_of[b.id] for b in self.mover_bodies], dtype=np.int64)
        self._set_records = np.zeros(self.n_rows * 5)
        self._set_buf = pb.Buffer()
        self._set_buf.set_float_buf(self._set_records)
        self._get_buf = pb.Buffer()

    def __getstate__(self) -> dict:
        """Copies (``copy.deepcopy``, ``pickle``) carry the space and bodies (pymunk copies them);
        the batch buffers are cffi objects, rebuilt on the copy."""
        state = self.__dict__.copy()
        for key in ("_set_buf", "_get_buf", "_set_records"):
            state.pop(key)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._index_bodies()

    def matches(self, traffic: Traffic) -> bool:
        """True if ``traffic`` has the same pool of footprints as this world's bodies (reusable)."""
        return (len(traffic) == len(self._kind) and np.array_equal(traffic.kind, self._kind)
                and np.array_equal(traffic.ext, self._ext))

    def step(self, ego_state: np.ndarray, traffic: Traffic, dt: float) -> None:
        """Pose the ego, give the movers their velocities, advance pymunk by ``dt`` and read the
        movers' new positions back into ``traffic.pos``."""
        _fill_records(self._set_records, self.ego_row, ego_state, self.mover_rows, traffic.pos, traffic.vel,
                      traffic.ang)
        pb.set_space_bodies(self.space, _SET_FIELDS, self._set_buf)
        self.space.step(dt)
        self._get_buf.clear()
        pb.get_space_bodies(self.space, _GET_FIELDS, self._get_buf)
        got = np.frombuffer(self._get_buf.float_buf())
        _read_positions(got, self.mover_rows, traffic.active, traffic.pos)

    def advance(self, ego_from: np.ndarray, ego_to: np.ndarray, traffic: Traffic, dt: float,
                substeps: int) -> tuple[bool, bool]:
        """``substeps`` pymunk steps of ``dt / substeps``, the ego posed along its straight motion
        from ``ego_from`` to ``ego_to`` (the bicycle step moves it on a straight chord), contacts
        checked after each: a swept collision test for fast bodies. Returns what
        :meth:`ego_contacts` returns, accumulated."""
        hit_static = hit_moving = False
        pose = ego_to.copy()
        dphi = wrap_angle(ego_to[2] - ego_from[2])
        for k in range(1, substeps + 1):
            f = k / substeps
            pose[:2] = ego_from[:2] + f * (ego_to[:2] - ego_from[:2])
            pose[2] = ego_from[2] + f * dphi
            self.step(ego_to if k == substeps else pose, traffic, dt / substeps)
            if not (hit_static or hit_moving):
                hit_static, hit_moving = self.ego_contacts()
        return hit_static, hit_moving

    def sync(self, ego_state: np.ndarray, traffic: Traffic) -> None:
        """Pose every body without advancing time (at reset). Uses the body properties, which update
        the bodies' transforms at once (a batch write only takes effect for queries after a step)."""
        bodies = [self.ego_body, *self.mover_bodies]
        poses = [(ego_state[0], ego_state[1], ego_state[2])]
        poses += [(traffic.pos[i, 0], traffic.pos[i, 1], traffic.ang[i]) for i in range(len(traffic))]
        for body, (x, y, a) in zip(bodies, poses, strict=True):
            body.position = (float(x), float(y))
            body.angle = float(a)
            body.velocity = (0.0, 0.0)
            self.space.reindex_shapes_for_body(body)

    def ego_contacts(self) -> tuple[bool, bool]:
        """(touches a static obstacle, touches a mover), from a pymunk shape query of the ego."""
        hit_static = hit_moving = False
        for info in self.space.shape_query(self.ego_shape):
            ct = info.shape.collision_type
            if ct == STATIC:
                hit_static = True
            elif ct == MOVING:
                hit_moving = True
        return hit_static, hit_moving

    def lidar(self, x: float, y: float, phi: float, n: int, max_range: float, out: np.ndarray) -> None:
        """Lidar ranges by pymunk ``segment_query_first`` (the reference implementation)."""
        for k in range(n):
            a = phi + 2.0 * np.pi * k / n
            end = (x + max_range * np.cos(a), y + max_range * np.sin(a))
            hit = self.space.segment_query_first((x, y), end, 0.0, RAY_FILTER)
            out[k] = max_range if hit is None else hit.alpha * max_range


@njit(cache=True)
def _fill_records(rec, ego_row, ego, rows, pos, vel, ang):
    # record layout: angle, x, y, vx, vy (pymunk.batch order for ANGLE | POSITION | VELOCITY)
    b = 5 * ego_row
    rec[b] = ego[2]
    rec[b + 1] = ego[0]
    rec[b + 2] = ego[1]
    rec[b + 3] = 0.0
    rec[b + 4] = 0.0
    for i in range(rows.shape[0]):
        b = 5 * rows[i]
        rec[b] = ang[i]
        rec[b + 1] = pos[i, 0]
        rec[b + 2] = pos[i, 1]
        rec[b + 3] = vel[i, 0]
        rec[b + 4] = vel[i, 1]


@njit(cache=True)
def _read_positions(buf, rows, active, pos):
    for i in range(rows.shape[0]):
        if active[i]:
            pos[i, 0] = buf[2 * rows[i]]
            pos[i, 1] = buf[2 * rows[i] + 1]
