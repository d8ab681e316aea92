"""Headless video of a simulated run: PyBullet's TinyRenderer, a camera that follows the robot, a GIF file.

For a person without a display: ``stoch-pi run --backend sim --gait trot --seconds 10 --record trot.gif``.
Needs Pillow (it comes with matplotlib, the ``analysis`` extra). Each frame is captioned with the time, the
ground-truth forward speed and, when the run gives one (``label``: the gait and mode), what the robot is doing.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import pybullet as pb

from stoch_pi.errors import InputError


class GifRecorder:
    def __init__(self, backend, path: str | Path, fps: float = 25.0, size: tuple[int, int] = (400, 300)):
        try:
            from PIL import Image
        except ImportError:
            raise InputError(
                "--record needs Pillow, with stoch-pi-sim's analysis extra (in a checkout: pip install "
                "-e './sim_backend[analysis]')"
            ) from None
        from PIL import ImageDraw

        self._image, self._draw = Image, ImageDraw
        self.label: Callable[[], str] | None = None  # what the robot is doing, for the caption
        self.path = Path(path)
        if self.path.suffix.lower() != ".gif":
            raise InputError(f"--record: only .gif is supported, got {self.path.name}")
        self.backend = backend
        self.every = max(1, round(backend.rate_hz / fps))
        self.size = size
        self.frames: list = []
        self._ticks = 0
        self._projection = pb.computeProjectionMatrixFOV(fov=50, aspect=size[0] / size[1], nearVal=0.05, farVal=10)

    def tick(self) -> None:
        self._ticks += 1
        if self._ticks % self.every:
            return
        c = self.backend.client
        pos, orn = pb.getBasePositionAndOrientation(self.backend.body, physicsClientId=c)
        view = pb.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[pos[0], pos[1], 0.15], distance=1.0, yaw=40, pitch=-22, roll=0, upAxisIndex=2
        )
        w, h = self.size
        _, _, rgba, _, _ = pb.getCameraImage(
            w, h, view, self._projection, renderer=pb.ER_TINY_RENDERER, physicsClientId=c
        )
        frame = self._image.frombytes("RGBA", (w, h), bytes(rgba)).convert("RGB")
        self._caption(frame, orn, c)
        self.frames.append(frame)

    def _caption(self, frame, orientation, client) -> None:
        vel, _ = pb.getBaseVelocity(self.backend.body, physicsClientId=client)
        yaw = pb.getEulerFromQuaternion(orientation)[2]
        forward = vel[0] * math.cos(yaw) + vel[1] * math.sin(yaw)
        text = f"{self._ticks / self.backend.rate_hz:5.1f} s   {forward:+.2f} m/s"
        if self.label is not None:
            text += f"   {self.label()}"
        draw = self._draw.Draw(frame)
        draw.rectangle((0, 0, frame.width, 16), fill=(255, 255, 255))
        draw.text((5, 2), text, fill=(0, 0, 0))

    def save(self) -> Path | None:
        if not self.frames:
            return None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        duration_ms = round(1000 * self.every / self.backend.rate_hz)
        self.frames[0].save(
            self.path, save_all=True, append_images=self.frames[1:], duration=duration_ms, loop=0, optimize=True
        )
        return self.path
