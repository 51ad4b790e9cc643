"""Headless rendering of a BatchSim world to RGB frames, and writing frames to a video file.

:class:`Renderer` draws one env of an :class:`irondog._native.BatchSim`: the terrain under and
around the robot (a world-fixed checkerboard sampled with ``sim.ground_heights``), the trunk, the
coxa, femur and tibia links as boxes and the foot spheres, posed from ``sim.link_poses``, with
the link sizes of the robot's config. It is a small software renderer: a pinhole camera that
follows the trunk, back-face culling, flat Lambert shading and the painter's algorithm, drawn with
Pillow (numpy and C only: no GPU, no display, no OpenGL). It is never called by the step path.
:func:`write_video` writes frames to ``.mp4`` (imageio-ffmpeg) or ``.gif`` (Pillow).
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from irondog.extras import extra_hint

with extra_hint("render", "irondog.render"):
    from PIL import Image, ImageDraw

from irondog._native import BatchSim, Robot
from irondog.errors import ArgumentError
from irondog.robot import default_robot

FloatArray = npt.NDArray[np.float64]
Frame = npt.NDArray[np.uint8]
GroundFn = Callable[[FloatArray], FloatArray]
"""Ground height (m) under each (x, y) row of a (K, 2) array: shape (K,)."""

SKY_TOP = (150, 190, 235)
SKY_BOTTOM = (215, 230, 245)
TERRAIN_LIGHT = (196, 196, 180)
TERRAIN_DARK = (150, 150, 136)
TRUNK_COLOR = (230, 120, 40)
HEAD_COLOR = (250, 215, 60)
COXA_COLOR = (70, 70, 80)
FEMUR_COLOR = (40, 90, 200)
TIBIA_COLOR = (90, 170, 230)
FOOT_COLOR = (25, 25, 25)

# Box corner signs and the six faces (corner indices, counter-clockwise seen from outside).
_CORNERS = np.array(
    [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64
)
_FACES = (
    ((4, 6, 7, 5), np.array([1.0, 0.0, 0.0])),
    ((0, 1, 3, 2), np.array([-1.0, 0.0, 0.0])),
    ((2, 3, 7, 6), np.array([0.0, 1.0, 0.0])),
    ((0, 4, 5, 1), np.array([0.0, -1.0, 0.0])),
    ((1, 5, 7, 3), np.array([0.0, 0.0, 1.0])),
    ((0, 2, 6, 4), np.array([0.0, 0.0, -1.0])),
)
_NEAR = 0.02


def quat_to_matrix(wxyz: npt.ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) of a unit quaternion ``[w, x, y, z]`` (normalized here)."""
    q = np.asarray(wxyz, dtype=np.float64)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class LinkSizes:
    """The drawn link dimensions (m), read from a robot config."""

    trunk: tuple[float, float, float]
    coxa: tuple[float, float, float]
    femur: tuple[float, float, float]
    tibia: tuple[float, float, float]
    foot_radius: float

    @staticmethod
    def from_robot(robot: Robot) -> LinkSizes:
        """Sizes from ``robot.config_toml()``: trunk length/width/height, coxa size, femur and
        tibia width/thickness/length, and the foot radius."""
        c: dict[str, Any] = tomllib.loads(robot.config_toml())
        t, f, b = c["trunk"], c["femur"], c["tibia"]
        cx = [float(v) for v in c["coxa"]["size"]]
        return LinkSizes(
            trunk=(float(t["length"]), float(t["width"]), float(t["height"])),
            coxa=(cx[0], cx[1], cx[2]),
            femur=(float(f["width"]), float(f["thickness"]), float(f["length"])),
            tibia=(float(b["width"]), float(b["thickness"]), float(b["length"])),
            foot_radius=float(c["legs"]["foot_radius"]),
        )


