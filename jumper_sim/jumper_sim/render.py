"""Offscreen video of a simulation (MuJoCo's Renderer), written as an animated GIF or WebP with Pillow.

Headless rendering needs a GL backend: MUJOCO_GL=egl (Mesa's libEGL, present on this project's machines) or
MUJOCO_GL=osmesa (Debian's libosmesa6, absent here). MuJoCo reads MUJOCO_GL once, when `import mujoco` runs, so it
must be in the environment before that (sim_node sets it to egl when there is no DISPLAY, before importing MuJoCo).
MP4 would need an FFmpeg encoder, which the project does not install: ask for .gif or .webp.
"""

from __future__ import annotations

import os
import pathlib

import mujoco
import numpy as np

FORMATS = (".gif", ".webp")


class RenderError(RuntimeError):
    """Offscreen rendering is unavailable or the output path is unusable; the message says which."""


class VideoRecorder:
    """Frames at `fps` of sim time from a tracking camera, written to `path` on close().

    The GL context belongs to the thread that created the recorder: create, capture and close in one thread. A
    capture with another model (a reset onto a new terrain) rebuilds the renderer for it; frames accumulate.
    """

    def __init__(self, model: mujoco.MjModel, path: str | pathlib.Path, fps: float = 25.0, width: int = 320,
                 height: int = 240, track_body: str = "base"):
        self.path = pathlib.Path(path)
        if self.path.suffix.lower() not in FORMATS:
            raise RenderError(f"video_path {str(self.path)!r}: format not supported; use one of {', '.join(FORMATS)}")
        if not self.path.parent.is_dir():
            raise RenderError(f"video_path {str(self.path)!r}: directory {self.path.parent} does not exist")
        if fps <= 0.0:
            raise RenderError(f"video fps must be > 0, got {fps}")
        self._size = (height, width)
        self._track_body = track_body
        self._model: mujoco.MjModel | None = None
        self._renderer: mujoco.Renderer | None = None
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self._use_model(model)
        self._camera.distance = 1.6
        self._camera.elevation = -20.0
        self._camera.azimuth = 135.0
        self.period_s = 1.0 / fps
        self.fps = fps
        self._next_s = 0.0
        self._frames: list[np.ndarray] = []

    def _use_model(self, model: mujoco.MjModel) -> None:
        if self._renderer is not None:
            self._renderer.close()
        try:
            self._renderer = mujoco.Renderer(model, *self._size)
        except Exception as exc:  # the GL backends raise assorted errors (ImportError, AttributeError, ...)
            raise RenderError(f"offscreen rendering unavailable with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: "
                              f"{exc} (set MUJOCO_GL=egl or osmesa before Python imports mujoco; egl needs "
                              f"libegl-mesa0, osmesa libosmesa6)") from exc
        self._model = model
        self._camera.trackbodyid = model.body(self._track_body).id

    def due(self, sim_time_s: float) -> bool:
        """Whether the next frame is due (check before building an MjData for maybe_capture)."""
        return sim_time_s + 1e-9 >= self._next_s

    def maybe_capture(self, model: mujoco.MjModel, data: mujoco.MjData, sim_time_s: float) -> bool:
        """Capture a frame when sim time reached the next frame time; returns whether it did."""
        if not self.due(sim_time_s):
            return False
        self._next_s = sim_time_s + self.period_s
        if model is not self._model:
            self._use_model(model)
        self._renderer.update_scene(data, self._camera)
        self._frames.append(self._renderer.render().copy())
        return True

    @property
    def n_frames(self) -> int:
        return len(self._frames)

    def close(self) -> pathlib.Path | None:
        """Write the file (None if no frame was captured) and free the GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if not self._frames:
            return None
        from PIL import Image

        images = [Image.fromarray(frame) for frame in self._frames]
        images[0].save(self.path, save_all=True, append_images=images[1:], duration=int(round(1000 / self.fps)),
                       loop=0)
        self._frames = []
        return self.path
