"""Rendering with pygame: map, reference path, driven trail, ego footprint, movers, lidar rays and
debug rollouts.

``rgb_array`` draws onto an off-screen surface and returns ``uint8 (H, W, 3)``; ``human`` opens a
window (``SDL_VIDEODRIVER=dummy`` makes it headless) and paces it at ``metadata["render_fps"]``.
The map's row 0 is at the top of the image, as in the printed Moving AI files.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from bjadwa_env.core.traffic import DISC
from planners.geometry import box_corners

#: longest image side in pixels
TARGET_PIXELS = 600
COLOURS = {
    "free": (245, 245, 240), "blocked": (60, 60, 70), "path": (40, 120, 220), "goal": (30, 170, 60),
    "ego": (220, 60, 50), "mover": (240, 160, 30), "lidar": (250, 200, 200), "rollout": (150, 100, 200),
    "trail": (200, 90, 90),
}


class Renderer:
    """Draws a :class:`bjadwa_env.envs.base.BjadwaEnv` frame from its public read-only interface:
    ``env.view`` (:class:`~bjadwa_env.core.view.EnvView`: ego state, goal, reference path, lidar,
    movers, grid), ``env.trail``, ``env.debug_rollouts``, ``env.elapsed_time``, ``env.config``
    and ``env.vehicle``."""

    def __init__(self, mode: str, fps: int):
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        self.pg = pygame
        self.mode = mode
        self.fps = fps
        self.window = None
        self.clock = None
        self._background = None
        self._grid = None

    def _setup(self, env: Any) -> None:
        pg = self.pg
        grid = env.view.grid
        w, h = grid.extent
        self.scale = TARGET_PIXELS / max(w, h)
        self.size = (max(1, int(round(w * self.scale))), max(1, int(round(h * self.scale))))
        rgb = np.where(grid.blocked[..., None], COLOURS["blocked"], COLOURS["free"]).astype(np.uint8)
        small = pg.surfarray.make_surface(np.ascontiguousarray(rgb.transpose(1, 0, 2)))
        self._background = pg.transform.scale(small, self.size)
        self._grid = grid
        if self.mode == "human" and self.window is None:
            pg.display.init()  # display only: pg.init() would open the audio device too
            self.window = pg.display.set_mode(self.size)
            pg.display.set_caption(type(env).__name__)
            self.clock = pg.time.Clock()

    def _px(self, pts: np.ndarray) -> list[list[float]]:
        return (np.asarray(pts, dtype=np.float64).reshape(-1, 2) * self.scale).tolist()

    def draw(self, env: Any) -> np.ndarray | None:
        pg = self.pg
        view = env.view
        if self._grid is not view.grid:
            self._setup(env)
        canvas = self._background.copy()
        path = view.reference_path
        if len(path) >= 2:
            pg.draw.lines(canvas, COLOURS["path"], False, self._px(path), 2)
        trail = env.trail
        if len(trail) >= 2:
            pg.draw.lines(canvas, COLOURS["trail"], False, self._px(trail), 2)
        gx, gy = view.goal
        pg.draw.circle(canvas, COLOURS["goal"], self._px([gx, gy])[0],
                       max(3, int(env.config.goal_tolerance * self.scale)), 2)
        st = view.ego_state
        lidar = view.lidar
        n = len(lidar)
        if n:
            ang = st[2] + 2.0 * np.pi * np.arange(n) / n
            ends = np.stack([st[0] + lidar * np.cos(ang), st[1] + lidar * np.sin(ang)], axis=1)
            origin = self._px(st[:2])[0]
            for p in self._px(ends):
                pg.draw.line(canvas, COLOURS["lidar"], origin, p, 1)
        rollouts = env.debug_rollouts
        if rollouts is not None:
            for traj in rollouts:
                if len(traj) >= 2:
                    pg.draw.lines(canvas, COLOURS["rollout"], False, self._px(traj), 1)
        t = view.traffic
        corners = np.empty((4, 2))
        for i in np.flatnonzero(t.active):
            if t.kind[i] == DISC:
                pg.draw.circle(canvas, COLOURS["mover"], self._px(t.pos[i])[0],
                               max(2, int(round(t.ext[i, 0] * self.scale))))
            else:
                box_corners(t.pos[i, 0], t.pos[i, 1], t.ang[i], t.ext[i, 0], t.ext[i, 1], corners)
                pg.draw.polygon(canvas, COLOURS["mover"], self._px(corners))
        box_corners(st[0], st[1], st[2], 0.5 * env.vehicle.length, 0.5 * env.vehicle.width, corners)
        pg.draw.polygon(canvas, COLOURS["ego"], self._px(corners))
        nose = self._px([st[0] + 0.5 * env.vehicle.length * np.cos(st[2]),
                         st[1] + 0.5 * env.vehicle.length * np.sin(st[2])])[0]
        pg.draw.line(canvas, (255, 255, 255), self._px(st[:2])[0], nose, 2)
        if self.mode == "human":
            pg.display.set_caption(f"{type(env).__name__}  t = {env.elapsed_time:5.1f} s  "
                                   f"v = {st[3]:4.2f} m/s  steer = {st[4]:+5.2f} rad")
            self.window.blit(canvas, (0, 0))
            pg.event.pump()
            pg.display.update()
            self.clock.tick(self.fps)
            return None
        w, h = canvas.get_size()
        return np.frombuffer(pg.image.tobytes(canvas, "RGB"), dtype=np.uint8).reshape(h, w, 3).copy()

    def close(self) -> None:
        if self.window is not None:
            self.pg.display.quit()
            self.window = None
