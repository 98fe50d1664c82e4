"""The RTI's QPs on HPIPM built from source (BLASFEO's AVX2 kernels), beside PIQP's package.

    LD_LIBRARY_PATH=DIR python benchmarks/qp_hpipm_native.py --hpipm-python PATH
        [--modes balance speed_abs] [--replay-seeds 1] [--highway-steps 100]

Is a Riccati-based interior point at native speed faster on sqp-rti's QPs than PIQP (the
question docs/benchmarks.md, "Solver backends", answers)? The QPs are those of
``benchmarks/nmpc_backends.py``'s part 4 (one replay of sqp-rti gauss-newton + codegen over
recorded IPOPT cycles: the lane, the paper open area, the highway with K = 5), each mapped
stage by stage onto HPIPM's OCP QP and solved by HPIPM in each ``--modes`` and by a
persistent :class:`planners.nmpc.qp.PiqpQP`, interleaved QP by QP. Stage ``k``: the state
``x_k`` (with ``u_{k−1}``), the inputs ``u_k`` = the controls plus the stage's duals and
slacks, the dynamics rows as ``x_{k+1} = A_k x_k + B_k u_k + b_k``, the path rows as
``C_k x_k + D_k u_k`` between masked bounds, the finite variable bounds as boxes. Only the
solve is timed (one ctypes call); the mapping (dense, in Python) is not.

HPIPM is not a dependency (neither it nor BLASFEO is on PyPI, and CasADi's bundled BLASFEO
has the generic kernels). To build it (docs/benchmarks.md: BLASFEO 0ab5db32, HPIPM 87ef7a6;
BLASFEO's shared Haswell build misses its single-precision ``kernel_sgemv_*_libc``, so the
static library and that file are linked into one ``libhpipm.so``)::

    cmake -S blasfeo -B bl -DTARGET=X64_INTEL_HASWELL -DBUILD_SHARED_LIBS=OFF \\
        -DCMAKE_POSITION_INDEPENDENT_CODE=ON -DCMAKE_INSTALL_PREFIX=$P && make -C bl install
    cmake -S hpipm -B hp -DTARGET=AVX -DBLASFEO_PATH=$P -DBUILD_SHARED_LIBS=ON \\
        -DHPIPM_TESTING=OFF && make -C hp -k   # compiles the objects; the link step fails
    gcc -O3 -fPIC -mavx2 -mfma -DTARGET_X64_INTEL_HASWELL -DLA_HIGH_PERFORMANCE \\
        -DMF_PANELMAJ -DSP_ROUTINES -I$P/include -c blasfeo/kernel/generic/kernel_sgemv_4_lib.c
    gcc -shared -o $P/lib/libhpipm.so $(find hp/CMakeFiles/hpipm.dir -name '*.o') \\
        kernel_sgemv_4_lib.o -Wl,--whole-archive $P/lib/libblasfeo.a -Wl,--no-whole-archive -lm

then ``LD_LIBRARY_PATH=$P/lib`` and ``--hpipm-python hpipm/interfaces/python/hpipm_python``.
Without them the script says so and exits 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
# the recordings and QPs of nmpc_backends.py's part 4
import nmpc_backends as nb

from planners.nmpc.backends import SqpRtiBackend
from planners.nmpc.qp import PiqpQP, QPData

#: HPIPM's stopping tolerances: the RTI's PIQP tolerance (planners.nmpc.qp.PIQP_SETTINGS)
TOL = 1e-6
#: HPIPM's bound for a masked (absent) side of a bound
BIG = 1e8


class HpipmOCP:
    """One recorded QP layout on HPIPM's OCP QP (the stage map of the module docstring)."""

    def __init__(self, hp: Any, backend: SqpRtiBackend, mode: str, first: QPData) -> None:
        st = backend.problem.stage_structure()
        self.N, nx, nu, ng = st.N, st.nx, st.nu, st.ng
        self.name = f"hpipm {mode}"
        self._hr, self._hc = (np.asarray(v, dtype=int) for v in backend._h_sp.get_triplet())
        self._ar, self._ac = (np.asarray(v, dtype=int) for v in backend._a_sp.get_triplet())
        self.n, self.m = int(backend._h_sp.size1()), int(backend._a_sp.size1())
        starts = np.concatenate([[0], np.cumsum([a + b for a, b in zip(nx, nu, strict=True)])])
        self.xi = [starts[k] + np.arange(nx[k]) for k in range(self.N + 1)]
        self.ui = [starts[k] + nx[k] + np.arange(nu[k]) for k in range(self.N + 1)]
        rows, self.dyn, self.path = 0, [], []
        for k in range(self.N + 1):
            if k < self.N:
                self.dyn.append(rows + np.arange(nx[k + 1]))
                rows += nx[k + 1]
            self.path.append(rows + np.arange(ng[k]))
            rows += ng[k]
        if starts[-1] != self.n or rows != self.m:
            raise ValueError("the QP is not in the stage order of stage_structure()")
        finite = np.isfinite(first.lbx) | np.isfinite(first.ubx)
        self.bx = [idx[finite[idx]] for idx in self.xi]
        self.bu = [idx[finite[idx]] for idx in self.ui]
        dim = hp.hpipm_ocp_qp_dim(self.N)
        for k in range(self.N + 1):
            for field, value in (("nx", nx[k]), ("nu", nu[k]), ("ng", ng[k])):
                dim.set(field, int(value), k)
            dim.set("nbx", len(self.bx[k]), k)
            dim.set("nbu", len(self.bu[k]), k)
        self._qp, self._sol = hp.hpipm_ocp_qp(dim), hp.hpipm_ocp_qp_sol(dim)
        arg = hp.hpipm_ocp_qp_solver_arg(dim, mode)
        arg.set("iter_max", 100)
        for field in ("tol_stat", "tol_eq", "tol_ineq", "tol_comp"):
            arg.set(field, TOL)
        self._solver = hp.hpipm_ocp_qp_solver(dim, arg)
        self.iterations: list[int] = []

    def _dense(self, q: QPData) -> tuple[np.ndarray, np.ndarray]:
        H = np.zeros((self.n, self.n))
        np.add.at(H, (self._hr, self._hc), q.h)
        J = np.zeros((self.m, self.n))
        np.add.at(J, (self._ar, self._ac), q.a)
        return H, J

    def check_structure(self, q: QPData) -> None:
        """H block-diagonal by stage, each row within its stage, the next state's block of
        each dynamics row invertible (the mapping's assumptions)."""
        H, J = self._dense(q)
        for k in range(self.N + 1):
            own = np.zeros(self.n, dtype=bool)
            own[self.xi[k]] = own[self.ui[k]] = True
            if np.any(H[np.ix_(own, ~own)]):
                raise ValueError(f"the Hessian couples stage {k} to another")
            if np.any(J[np.ix_(self.path[k], ~own)]):
                raise ValueError(f"a path row of stage {k} reaches another stage")
            if k < self.N:
                own[self.xi[k + 1]] = True
                if np.any(J[np.ix_(self.dyn[k], ~own)]):
                    raise ValueError(f"a dynamics row of stage {k} reaches a third stage")
                np.linalg.inv(J[np.ix_(self.dyn[k], self.xi[k + 1])])

    def load(self, q: QPData) -> None:
        H, J = self._dense(q)
        qp = self._qp
        for k in range(self.N + 1):
            X, U = self.xi[k], self.ui[k]
            qp.set("Q", H[np.ix_(X, X)], k)
            qp.set("R", H[np.ix_(U, U)], k)
            qp.set("S", H[np.ix_(U, X)], k)
            qp.set("q", q.g[X], k)
            qp.set("r", q.g[U], k)
            if k < self.N:
                R = self.dyn[k]
                Einv = np.linalg.inv(J[np.ix_(R, self.xi[k + 1])])
                qp.set("A", -Einv @ J[np.ix_(R, X)], k)
                qp.set("B", -Einv @ J[np.ix_(R, U)], k)
                qp.set("b", Einv @ q.lba[R], k)
            P = self.path[k]
            qp.set("C", J[np.ix_(P, X)], k)
            qp.set("D", J[np.ix_(P, U)], k)
            self._bounds("lg", "ug", q.lba[P], q.uba[P], k)
            for kind, idx, cols in (("x", self.bx[k], X), ("u", self.bu[k], U)):
                if len(idx):
                    qp.set(f"idxb{kind}", np.searchsorted(cols, idx), k)
                    self._bounds(f"lb{kind}", f"ub{kind}", q.lbx[idx], q.ubx[idx], k)

    def _bounds(self, lo_name: str, hi_name: str, lo: np.ndarray, hi: np.ndarray, k: int) -> None:
        qp = self._qp
        qp.set(lo_name, np.where(np.isfinite(lo), lo, -BIG), k)
        qp.set(hi_name, np.where(np.isfinite(hi), hi, BIG), k)
        qp.set(f"{lo_name}_mask", np.isfinite(lo).astype(float), k)
        qp.set(f"{hi_name}_mask", np.isfinite(hi).astype(float), k)

    def solve_loaded(self) -> np.ndarray | None:
        self._solver.solve(self._qp, self._sol)
        self.iterations.append(int(self._solver.get("iter")))
        if int(self._solver.get("status")) != 0:
            return None
        d = np.zeros(self.n)
        for k in range(self.N + 1):
            d[self.xi[k]] = np.ravel(self._sol.get("x", k))
            d[self.ui[k]] = np.ravel(self._sol.get("u", k))
        return d


