"""The files of a run: ``episodes.csv``, ``summary.json``, ``manifest.json``; reading them
back, and resuming.

* ``episodes.csv``: one row per (policy, seed), :data:`~raltper_eval.rollout.CSV_COLUMNS`.
  Rows are appended and flushed as episodes finish (an interrupted run keeps them); at the
  end the file is rewritten sorted by policy (in the order given) and seed, atomically
  (written beside, then renamed), with LF line endings.
* ``manifest.json``: what defines the results (:data:`RESULT_KEYS`: env id and config, each
  policy's name, label and configuration, the seeds, the realtime settings, the package
  versions) plus the command and the time. ``--resume`` continues a run only when these
  agree.
* A folder that holds files is never written into without ``resume`` (continue: skip the
  finished rows) or ``overwrite`` (start again: remove this harness's files, keep others).
"""

from __future__ import annotations

import csv
import errno
import hashlib
import json
import math
import os
import platform
import secrets
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from raltper_eval.rollout import BOOL_COLUMNS, CSV_COLUMNS, INT_COLUMNS, TEXT_COLUMNS

__all__ = [
    "EPISODES",
    "MANIFEST",
    "RESULT_KEYS",
    "SUMMARY",
    "CsvRows",
    "check_manifest",
    "check_out_folder",
    "jsonable",
    "prepare_out",
    "read_episodes",
    "read_manifest",
    "versions",
    "write_episodes",
    "write_json",
    "write_sweep",
]

EPISODES, SUMMARY, MANIFEST = "episodes.csv", "summary.json", "manifest.json"
#: manifest keys that define the results: a resumed run must agree on every one
RESULT_KEYS = ("env", "env_config", "policies", "seeds", "alpha_values", "realtime", "versions")
#: the plots :func:`raltper_eval.plots.save_plots` writes into a run's folder
PLOT_FILES = (
    "trajectories.png",
    "clearance.png",
    "time_to_goal.png",
    "solve_ms.png",
    "sweep_collision.png",
    "sweep_time.png",
    "sweep_tradeoff.png",
)
#: the files this harness writes into a run's folder; ``overwrite`` removes these (and their
#: left-over ``.NAME.*.tmp`` partial writes) and nothing else
OUTPUT_FILES = (EPISODES, SUMMARY, MANIFEST, "sweep.csv", "sweep.json", *PLOT_FILES)
#: packages whose versions define results
VERSIONED = ("raltper_gym", "numpy", "scipy", "casadi", "gymnasium", "stable_baselines3", "torch")


def jsonable(x: Any) -> Any:
    """NaN and ±inf -> None (JSON has neither); numpy scalars and arrays -> Python."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if is_dataclass(x) and not isinstance(x, type):
        return jsonable(asdict(x))
    if isinstance(x, Path):
        return str(x)
    return x


def _open_new(path: Path) -> tuple[int, str]:
    """A new, unique temporary file beside ``path``, opened for writing with the mode
    ``open(path, "w")`` gives (``0o666`` less the umask, applied by the kernel: reading the
    umask would mean setting it, which is not thread-safe). ``mkstemp`` makes ``0o600``,
    but a results file is shared."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = str(path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp")
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, f"no unused temporary name beside {path}")


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = _open_new(path)
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, data: Mapping[str, Any]) -> Path:
    """Write ``data`` as indented JSON (key order kept), atomically."""
    _atomic_write(path, json.dumps(jsonable(data), indent=2) + "\n")
    return path


def _csv_value(v: Any) -> Any:
    if isinstance(v, float | np.floating):
        return repr(float(v))  # full precision; nan and inf read back with float()
    if isinstance(v, np.integer | np.bool_):
        return v.item()
    return v


def _writer(f: IO[str]) -> csv.DictWriter:
    return csv.DictWriter(
        f, fieldnames=list(CSV_COLUMNS), extrasaction="ignore", lineterminator="\n"
    )


