"""NMPC codegen: compile once, load from the cache, rebuild on change, work without a compiler."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planners.nmpc import EllipseSlot, NMPCConfig, NMPCProblem, codegen
from planners.nmpc.backends import SqpRtiBackend
from raltper_gym.dynamics import DifferentialDrive
from raltper_gym.geometry import Polygon

N = 4
AREA = Polygon.rectangle(30.0, 8.0, center=(10.0, 0.0))


def _problem(folder: Path, backend: str = "sqp-rti", **kw: Any) -> NMPCProblem:
    cfg = NMPCConfig(
        horizon=kw.pop("horizon", N),
        n_ellipse_slots=1,
        backend=backend,  # type: ignore[arg-type]
        codegen=True,
        codegen_dir=str(folder),
        **kw,
    )
    return NMPCProblem(DifferentialDrive(), Polygon.rectangle(3.0, 2.0), cfg)


def _solve(prob: NMPCProblem) -> Any:
    n = prob.N
    slot = EllipseSlot(np.tile([5.0, 0.4], (n, 1)), np.tile(np.eye(2) * 0.01, (n, 1, 1)), 2.0, 0.35)
    ref = np.zeros((n + 1, 3))
    ref[:, 0] = 0.15 * np.arange(n + 1)
    p, lbg = prob.parameters(np.zeros(3), np.array([8.0, 0.0]), ref, np.zeros(2), AREA, [slot])
    w0 = prob.initial_guess(ref, np.tile([1.5, 0.0], (n, 1)), [slot])
    return prob.solve(p, lbg, w0)


@pytest.fixture
def compile_calls(monkeypatch: pytest.MonkeyPatch) -> list[list[str]]:
    """Every compiler command run (the real compiler still runs)."""
    calls: list[list[str]] = []
    real = subprocess.run

    def spy(cmd: Any, *args: Any, **kw: Any) -> Any:
        calls.append(list(cmd))
        return real(cmd, *args, **kw)

    monkeypatch.setattr(codegen.subprocess, "run", spy)
    return calls


@pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler on this machine")
def test_codegen_compiles_once_then_loads_from_the_cache(
    tmp_path: Path, compile_calls: list[list[str]]
) -> None:
    first = _problem(tmp_path)
    assert first.backend.codegen_status == "compiled"
    assert len(compile_calls) == 1
    libs = sorted(p.name for p in (tmp_path / "nmpc").glob("*.so"))
    assert len(libs) == 1 and libs[0].startswith("raltper_rti_")
    second = _problem(tmp_path)  # the same problem: loaded, not compiled
    assert second.backend.codegen_status == "cached"
    assert len(compile_calls) == 1
    # a changed problem (another horizon) has another hash: compiled anew
    changed = _problem(tmp_path, horizon=N + 1)
    assert changed.backend.codegen_status == "compiled"
    assert len(compile_calls) == 2
    assert len(list((tmp_path / "nmpc").glob("*.so"))) == 2
    # the compiled functions give the uncompiled ones' plan
    plain = NMPCProblem(first.model, first.footprint, first.config.replace(codegen=False))
    a, b = _solve(second), _solve(plain)
    assert a.success and b.success
    np.testing.assert_allclose(a.w, b.w, atol=1e-8)


@pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler on this machine")
def test_the_dual_repair_compiles_its_ellipse_duals(tmp_path: Path) -> None:
    """With ``rti_dual_repair`` the geometric ellipse duals are compiled into the same
    library (another hash than without the repair) and give the uncompiled expression's
    values for many blocks at once."""
    prob = _problem(tmp_path, rti_dual_repair=True, rti_hessian="gauss-newton")
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend) and backend.codegen_status == "compiled"
    assert backend._ellipse_duals.name() == "ellipse_duals"
    assert backend._ellipse_duals.class_name() == "External"
    plain = prob.ellipse_duals_function()
    rng = np.random.default_rng(0)
    poses = rng.uniform([-5, -5, -3], [5, 5, 3], (40, 3)).T
    means = rng.uniform(-5, 5, (2, 40))
    S = np.vstack([rng.uniform(0.1, 2, 40), rng.uniform(-0.05, 0.05, 40), rng.uniform(0.1, 2, 40)])
    for a, b in zip(backend._ellipse_duals(poses, means, S), plain(poses, means, S), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-12)
    assert _problem(tmp_path, rti_hessian="gauss-newton").backend.codegen_status == "compiled"


@pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler on this machine")
def test_ipopt_codegen_matches_the_uncompiled_ipopt(tmp_path: Path) -> None:
    compiled = _problem(tmp_path, backend="ipopt")
    assert compiled.backend.codegen_status == "compiled"
    plain = NMPCProblem(compiled.model, compiled.footprint, compiled.config.replace(codegen=False))
    a, b = _solve(compiled), _solve(plain)
    assert a.success and b.success
    np.testing.assert_allclose(a.controls, b.controls, atol=1e-7)


def test_without_a_compiler_codegen_warns_and_keeps_the_functions(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(codegen, "COMPILER", str(tmp_path / "no-such-gcc"))
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        prob = _problem(tmp_path)
    assert prob.backend.codegen_status == "fallback"
    with pytest.warns(RuntimeWarning, match="no C compiler"):  # the cold start's IPOPT
        res = _solve(prob)
    assert res.success
    assert not list(tmp_path.rglob("*.so"))


def test_a_failing_compiler_warns_and_keeps_the_functions(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = tmp_path / "broken-cc"
    fake.write_text("#!/bin/sh\necho 'cc: internal error' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(codegen, "COMPILER", str(fake))
    with pytest.warns(RuntimeWarning, match="compiling with .* failed"):
        prob = _problem(tmp_path, backend="fatrop")
    assert prob.backend.codegen_status == "fallback"
    assert _solve(prob).success


def test_an_unwritable_cache_folder_warns_and_keeps_the_functions(tmp_path: Path) -> None:
    """A cache folder that cannot be made (here: under a file) had raised FileNotFoundError /
    NotADirectoryError at the first predict; it is handled as a missing compiler is."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.warns(RuntimeWarning, match="cannot write the cache folder .*codegen_dir"):
        prob = _problem(blocker, backend="fatrop", horizon=4)
    assert prob.backend.codegen_status == "fallback"
    assert _solve(prob).success


