"""NMPCConfig: the backend settings are validated with messages that name the fix."""

from __future__ import annotations

from typing import Any

import pytest

from planners.nmpc import BACKENDS, QP_SOLVERS, NMPCConfig, NMPCProblem
from raltper_gym.dynamics import DifferentialDrive
from raltper_gym.geometry import Polygon


def test_backend_names_are_checked() -> None:
    for name in BACKENDS:
        assert NMPCConfig(backend=name).backend == name  # type: ignore[arg-type]
    assert NMPCConfig().backend == "ipopt"  # the default until another matches IPOPT
    with pytest.raises(ValueError, match="ipopt, fatrop, sqp-rti") as err:
        NMPCConfig(backend="acados")  # type: ignore[arg-type]
    assert "'acados'" in str(err.value)


def test_rti_settings_are_checked() -> None:
    assert set(QP_SOLVERS) == {"piqp", "piqp-casadi", "hpipm", "osqp"}
    with pytest.raises(ValueError, match="piqp, piqp-casadi, hpipm, osqp"):
        NMPCConfig(qp_solver="qpoases")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rti_max_iter"):
        NMPCConfig(rti_max_iter=0)
    with pytest.raises(ValueError, match="rti_hessian"):
        NMPCConfig(rti_hessian="bfgs")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="fatrop_mu_init"):
        NMPCConfig(fatrop_mu_init=0.0)
    assert NMPCConfig().qp_screen == 0.3 and NMPCConfig(qp_screen=None).qp_screen is None
    for bad in (0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="qp_screen must be > 0 or None"):
            NMPCConfig(qp_screen=bad)
    for wrong in (True, "0.3"):
        with pytest.raises(TypeError, match="qp_screen must be a number or None"):
            NMPCConfig(qp_screen=wrong)  # type: ignore[arg-type]
    assert NMPCConfig().qp_far_blocks is True
    for wrong in (1, "yes", None):
        with pytest.raises(TypeError, match="qp_far_blocks must be a bool"):
            NMPCConfig(qp_far_blocks=wrong)  # type: ignore[arg-type]
    assert NMPCConfig().rti_dual_repair is False
    with pytest.raises(ValueError, match="max_iter_cold"):
        NMPCConfig(max_iter_cold=0)
    with pytest.raises(TypeError, match="rti_dual_repair"):
        NMPCConfig(rti_dual_repair=1)  # type: ignore[arg-type]
    assert NMPCConfig().rti_rescue is False
    with pytest.raises(TypeError, match="rti_rescue must be True or False"):
        NMPCConfig(rti_rescue="yes")  # type: ignore[arg-type]


def test_codegen_settings_are_checked() -> None:
    with pytest.raises(TypeError, match="codegen"):
        NMPCConfig(codegen="yes")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="codegen_dir"):
        NMPCConfig(codegen_dir=3)  # type: ignore[arg-type]
    cfg = NMPCConfig.from_dict({"backend": "sqp-rti", "codegen": True})
    assert cfg.explicit_fields == {"backend", "codegen"}


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"max_iter": 2.5}, TypeError, "NMPCConfig.max_iter must be an int, got 2.5"),
        ({"max_iter": "200"}, TypeError, "NMPCConfig.max_iter must be an int, got '200'"),
        ({"horizon": 2.7}, TypeError, "NMPCConfig.horizon must be an int"),
        ({"rti_max_iter": 1.5}, TypeError, "NMPCConfig.rti_max_iter must be an int"),
        ({"soft": "no"}, TypeError, "NMPCConfig.soft must be True or False"),
        ({"smooth": 1}, TypeError, "NMPCConfig.smooth must be True or False"),
        ({"w_ref": "1"}, TypeError, "NMPCConfig.w_ref must be a number"),
        ({"dt": float("nan")}, ValueError, "NMPCConfig.dt must be finite"),
        ({"ipopt_options": [1]}, TypeError, "NMPCConfig.ipopt_options must be a dict"),
        ({"w_u": -1.0}, ValueError, "w_u must be >= 0"),
        ({"tol": -1e-4}, ValueError, "tol must be > 0"),
        ({"eps": 0.0}, ValueError, "eps must be > 0"),
        ({"acceptable_iter": -1}, ValueError, "acceptable_iter must be >= 0"),
    ],
)
def test_every_field_is_type_and_range_checked(
    kwargs: dict[str, object], error: type[Exception], message: str
) -> None:
    # a float max_iter used to be accepted (IPOPT then stopped early), a string one crashed
    # inside CasADi at the first solve, and soft="no" counted as True
    with pytest.raises(error, match=message.replace("(", r"\(").replace(".", r"\.")):
        NMPCConfig(**kwargs)  # type: ignore[arg-type]


def test_numpy_scalars_and_ints_for_floats_are_accepted() -> None:
    import numpy as np

    cfg = NMPCConfig(horizon=np.int64(12), dt=1, w_u=0, soft=np.bool_(True), max_cpu_time=None)
    assert cfg.horizon == 12 and cfg.dt == 1


def test_ipopt_options_are_checked() -> None:
    """Keys are option names, values IPOPT's types; a wrong one is refused at construction
    (a non-string key had crashed in the problem cache's sort, a list in CasADi)."""
    assert NMPCConfig(ipopt_options={"mu_strategy": "adaptive", "tol": 1e-6}).ipopt_options
    with pytest.raises(TypeError, match=r"ipopt_options keys must be IPOPT option names"):
        NMPCConfig(ipopt_options={1: 2})  # type: ignore[dict-item]
    for wrong in ([1], {"a": 1}, None, True):
        with pytest.raises(TypeError, match=r"ipopt_options\['tol'\] must be a string"):
            NMPCConfig(ipopt_options={"tol": wrong})
    with pytest.raises(ValueError, match=r"ipopt_options\['tol'\] must be finite"):
        NMPCConfig(ipopt_options={"tol": float("nan")})


@pytest.mark.parametrize(
    ("options", "reason"),
    [
        ({"bogus_option": 1}, "No such IPOPT option: bogus_option"),
        ({"print_level": "loud"}, "type mismatch"),
    ],
)
def test_ipopt_refusing_an_option_names_the_setting(options: dict[str, Any], reason: str) -> None:
    """IPOPT's refusal of an option is a ValueError naming NMPCConfig.ipopt_options (it was a
    RuntimeError from deep inside CasADi when the problem was built)."""
    cfg = NMPCConfig(horizon=3, ipopt_options=options)
    with pytest.raises(ValueError, match=r"NMPCConfig\.ipopt_options") as err:
        NMPCProblem(DifferentialDrive(), Polygon.rectangle(1.0, 0.5), cfg)
    assert reason in str(err.value)
