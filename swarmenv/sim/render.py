"""Top-down pygame rendering shared by all envs: headless ``rgb_array`` frames and a ``human`` window."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Circle", "Frame", "Polygon", "Renderer", "save_video"]

Colour = tuple[int, int, int]
BACKGROUND: Colour = (245, 245, 240)
WALL: Colour = (60, 60, 60)


@dataclass
class Circle:
    """A round body with a heading mark (a robot)."""

    xy: tuple[float, float]
    """Centre in world metres."""
    radius: float
    """Radius in metres."""
    angle: float
    """Heading in radians (drawn as a line from the centre)."""
    colour: Colour
    """Fill colour."""


@dataclass
class Polygon:
    """A filled polygon (a block)."""

    points: np.ndarray
    """Vertices ``[n, 2]`` in world metres."""
    colour: Colour
    """Fill colour."""
    outline: Colour = (30, 30, 30)
    """Edge colour."""


@dataclass
class Frame:
    """Everything to draw for one world at one instant."""

    width: float
    """Arena width in metres."""
    height: float
    """Arena height in metres."""
    polygons: list[Polygon] = field(default_factory=list)
    """Blocks and other polygons, drawn first."""
    circles: list[Circle] = field(default_factory=list)
    """Robots, drawn on top."""
    lines: list[tuple[tuple[float, float], tuple[float, float], Colour]] = field(
        default_factory=list)
    """Extra segments (connections, links)."""
    caption: str = ""
    """Text drawn in the top-left corner."""


class Renderer:
    """Draws :class:`Frame` objects with pygame, off screen or in a window."""

    def __init__(self, mode: str | None, size: int = 600, fps: int = 10) -> None:
        if mode not in (None, "human", "rgb_array"):
            raise ValueError(f"unknown render_mode {mode!r}; valid: None, 'human', 'rgb_array'")
        self.mode = mode
        self.size = size
        self.fps = fps
        self._window = None
        self._clock = None
        self._font = None

    def _pygame(self):
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        if not pygame.font.get_init():
            pygame.font.init()
        if self._font is None:
            self._font = pygame.font.Font(None, 20)
        return pygame

    def draw(self, frame: Frame) -> np.ndarray | None:
        """Draw a frame: an ``[H, W, 3]`` uint8 array in ``rgb_array`` mode, else None."""
        if self.mode is None:
            return None
        pg = self._pygame()
        scale = self.size / max(frame.width, frame.height)
        w, h = round(frame.width * scale), round(frame.height * scale)
        surf = pg.Surface((w, h))
        surf.fill(BACKGROUND)

        def px(p: Iterable[float]) -> tuple[int, int]:
            x, y = p
            return round(x * scale), round(h - y * scale)  # y up in the world

        for poly in frame.polygons:
            pts = [px(p) for p in poly.points]
            pg.draw.polygon(surf, poly.colour, pts)
            pg.draw.polygon(surf, poly.outline, pts, 1)
        for a, b, colour in frame.lines:
            pg.draw.line(surf, colour, px(a), px(b), 2)
        for c in frame.circles:
            centre = px(c.xy)
            radius = max(2, round(c.radius * scale))
            pg.draw.circle(surf, c.colour, centre, radius)
            pg.draw.circle(surf, (20, 20, 20), centre, radius, 1)
            tip = (c.xy[0] + c.radius * np.cos(c.angle), c.xy[1] + c.radius * np.sin(c.angle))
            pg.draw.line(surf, (20, 20, 20), centre, px(tip), 2)
        pg.draw.rect(surf, WALL, surf.get_rect(), 2)
        if frame.caption:
            surf.blit(self._font.render(frame.caption, True, (0, 0, 0)), (6, 6))
        if self.mode == "rgb_array":
            return np.ascontiguousarray(np.transpose(pg.surfarray.array3d(surf), (1, 0, 2)))
        if self._window is None:
            pg.display.init()
            self._window = pg.display.set_mode((w, h))
            self._clock = pg.time.Clock()
        pg.event.pump()
        self._window.blit(surf, (0, 0))
        pg.display.flip()
        self._clock.tick(self.fps)
        return None

    def close(self) -> None:
        """Close the window, if one was opened."""
        if self._window is not None:
            import pygame

            pygame.display.quit()
            self._window = None


def save_video(frames: Sequence[np.ndarray], path: str | Path, fps: int = 10) -> Path:
    """Write ``rgb_array`` frames to a GIF or MP4 (MP4 needs the ``render`` extra)."""
    import imageio.v3 as iio

    path = Path(path)
    if not frames:
        raise ValueError("no frames to save")
    suffix = path.suffix.lower()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{suffix}")
    if suffix == ".gif":
        iio.imwrite(tmp, np.stack(frames), duration=1000 / fps, loop=0)
    elif suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError as exc:
            raise RuntimeError("saving MP4 needs imageio-ffmpeg: pip install 'swarmenv[render]'"
                               ) from exc
        import imageio.v2 as iio2

        iio2.mimwrite(tmp, list(frames), fps=fps, format="FFMPEG")
    else:
        raise ValueError(f"unknown video format {suffix!r}; valid: .gif, .mp4")
    os.replace(tmp, path)
    return path