class CsvRows:
    """``episodes.csv`` appended one flushed row at a time (a header first if it is new)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        new = not path.exists() or path.stat().st_size == 0
        self._file: IO[str] = path.open("a", newline="")
        self._writer = _writer(self._file)
        if new:
            self._writer.writeheader()
            self._file.flush()

    def write(self, row: Mapping[str, Any]) -> None:
        self._writer.writerow({k: _csv_value(row[k]) for k in CSV_COLUMNS if k in row})
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def write_episodes(path: Path, rows: Iterable[Mapping[str, Any]]) -> Path:
    """Write ``rows`` (in the order given) as the whole ``episodes.csv``, atomically."""
    import io

    buf = io.StringIO()
    w = _writer(buf)
    w.writeheader()
    for row in rows:
        w.writerow({k: _csv_value(row[k]) for k in CSV_COLUMNS if k in row})
    _atomic_write(path, buf.getvalue())
    return path


def _typed(raw: Mapping[str, str]) -> dict[str, Any]:
    row: dict[str, Any] = {}
    for k, v in raw.items():
        if k in TEXT_COLUMNS:
            row[k] = v
        elif k in BOOL_COLUMNS:
            row[k] = v == "True"
        elif k in INT_COLUMNS:
            row[k] = int(float(v)) if v not in ("", "nan") else 0
        else:
            row[k] = float(v) if v != "" else math.nan
    return row


def read_episodes(path: str | Path) -> list[dict[str, Any]]:
    """Read ``episodes.csv`` back, typed as :func:`~raltper_eval.rollout.run_episode` returns
    them. A last line cut short (a crash mid-write) is dropped; a file with other columns
    raises ``ValueError``."""
    out = []
    with Path(path).open(newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is not None and tuple(reader.fieldnames) != CSV_COLUMNS:
            raise ValueError(f"{path} has other columns than this version writes; use a new --out")
        for raw in reader:
            if None in raw or any(v is None for v in raw.values()):
                continue  # a torn row: too many or too few fields
            try:
                out.append(_typed(raw))
            except ValueError:
                continue  # a torn row: a number cut short
    return out


# ------------------------------------------------------------------------------ α sweep
_SWEEP_COLUMNS = (
    "policy",
    "risk_bound",
    "alpha",
    "kappa",
    "n",
    "collision_rate",
    "collision_ci95_lo",
    "collision_ci95_hi",
    "success_rate",
    "mean_time_s",
    "std_time_s",
    "min_clearance_m",
    "mean_min_clearance_m",
    "mean_path_length_m",
    "errors",
)


def write_sweep(out: Path, sweep: Mapping[str, Any]) -> list[Path]:
    """Write ``sweep.json`` and ``sweep.csv`` (one row per policy and α)."""
    import io

    write_json(out / "sweep.json", sweep)
    buf = io.StringIO()
    w = csv.DictWriter(
        buf, fieldnames=list(_SWEEP_COLUMNS), extrasaction="ignore", lineterminator="\n"
    )
    w.writeheader()
    for name, points in sweep["policies"].items():
        for p in points:
            lo, hi = p["collision_rate_ci95"]
            w.writerow(
                {
                    "policy": name,
                    **{k: repr(float(v)) if isinstance(v, float) else v for k, v in p.items()},
                    "collision_ci95_lo": repr(lo),
                    "collision_ci95_hi": repr(hi),
                }
            )
    _atomic_write(out / "sweep.csv", buf.getvalue())
    return [out / "sweep.json", out / "sweep.csv"]


# ------------------------------------------------------------------------------ manifest
def versions() -> dict[str, str]:
    """Versions of Python and of the packages whose versions define results."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    dists = {"raltper_gym": "raltper-gym", "stable_baselines3": "stable-baselines3"}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(dists.get(name, name))
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file (the model a ``ppo:PATH`` policy loads)."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(out: str | Path) -> dict[str, Any] | None:
    """``out/manifest.json`` (``out`` a run's folder, a path or its text, as
    :func:`read_episodes` takes), or ``None`` when there is none."""
    path = Path(out) / MANIFEST
    if not path.exists():
        return None
    try:
        return dict(json.loads(path.read_text()))
    except (OSError, ValueError) as err:
        raise ValueError(f"cannot read {path} ({err}); use a new --out or --overwrite") from err


