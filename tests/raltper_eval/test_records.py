"""Records: reading back (a torn last line too), refusing to overwrite, manifest mismatch."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import raltper_eval.rollout as rollout
from raltper_eval import evaluate, read_episodes
from raltper_eval.records import RESULT_KEYS

LANE = "RaltperLane-v0"
SHORT: dict[str, Any] = {"backend": "serial", "plots": False, "env_config": {"max_steps": 5}}


def test_rows_read_back_typed_and_a_torn_line_is_dropped(tmp_path: Path) -> None:
    res = evaluate(LANE, ["random"], episodes=2, out=tmp_path, **SHORT)
    back = read_episodes(tmp_path / "episodes.csv")
    for mine, theirs in zip(res.rows, back, strict=True):
        for key, value in theirs.items():
            assert type(value) is type(mine[key]) or isinstance(mine[key], float), key
        assert theirs["steps"] == mine["steps"] and theirs["world"] == mine["world"]
    with (tmp_path / "episodes.csv").open("a") as f:
        f.write("RaltperLane-v0,random,random,9,abc")  # a crash mid-row
    assert len(read_episodes(tmp_path / "episodes.csv")) == 2


def test_a_non_empty_out_is_refused_and_nothing_is_deleted(tmp_path: Path) -> None:
    evaluate(LANE, ["random"], episodes=2, out=tmp_path, **SHORT)
    before = (tmp_path / "episodes.csv").read_text()
    with pytest.raises(ValueError, match="not empty; add --resume"):
        evaluate(LANE, ["random"], episodes=2, out=tmp_path, **SHORT)
    assert (tmp_path / "episodes.csv").read_text() == before
    (tmp_path / "notes.txt").write_text("mine")
    evaluate(LANE, ["astar"], episodes=1, out=tmp_path, overwrite=True, **SHORT)
    assert [r["policy"] for r in read_episodes(tmp_path / "episodes.csv")] == ["astar"]
    assert (tmp_path / "notes.txt").read_text() == "mine"  # not one of the harness's files


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"env_config": {"max_steps": 6}}, "env_config"),
        ({"policies": ["random", "astar"]}, "policies"),
        ({"episodes": 3}, "seeds"),
        ({"realtime": "fixed:40"}, "realtime"),
        ({"policy_config": {"horizon": 10}, "policies": ["raltper"]}, "policies"),
    ],
)
def test_resume_refuses_a_run_with_other_settings(
    change: dict[str, Any], key: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    kw: dict[str, Any] = {"policies": ["random"], "episodes": 2, **SHORT}
    if "raltper" in change.get("policies", []):
        kw["policies"] = ["raltper"]
    evaluate(LANE, out=tmp_path, **kw)
    before = (tmp_path / "episodes.csv").read_text()
    monkeypatch.setattr(rollout, "run_episode", lambda *a, **k: pytest.fail("an episode ran"))
    with pytest.raises(ValueError, match=f"differs in '{key}'") as err:
        evaluate(LANE, out=tmp_path, resume=True, **{**kw, **change})
    assert len(str(err.value).splitlines()) == 1
    assert (tmp_path / "episodes.csv").read_text() == before


def test_resume_of_a_finished_run_runs_nothing_and_keeps_the_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = evaluate(LANE, ["random"], episodes=2, out=tmp_path, **SHORT)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert set(RESULT_KEYS) <= set(manifest) and "command" in manifest
    monkeypatch.setattr(rollout, "run_episode", lambda *a, **k: pytest.fail("an episode ran"))
    again = evaluate(LANE, ["random"], episodes=2, out=tmp_path, resume=True, **SHORT)
    assert again.resumed == 2
    assert [r["wall_s"] for r in again.rows] == pytest.approx([r["wall_s"] for r in first.rows])
    assert again.summary["notes"]  # says the per-step times were not pooled


def test_overwrite_refuses_a_folder_that_is_not_a_run_and_deletes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mine = {"my_figure.png": "png", "summary.json": '{"mine": 1}', "data.csv": "a,b"}
    for name, text in mine.items():
        (tmp_path / name).write_text(text)
    monkeypatch.setattr(rollout, "run_episode", lambda *a, **k: pytest.fail("an episode ran"))
    with pytest.raises(ValueError, match=r"no manifest\.json") as err:
        evaluate(LANE, ["random"], episodes=1, out=tmp_path, overwrite=True, **SHORT)
    assert len(str(err.value).splitlines()) == 1
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == mine


def test_overwrite_of_a_run_removes_only_the_files_the_harness_writes(tmp_path: Path) -> None:
    evaluate(LANE, ["random"], episodes=1, out=tmp_path, **SHORT)
    (tmp_path / "trajectories.png").write_bytes(b"old plot")  # one the harness writes
    (tmp_path / "my_figure.png").write_bytes(b"mine")  # one it does not
    (tmp_path / ".summary.json.abc.tmp").write_text("a partial write")
    evaluate(LANE, ["astar"], episodes=1, out=tmp_path, overwrite=True, **SHORT)
    assert [r["policy"] for r in read_episodes(tmp_path / "episodes.csv")] == ["astar"]
    assert (tmp_path / "my_figure.png").read_bytes() == b"mine"
    assert not (tmp_path / "trajectories.png").exists()  # plots=False: the old one is gone
    assert not (tmp_path / ".summary.json.abc.tmp").exists()


def test_every_plot_the_harness_writes_is_one_overwrite_removes() -> None:
    import re

    import raltper_eval.plots as plots
    from raltper_eval.records import PLOT_FILES

    written = set(re.findall(r'"([a-z_]+\.png)"', Path(plots.__file__).read_text()))
    assert written and written == set(PLOT_FILES)


@pytest.mark.parametrize("umask", [0o022, 0o077], ids=["022", "077"])
def test_the_run_files_get_the_mode_of_the_umask(tmp_path: Path, umask: int) -> None:
    import os
    import stat

    old = os.umask(umask)
    try:
        evaluate(LANE, ["random"], episodes=1, out=tmp_path, **SHORT)
    finally:
        os.umask(old)
    for name in ("episodes.csv", "summary.json", "manifest.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o666 & ~umask, name


def test_the_resume_refusal_shows_where_two_long_values_differ(tmp_path: Path) -> None:
    from raltper_eval.records import check_manifest

    def policies(sha: str) -> list[dict[str, Any]]:
        label = "ppo:/tmp/" + "a-long-folder-name/" * 4 + "swap.zip"
        return [{"config": None, "label": label, "model_sha256": sha, "name": "ppo"}]

    old = {"policies": policies("0" * 60 + "beef")}
    new = {"policies": policies("0" * 60 + "cafe")}
    with pytest.raises(ValueError, match="differs in 'policies'") as err:
        check_manifest(old, new, tmp_path)
    text = str(err.value)
    assert len(text.splitlines()) == 1
    was, now = text.split("(was ", 1)[1].split(", now ", 1)
    assert "beef" in was and "cafe" in now and "cafe" not in was


def test_writing_a_run_file_leaves_the_umask_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The file mode comes from the kernel's umask at ``open``: the write never sets the
    process umask (reading it that way is not thread-safe), and no temporary file is left."""

    import os

    from raltper_eval.records import write_json

    def refuse(mask: int) -> int:
        raise AssertionError(f"os.umask({mask:o}) called")

    monkeypatch.setattr(os, "umask", refuse)
    write_json(tmp_path / "summary.json", {"a": 1})
    assert json.loads((tmp_path / "summary.json").read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]
