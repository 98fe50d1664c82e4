"""``raltper demo``: the paper's comparisons on both envs, tables, plots, frames and a GIF."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from raltper_eval.evaluate import EvaluationResult, check_policy_name, evaluate
from raltper_eval.rollout import build_policy

__all__ = ["DEMO_ENVS", "DEMO_POLICIES", "record_frame", "record_gif", "run_demo"]

#: the policies ``raltper demo`` compares (plus the shipped ``ppo`` where it exists)
DEMO_POLICIES = ("raltper", "disk", "nominal", "astar")
DEMO_ENVS = ("RaltperLane-v0", "RaltperOpenArea-v0")


def shipped(algo: str, env_id: str) -> str | None:
    """Why the shipped ``algo`` model of ``env_id`` cannot run, or ``None`` when it can."""
    try:
        check_policy_name(algo, env_id)
    except (FileNotFoundError, ImportError) as err:
        return str(err).split(";")[0]
    return None


def record_frame(
    path: str | Path,
    env_id: str,
    policy_name: str = "raltper",
    seed: int = 0,
    step: int = 45,
) -> Path:
    """Save one rendered PNG frame (plan and risk ellipses drawn) after ``step`` steps."""
    import matplotlib.image as mpimg

    env = gym.make(env_id, render_mode="rgb_array")
    policy = build_policy(policy_name, env, None, seed)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    for _ in range(step):
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    frame = np.asarray(env.render())
    env.close()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mpimg.imsave(path, frame)
    return path


def record_gif(
    path: str | Path,
    env_id: str = "RaltperLane-v0",
    policy_name: str = "raltper",
    seed: int = 0,
    every: int = 2,
) -> Path:
    """Render one episode of ``policy_name`` (plan and risk ellipses drawn) to a GIF.

    Every ``every``-th step becomes a frame, played at real time. Uses imageio when
    installed (``pip install imageio``), else Pillow (a matplotlib dependency).
    """
    env = gym.make(env_id, render_mode="rgb_array")
    policy = build_policy(policy_name, env, None, seed)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    frames = [np.asarray(env.render())]
    terminated = truncated = False
    k = 0
    start = np.ones(1, dtype=bool)
    while not (terminated or truncated):
        action, _ = policy.predict(obs, None, start, True)
        start = np.zeros(1, dtype=bool)
        obs, _, terminated, truncated, _ = env.step(action)
        k += 1
        if k % every == 0 or terminated or truncated:
            frames.append(np.asarray(env.render()))
    dt = float(getattr(env.unwrapped, "dt", 0.1))
    env.close()
    frames += [frames[-1]] * 5  # hold the last frame
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ms = round(1000 * dt * every)
    try:
        import imageio.v3 as iio

        iio.imwrite(path, np.stack(frames), extension=".gif", duration=ms, loop=0)
    except ImportError:
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=ms, loop=0)
    return path


def run_demo(
    out: str | Path = "runs/demo",
    episodes: int = 10,
    workers: int | None = None,
    *,
    progress: Any = None,
    notes: list[str] | None = None,
) -> tuple[list[EvaluationResult], list[Path]]:
    """Evaluate :data:`DEMO_POLICIES` (and the shipped ``ppo``) on :data:`DEMO_ENVS`, then save
    a frame of each env and a GIF of a lane episode under ``out``; the demo replaces its own
    earlier output. Returns the results and the frame/GIF paths; prints nothing.

    ``progress(env_id, total)`` returns a per-env ``callback`` for :func:`evaluate`;
    ``notes`` collects what was skipped and why.
    """
    if int(episodes) < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    out = Path(out)
    results = []
    for env_id in DEMO_ENVS:
        policies = list(DEMO_POLICIES)
        why = shipped("ppo", env_id)
        if why is None:
            policies.append("ppo")
        elif notes is not None:
            notes.append(f"skipping ppo on {env_id}: {why}")
        callback = progress(env_id, len(policies) * int(episodes)) if progress else None
        results.append(
            evaluate(
                env_id,
                policies,
                int(episodes),
                0,
                workers,
                None,
                out / env_id,
                overwrite=True,
                callback=callback,
                command=["raltper", "demo"],
            )
        )
    files = [
        record_frame(out / env_id / "frame.png", env_id, step=step)
        for env_id, step in (("RaltperLane-v0", 45), ("RaltperOpenArea-v0", 25))
    ]
    files.append(record_gif(out / "RaltperLane-v0" / "raltper_lane.gif"))
    return results, files
