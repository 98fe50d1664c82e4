"""The [video] extra: Gymnasium's RecordVideo writes an mp4 of one of our episodes."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import pytest

import raltper_gym  # noqa: F401

pytest.importorskip("moviepy", reason="the [video] extra (moviepy) is not installed")


def test_record_video_writes_an_mp4(tmp_path: Path) -> None:
    env = gym.make("RaltperLane-v0", render_mode="rgb_array", max_episode_steps=8)
    folder = tmp_path / "videos"
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda i: True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
    env.close()
    (video,) = folder.glob("*.mp4")
    assert video.stat().st_size > 1000
    assert video.read_bytes()[4:8] == b"ftyp"  # an MP4 container