def _shorts(a: Any, b: Any, width: int = 60, before: int = 20) -> tuple[str, str]:
    """``a`` and ``b`` as JSON, each cut to about ``width`` characters around the first
    character where the two differ (``...`` where text is left out), so that the part that
    differs is the part shown."""
    ta, tb = (json.dumps(jsonable(v), sort_keys=True) for v in (a, b))
    if len(ta) <= width and len(tb) <= width:
        return ta, tb
    first = next((i for i, (x, y) in enumerate(zip(ta, tb, strict=False)) if x != y), None)
    start = max(0, (min(len(ta), len(tb)) if first is None else first) - before)

    def cut(text: str) -> str:
        part = text[start : start + width]
        return ("..." if start else "") + part + ("..." if start + width < len(text) else "")

    return cut(ta), cut(tb)


def check_manifest(old: Mapping[str, Any], new: Mapping[str, Any], out: Path) -> None:
    """Raise ``ValueError`` (one line) when ``old`` and ``new`` differ in a result key."""
    for key in RESULT_KEYS:
        a, b = jsonable(old.get(key)), jsonable(new.get(key))
        if a != b:
            was, now = _shorts(a, b)
            raise ValueError(
                f"cannot resume {out}: its manifest.json differs in {key!r} (was {was}, "
                f"now {now}); rerun with the same settings, or use a new --out or --overwrite"
            )


# ------------------------------------------------------------------------------ out folder
def _check_writable(out: Path) -> None:
    """Create ``out`` and a probe file in it; ``ValueError`` (one line) on any ``OSError``."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".raltper-probe-", suffix=".tmp")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        why = err.strerror or type(err).__name__
        raise ValueError(
            f"--out {out} is not a writable folder ({why}); choose a folder you can write to"
        ) from err


def check_out_folder(out: Path, *, create: bool = True) -> None:
    """Make ``out`` a folder that takes files (created if missing); ``ValueError`` (one line,
    naming the fix) when it is a file or cannot be created or written. ``create=False``:
    check without making anything (a missing ``out`` needs its nearest existing parent to be
    a folder this process may write to), for a command that checks more before it starts."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder; choose a folder path")
    if create:
        _check_writable(out)
        return
    parent = out
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    why = None
    if not parent.is_dir():
        why = os.strerror(errno.ENOTDIR)
    elif not os.access(parent, os.W_OK | os.X_OK):
        why = os.strerror(errno.EACCES)
    if why is not None:
        raise ValueError(
            f"--out {out} is not a writable folder ({why}); choose a folder you can write to"
        )


def prepare_out(
    out: Path, manifest: Mapping[str, Any], *, resume: bool, overwrite: bool
) -> list[dict[str, Any]]:
    """Make ``out`` ready for a run; return the finished rows a resumed run keeps.

    Refuses (``ValueError``, one line) a folder that is not writable, a non-empty folder
    without ``resume`` or ``overwrite``, both flags at once, and a ``resume`` whose
    manifest differs in a :data:`RESULT_KEYS` key. ``resume`` of an empty or missing folder
    starts a new run. ``overwrite`` removes this harness's files (:data:`OUTPUT_FILES`)
    and nothing else, and is refused in a folder that holds files but no ``manifest.json``
    (not a run of this harness). Writes the new ``manifest.json``.
    """
    if resume and overwrite:
        raise ValueError("give --resume or --overwrite, not both")
    if out.exists() and not out.is_dir():
        check_out_folder(out)  # raises: a file
    busy = out.is_dir() and any(out.iterdir())
    kept: list[dict[str, Any]] = []
    if busy and not (resume or overwrite):
        raise ValueError(
            f"--out {out} is not empty; add --resume to continue that run, --overwrite to "
            "replace it, or choose a new folder"
        )
    if busy and overwrite and not (out / MANIFEST).is_file():
        raise ValueError(
            f"--out {out} holds files but no manifest.json, so it is not a run of this harness "
            "and --overwrite will not clear it; choose a new or empty folder"
        )
    check_out_folder(out)
    if busy and overwrite:
        for name in OUTPUT_FILES:
            for path in [out / name, *out.glob(f".{name}.*.tmp")]:
                if path.is_file():
                    path.unlink()
    elif busy and resume:
        old = read_manifest(out)
        if old is None:
            raise ValueError(
                f"cannot resume {out}: it has no manifest.json (not a run of this version); "
                "use a new --out or --overwrite"
            )
        check_manifest(old, manifest, out)
        if (out / EPISODES).exists():
            kept = read_episodes(out / EPISODES)
            write_episodes(out / EPISODES, kept)  # drop a torn last line before appending
    write_json(out / MANIFEST, manifest)
    return kept