def compare(
    hp: Any, backend: SqpRtiBackend, qps: Sequence[QPData], modes: Sequence[str]
) -> dict[str, dict[str, Any]]:
    """PIQP's package and HPIPM in each mode on every QP, interleaved in a rotating order."""
    hpipm = [HpipmOCP(hp, backend, mode, qps[0]) for mode in modes]
    hpipm[0].check_structure(qps[0])
    piqp = PiqpQP(backend._h_sp, backend._a_sp)  # every row: the same QP as HPIPM's
    names = [piqp.name, *(s.name for s in hpipm)]
    out: dict[str, dict[str, Any]] = {n: {"ms": [], "failed": 0, "dd": []} for n in names}
    for i, q in enumerate(qps):
        steps: dict[str, np.ndarray | None] = {}
        for name in names[i % len(names) :] + names[: i % len(names)]:
            if name == piqp.name:
                t0 = time.perf_counter()
                step = piqp.solve(q)
                out[name]["ms"].append(1e3 * (time.perf_counter() - t0))
                steps[name] = None if step is None else step[0]
            else:
                solver = hpipm[names.index(name) - 1]
                solver.load(q)
                t0 = time.perf_counter()
                steps[name] = solver.solve_loaded()
                out[name]["ms"].append(1e3 * (time.perf_counter() - t0))
        ref = steps[piqp.name]
        for name, d in steps.items():
            if d is None:
                out[name]["failed"] += 1
            elif ref is not None and name != piqp.name:
                out[name]["dd"].append(float(np.max(np.abs(d - ref))))
    for solver in hpipm:
        out[solver.name]["iters"] = solver.iterations
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hpipm-python", required=True, help="HPIPM's interfaces/python/hpipm_python")
    ap.add_argument("--modes", nargs="+", default=["balance", "speed_abs"])
    ap.add_argument("--replay-seeds", type=int, default=1, help="lane seeds recorded")
    ap.add_argument("--highway-steps", type=int, default=100)
    args = ap.parse_args(argv)
    sys.path.insert(0, args.hpipm_python)
    try:
        hp = importlib.import_module("hpipm_python")
        hp.hpipm_ocp_qp_dim(1)  # loads libhpipm.so
    except (ImportError, OSError) as err:
        print(f"qp_hpipm_native: HPIPM not usable ({err}); see this script's docstring")
        return 2
    print(
        f"### The RTI's QPs on native HPIPM ({platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f})\n",
        flush=True,
    )
    for label, env_id, seeds, steps in (
        ("lane", "RaltperLane-v0", range(args.replay_seeds), 400),
        ("open area", "RaltperOpenArea-v0", range(1), 400),
        ("highway K=5", "RaltperHighway-v0", range(1), args.highway_steps),
    ):
        rec = nb.record(*nb.recording_case(env_id), seeds, steps)
        backend, qps = nb.record_qps(rec)
        out = compare(hp, backend, qps, args.modes)
        print(f"#### {label}: {len(qps)} QPs\n")
        print("| QP solver | median ms | p90 ms | median iters | failed | max abs Δd vs piqp |")
        print("|---|---:|---:|---:|---:|---:|")
        for name, o in out.items():
            iters = f"{np.median(o['iters']):.0f}" if "iters" in o else "–"
            dd = f"{max(o['dd']):.1e}" if o["dd"] else "–"
            print(
                f"| {name} | {np.median(o['ms']):.2f} | {np.percentile(o['ms'], 90):.2f} | "
                f"{iters} | {o['failed']} | {dd} |"
            )
        print(flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