def test_cache_folder_from_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RALTPER_CACHE_DIR", str(tmp_path / "env"))
    assert codegen.cache_dir() == tmp_path / "env" / "nmpc"
    assert codegen.cache_dir(tmp_path / "mine") == tmp_path / "mine" / "nmpc"
    monkeypatch.delenv("RALTPER_CACHE_DIR")
    assert codegen.cache_dir() == Path.home() / ".cache" / "raltper_gym" / "nmpc"


@pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler on this machine")
def test_the_same_key_with_other_functions_compiles_anew(
    tmp_path: Path, compile_calls: list[list[str]]
) -> None:
    """The functions are part of the hash: a caller whose key forgot a change in what it
    compiles (here: an output made dense) never loads the library of the old functions."""
    import casadi as ca

    x = ca.SX.sym("x", 3)
    y = ca.SX(3, 1)  # a structural zero in the middle
    y[0], y[2] = x[0], x[2]
    sparse = ca.Function("f", [x], [y])
    dense = ca.Function("f", [x], [ca.densify(y)])
    assert sparse.nnz_out(0) == 2 and dense.nnz_out(0) == 3
    one = codegen.compiled_library("probe", [sparse], "key", tmp_path)
    two = codegen.compiled_library("probe", [dense], "key", tmp_path)
    again = codegen.compiled_library("probe", [dense], "key", tmp_path)
    assert one is not None and two is not None and again is not None
    assert one.path != two.path and (one.how, two.how, again.how) == ("compiled",) * 2 + ("cached",)
    assert again.path == two.path and len(compile_calls) == 2
    assert ca.external("f", str(two.path)).nnz_out(0) == 3