class Renderer:
    """Draws one env of a :class:`~irondog._native.BatchSim` into an (H, W, 3) uint8 frame.

    The camera looks at the trunk from ``distance`` (m) at ``azimuth`` (rad, about +z from the
    world +x axis) and ``elevation`` (rad above the horizon), with a vertical field of view
    ``fov`` (rad); it follows the trunk's position, not its orientation. The terrain is drawn
    over ``±terrain_extent`` m around the trunk in ``terrain_cell`` m squares fixed to the world,
    so motion over flat ground shows. ``robot`` gives the link sizes (default: the shipped model).
    """

    def __init__(
        self,
        width: int = 480,
        height: int = 360,
        *,
        distance: float = 0.9,
        azimuth: float = -1.0,
        elevation: float = 0.42,
        fov: float = 0.8,
        terrain_extent: float = 2.4,
        terrain_cell: float = 0.12,
        robot: Robot | None = None,
    ) -> None:
        for name, v, lo, hi in (("width", width, 16, 4096), ("height", height, 16, 4096)):
            if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
                raise ArgumentError(f"{name}: expected an int in [{lo}, {hi}], got {v!r}")
        checks = (
            ("distance", distance, 0.05, 100.0),
            ("elevation", elevation, -1.5, 1.5),
            ("fov", fov, 0.05, 3.0),
            ("terrain_extent", terrain_extent, 0.05, 50.0),
            ("terrain_cell", terrain_cell, 0.005, 10.0),
            ("azimuth", azimuth, -1e3, 1e3),
        )
        for key, x, xlo, xhi in checks:
            if not isinstance(x, int | float) or not (xlo <= float(x) <= xhi):
                raise ArgumentError(f"{key}: expected a number in [{xlo}, {xhi}], got {x!r}")
        if terrain_extent / terrain_cell > 200:
            raise ArgumentError(
                "terrain_cell: expected at most 200 cells per terrain_extent, "
                f"got {terrain_extent / terrain_cell:.0f}"
            )
        self.width = width
        self.height = height
        self.distance = float(distance)
        self.azimuth = float(azimuth)
        self.elevation = float(elevation)
        self.fov = float(fov)
        self.terrain_extent = float(terrain_extent)
        self.terrain_cell = float(terrain_cell)
        self.sizes = LinkSizes.from_robot(robot or default_robot())
        self._light = np.array([0.35, 0.25, 0.9]) / np.linalg.norm([0.35, 0.25, 0.9])
        self._sky = self._sky_image()
        self._eye = np.zeros(3)
        self._basis = np.eye(3)

    # --- camera ---------------------------------------------------------------------------
    def look_at(self, target: npt.ArrayLike) -> None:
        """Point the camera at ``target`` (world, m) from the configured direction."""
        tgt = np.asarray(target, dtype=np.float64)
        ce = math.cos(self.elevation)
        d = np.array(
            [ce * math.cos(self.azimuth), ce * math.sin(self.azimuth), math.sin(self.elevation)]
        )
        self._eye = tgt + self.distance * d
        fwd = -d
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        self._basis = np.stack([right, up, fwd])

    def project(self, points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Pixel coordinates (..., 2) (column, row) and depth (...) (m) of world ``points``
        (..., 3) for the current camera."""
        p = np.asarray(points, dtype=np.float64)
        c = (p - self._eye) @ self._basis.T
        depth = c[..., 2]
        f = 0.5 * self.height / math.tan(0.5 * self.fov)
        z = np.maximum(depth, _NEAR)
        px = np.stack(
            [0.5 * self.width + f * c[..., 0] / z, 0.5 * self.height - f * c[..., 1] / z],
            axis=-1,
        )
        return px, depth

    # --- drawing --------------------------------------------------------------------------
    def render(self, sim: BatchSim, index: int = 0) -> Frame:
        """The frame (H, W, 3) uint8 of env ``index`` of ``sim``, the camera on its trunk."""
        poses = sim.link_poses(index)

        def ground(xy: FloatArray) -> FloatArray:
            return sim.ground_heights(index, xy)

        return self.render_poses(poses, ground)

    def render_poses(
        self,
        link_poses: npt.ArrayLike | None,
        ground: GroundFn,
        target: npt.ArrayLike | None = None,
    ) -> Frame:
        """The frame for 13 link poses (13, 7) ``[x, y, z, qw, qx, qy, qz]`` (the
        ``BatchSim.link_poses`` layout: trunk, then coxa, femur, tibia per leg) over the terrain
        ``ground``, the camera aimed at ``target`` (world, m; default: the trunk's position).
        ``link_poses=None`` draws the terrain alone (default target: 0.2 m above the origin)."""
        aim = None if target is None else np.asarray(target, dtype=np.float64)
        if aim is not None:
            if aim.shape != (3,) or not np.all(np.isfinite(aim)):
                raise ArgumentError(f"target: expected a finite (3,) point, got {aim!r}")
        if link_poses is None:
            poses = None
            default_target = np.array([0.0, 0.0, 0.2])
        else:
            poses = np.asarray(link_poses, dtype=np.float64)
            if poses.shape != (13, 7) or not np.all(np.isfinite(poses)):
                raise ArgumentError(
                    f"link_poses: expected a finite (13, 7) array, got shape {poses.shape}"
                )
            default_target = poses[0, :3]
        centre = default_target if aim is None else aim
        self.look_at(centre)
        img = self._sky.copy()
        draw = ImageDraw.Draw(img)
        self._draw_terrain(draw, centre, ground)
        if poses is not None:
            self._draw_robot(draw, poses)
        return np.asarray(img, dtype=np.uint8)

    def _sky_image(self) -> Image.Image:
        t = np.linspace(0.0, 1.0, self.height)[:, None, None]
        top, bottom = np.array(SKY_TOP, dtype=np.float64), np.array(SKY_BOTTOM, dtype=np.float64)
        col = (1 - t) * top + t * bottom
        arr = np.broadcast_to(col, (self.height, self.width, 3)).astype(np.uint8)
        return Image.fromarray(np.ascontiguousarray(arr))

    def _shade(self, color: tuple[int, int, int], normal: FloatArray) -> tuple[int, int, int]:
        k = 0.45 + 0.55 * max(0.0, float(np.dot(normal, self._light)))
        return (int(color[0] * k), int(color[1] * k), int(color[2] * k))

    def _draw_terrain(
        self, draw: ImageDraw.ImageDraw, target: FloatArray, ground: GroundFn
    ) -> None:
        cell = self.terrain_cell
        n = math.ceil(self.terrain_extent / cell)
        i0 = math.floor(target[0] / cell) - n
        j0 = math.floor(target[1] / cell) - n
        ii = np.arange(i0, i0 + 2 * n + 1)
        jj = np.arange(j0, j0 + 2 * n + 1)
        gx, gy = np.meshgrid(ii * cell, jj * cell, indexing="ij")
        xy = np.stack([gx.ravel(), gy.ravel()], axis=1)
        h = np.asarray(ground(xy), dtype=np.float64).reshape(gx.shape)
        pts = np.stack([gx, gy, h], axis=-1)
        px, depth = self.project(pts)
        # Quads (a, b, c, d) over the grid; drop any with a corner behind the near plane.
        a, b = pts[:-1, :-1], pts[1:, :-1]
        c, d = pts[1:, 1:], pts[:-1, 1:]
        normal = np.cross(c - a, d - b)
        normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
        dq = np.stack([depth[:-1, :-1], depth[1:, :-1], depth[1:, 1:], depth[:-1, 1:]], axis=-1)
        ok = np.all(dq > _NEAR, axis=-1)
        order = np.argsort(-dq.mean(axis=-1), axis=None)
        ni = 2 * n
        checker = (ii[:-1, None] + jj[None, :-1]) % 2 == 0
        for flat in order:
            qi, qj = divmod(int(flat), ni)
            if not ok[qi, qj]:
                continue
            base = TERRAIN_LIGHT if checker[qi, qj] else TERRAIN_DARK
            col = self._shade(base, normal[qi, qj])
            quad = [
                tuple(px[qi, qj]),
                tuple(px[qi + 1, qj]),
                tuple(px[qi + 1, qj + 1]),
                tuple(px[qi, qj + 1]),
            ]
            draw.polygon([(float(u), float(v)) for u, v in quad], fill=col)

    def _robot_boxes(
        self, poses: FloatArray
    ) -> list[tuple[FloatArray, FloatArray, FloatArray, tuple[int, int, int], bool]]:
        """(centre, rotation, half sizes, colour, is_trunk) of every drawn box."""
        s = self.sizes
        boxes: list[tuple[FloatArray, FloatArray, FloatArray, tuple[int, int, int], bool]] = []
        r0 = quat_to_matrix(poses[0, 3:])
        boxes.append((poses[0, :3], r0, 0.5 * np.array(s.trunk), TRUNK_COLOR, True))
        for leg in range(4):
            coxa, femur, tibia = poses[1 + 3 * leg], poses[2 + 3 * leg], poses[3 + 3 * leg]
            rc = quat_to_matrix(coxa[3:])
            centre = 0.5 * (coxa[:3] + femur[:3])
            boxes.append((centre, rc, 0.5 * np.array(s.coxa), COXA_COLOR, False))
            rf = quat_to_matrix(femur[3:])
            w, t, length = s.femur
            half = 0.5 * np.array([w, t, length])
            boxes.append((femur[:3] + rf @ [0, 0, -length / 2], rf, half, FEMUR_COLOR, False))
            rt = quat_to_matrix(tibia[3:])
            w, t, length = s.tibia
            bar = length - 2.0 * s.foot_radius
            half = 0.5 * np.array([w, t, bar])
            boxes.append((tibia[:3] + rt @ [0, 0, -bar / 2], rt, half, TIBIA_COLOR, False))
        return boxes

    def _draw_robot(self, draw: ImageDraw.ImageDraw, poses: FloatArray) -> None:
        polys: list[tuple[float, list[tuple[float, float]], tuple[int, int, int]]] = []
        for centre, rot, half, color, is_trunk in self._robot_boxes(poses):
            corners = centre + (_CORNERS * half) @ rot.T
            px, depth = self.project(corners)
            if np.any(depth <= _NEAR):
                continue
            for idx, n_local in _FACES:
                n = rot @ n_local
                fc = corners[list(idx)].mean(axis=0)
                if float(np.dot(n, self._eye - fc)) <= 0.0:
                    continue
                base = HEAD_COLOR if is_trunk and n_local[0] > 0 else color
                pts = [(float(px[k, 0]), float(px[k, 1])) for k in idx]
                polys.append((float(depth[list(idx)].mean()), pts, self._shade(base, n)))
        feet: list[tuple[float, list[tuple[float, float]], tuple[int, int, int]]] = []
        f = 0.5 * self.height / math.tan(0.5 * self.fov)
        for leg in range(4):
            tibia = poses[3 + 3 * leg]
            p = tibia[:3] + quat_to_matrix(tibia[3:]) @ [0, 0, -self.sizes.tibia[2]]
            px, depth = self.project(p)
            if depth <= _NEAR:
                continue
            r = f * self.sizes.foot_radius / float(depth)
            u, v = float(px[0]), float(px[1])
            box = [(u - r, v - r), (u + r, v + r)]
            feet.append((float(depth), box, FOOT_COLOR))
        items = [(d, pts, col, False) for d, pts, col in polys]
        items += [(d, box, col, True) for d, box, col in feet]
        items.sort(key=lambda it: -it[0])
        for _, pts, col, is_foot in items:
            if is_foot:
                draw.ellipse(pts, fill=col)
            else:
                draw.polygon(pts, fill=col, outline=(0, 0, 0))


def check_writer(path: str | os.PathLike[str]) -> None:
    """Check, before any rendering, that :func:`write_video` can write ``path``: its suffix is
    ``.mp4`` or ``.gif`` and, for ``.mp4``, imageio-ffmpeg and its ffmpeg binary are installed.
    Raises :class:`irondog.ArgumentError` or :class:`irondog.extras.MissingExtraError`."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ArgumentError(f"path: expected a .mp4 or .gif file name, got {str(path)!r}")
    if suffix == ".mp4":
        with extra_hint("render", "writing an .mp4"):
            import imageio_ffmpeg  # type: ignore[import-untyped]
        try:
            imageio_ffmpeg.get_ffmpeg_exe()
        except RuntimeError as err:
            raise ArgumentError(
                f"path: expected a writer for {str(path)!r}, got no ffmpeg binary ({err}); "
                "reinstall imageio-ffmpeg or write a .gif"
            ) from err


def write_video(
    frames: Sequence[Frame] | Frame, path: str | os.PathLike[str], fps: int = 50
) -> Path:
    """Write RGB ``frames`` ((H, W, 3) uint8 each, all the same size) to ``path``: ``.mp4``
    (H.264 through imageio-ffmpeg) or ``.gif`` (Pillow), at ``fps`` frames per second. Returns the
    path. Raises :class:`irondog.ArgumentError` for no frames, mixed or bad shapes, a bad fps or
    another suffix, before writing anything."""
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ArgumentError(f"path: expected a .mp4 or .gif file name, got {str(path)!r}")
    if not isinstance(fps, int) or isinstance(fps, bool) or not 1 <= fps <= 240:
        raise ArgumentError(f"fps: expected an int in [1, 240], got {fps!r}")
    arrs = [np.asarray(f) for f in frames]
    if not arrs:
        raise ArgumentError("frames: expected at least one frame, got none")
    shape = arrs[0].shape
    if len(shape) != 3 or shape[2] != 3:
        raise ArgumentError(f"frames: expected (H, W, 3) frames, got shape {shape}")
    for i, a in enumerate(arrs):
        if a.shape != shape or a.dtype != np.uint8:
            raise ArgumentError(
                f"frames[{i}]: expected uint8 of shape {shape}, got {a.dtype} of shape {a.shape}"
            )
    if suffix == ".gif":
        images = [Image.fromarray(a) for a in arrs]
        images[0].save(
            out,
            save_all=True,
            append_images=images[1:],
            duration=max(20, round(1000 / fps)),
            loop=0,
        )
        return out
    with extra_hint("render", "writing an .mp4"):
        import imageio_ffmpeg

    h, w = shape[0], shape[1]
    # H.264 with yuv420p needs even sizes: pad by one pixel where odd.
    ph, pw = h + h % 2, w + w % 2
    writer = imageio_ffmpeg.write_frames(
        str(out), (pw, ph), fps=fps, macro_block_size=1, pix_fmt_out="yuv420p", quality=7
    )
    writer.send(None)
    for a in arrs:
        if (ph, pw) != (h, w):
            a = np.pad(a, ((0, ph - h), (0, pw - w), (0, 0)), mode="edge")
        writer.send(np.ascontiguousarray(a))
    writer.close()
    return out


__all__ = ["LinkSizes", "Renderer", "check_writer", "quat_to_matrix", "write_video"]
