"""Tests of irondog.render: headless frames show the robot where it stands, a bent knee changes
the frame, videos are written, and the Gymnasium env records video through it."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import imageio.v3 as iio
import imageio_ffmpeg  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt
import pytest

import irondog
from irondog import _native
from irondog.render import Renderer, quat_to_matrix, write_video


def _joint_action(q: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """The `joint` action mode's action for joint targets q (12,)."""
    lim = np.asarray(irondog.make_robot().joint_limits(), dtype=np.float64)
    a = 2.0 * (np.asarray(q, dtype=np.float64) - lim[:, 0]) / (lim[:, 1] - lim[:, 0]) - 1.0
    return a.astype(np.float32)[None, :]


def _standing_sim(knee: float, steps: int = 25) -> _native.BatchSim:
    robot = irondog.make_robot()
    sim = _native.BatchSim(robot, 1, action_mode="joint", num_threads=1, joint_noise=0.0)
    sim.reset(3)
    q = np.array(robot.standing_q())
    q[2::3] = knee
    a = _joint_action(q)
    for _ in range(steps):
        sim.step(a)
    return sim


def test_frame_is_rgb_uint8_of_the_requested_size() -> None:
    sim = _standing_sim(np.pi / 2, steps=1)
    frame = Renderer(width=160, height=120).render(sim, 0)
    assert frame.shape == (120, 160, 3)
    assert frame.dtype == np.uint8
    assert frame.std() > 5.0


def test_robot_pixels_differ_from_background_where_the_robot_is() -> None:
    sim = _standing_sim(np.pi / 2)
    r = Renderer()
    poses = sim.link_poses(0)
    frame = r.render(sim, 0)

    def ground(xy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return sim.ground_heights(0, xy)

    empty = r.render_poses(None, ground, target=poses[0, :3])
    # The trunk's centre and the middle of every femur and tibia.
    pts = [poses[0, :3]]
    for leg in range(4):
        for k, length in ((2, 0.12), (3, 0.17)):
            p = poses[1 + 3 * leg + k - 1]
            pts.append(p[:3] + quat_to_matrix(p[3:]) @ np.array([0.0, 0.0, -length / 2]))
    px, depth = r.project(np.array(pts))
    assert np.all(depth > 0.1)
    diff = np.abs(frame.astype(int) - empty.astype(int)).sum(axis=-1)
    hits = []
    for u, v in px:
        col, row = round(u), round(v)
        assert 0 <= col < r.width and 0 <= row < r.height
        hits.append(diff[row - 1 : row + 2, col - 1 : col + 2].max() > 30)
    assert all(hits[:1]), "the trunk centre shows background"
    assert sum(hits) >= 7, f"robot points showing background: {hits}"
    # Far from the robot (the top corners: sky), the two frames agree.
    assert diff[:10, :10].max() == 0 and diff[:10, -10:].max() == 0
    # The trunk centre has the trunk's colour family (orange: red > green > blue).
    u, v = px[0]
    rgb = frame[round(v), round(u)].astype(int)
    assert rgb[0] > rgb[1] > rgb[2]


def test_a_bent_knee_changes_the_frame() -> None:
    r = Renderer()
    straighter = _standing_sim(1.2)
    bent = _standing_sim(2.0)
    same = _standing_sim(2.0)
    f_bent = r.render(bent, 0)
    assert np.array_equal(f_bent, r.render(same, 0))
    changed = np.abs(r.render(straighter, 0).astype(int) - f_bent.astype(int)).sum(axis=-1) > 30
    assert changed.sum() > 500


def test_camera_follows_the_trunk() -> None:
    sim = _standing_sim(np.pi / 2, steps=1)
    r = Renderer()
    poses = sim.link_poses(0)
    r.render(sim, 0)
    px, _ = r.project(poses[0, :3])
    assert abs(px[0] - r.width / 2) < 1.0 and abs(px[1] - r.height / 2) < 1.0
    moved = poses.copy()
    moved[:, 0] += 1.0
    r.render_poses(moved, lambda xy: np.zeros(len(xy)))
    px2, _ = r.project(moved[0, :3])
    assert np.allclose(px, px2, atol=1e-6)


def test_write_video_mp4_and_gif(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (36, 48, 3), dtype=np.uint8) for _ in range(6)]
    mp4 = write_video(frames, tmp_path / "a.mp4", fps=50)
    gif = write_video(frames, tmp_path / "a.gif", fps=50)
    assert mp4.stat().st_size > 0
    back = iio.imread(gif, index=None)
    assert back.shape[0] == 6 and back.shape[1:3] == (36, 48)
    assert imageio_ffmpeg.count_frames_and_secs(str(mp4)) == (6, pytest.approx(6 / 50))


@pytest.mark.parametrize(
    ("frames", "path", "fps", "match"),
    [
        ([], "a.mp4", 50, "frames"),
        ([np.zeros((4, 4, 3), np.uint8)], "a.avi", 50, "path"),
        ([np.zeros((4, 4, 3), np.uint8)], "a.gif", 0, "fps"),
        ([np.zeros((4, 4), np.uint8)], "a.gif", 50, "frames"),
        ([np.zeros((4, 4, 3), np.uint8), np.zeros((4, 5, 3), np.uint8)], "a.gif", 50, "frames"),
        ([np.zeros((4, 4, 3), np.float32)], "a.gif", 50, "frames"),
    ],
)
def test_write_video_rejects_bad_input(
    tmp_path: Path, frames: list[npt.NDArray[np.generic]], path: str, fps: int, match: str
) -> None:
    with pytest.raises(irondog.ArgumentError, match=match):
        write_video(frames, tmp_path / path, fps=fps)  # type: ignore[arg-type]
    assert not (tmp_path / path).exists()


def test_renderer_rejects_bad_arguments() -> None:
    with pytest.raises(irondog.ArgumentError, match="width"):
        Renderer(width=0)
    with pytest.raises(irondog.ArgumentError, match="fov"):
        Renderer(fov=-1.0)
    r = Renderer(width=64, height=48)
    with pytest.raises(irondog.ArgumentError, match="link_poses"):
        r.render_poses(np.zeros((12, 7)), lambda xy: np.zeros(len(xy)))
    sim = _standing_sim(np.pi / 2, steps=1)
    with pytest.raises(ValueError, match="index"):
        r.render(sim, 5)


def test_gymnasium_record_video(tmp_path: Path) -> None:
    env = gym.make("irondog/Trot-v0", render_mode="rgb_array", max_episode_steps=10)
    folder = tmp_path / "videos"  # a new folder: RecordVideo warns about an existing one
    env = gym.wrappers.RecordVideo(
        env, str(folder), episode_trigger=lambda ep: True, disable_logger=True
    )
    env.reset(seed=0)
    frame: object = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (360, 480, 3)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = bool(term or trunc)
    env.close()  # type: ignore[no-untyped-call, unused-ignore]
    videos = list(folder.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0
