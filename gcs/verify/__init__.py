"""Offline verification of altitude controllers: the seed paper's benchmark and Monte Carlo.

Scenarios as strict JSON files (`scenario`, `build`), the emulator's plane loops
vectorised (`loops`), the controllers compared and their batched forms
(`controllers`), a batched closed-loop simulator over the full nonlinear plane
(`batchsim`), the design chain (`design`), the comparison and its plots (`paper`,
`plots`), seeded Monte Carlo campaigns in-process or on Dask (`montecarlo`), and
``gcs bench`` (`command`). The ground station may use `sim` here: nothing talks to a
vehicle.

Names are imported lazily (``gcs bench`` is wired into ``gcs``, whose start-up must not
pay for numba and the simulator).
"""

import importlib

__all__ = ["VerifyError", "ScenarioError", "ControllerMismatch", "Scenario", "load_scenario",
           "parse_scenario", "scenario_names", "DefaultLoop", "StateSpaceController",
           "PreviewController", "check_controller", "FIGURES", "GustSpec", "RunDraws", "SimResult",
           "SimSetup", "simulate", "Built", "build_setup", "draws", "run_seed"]

_WHERE = {"VerifyError": "errors", "ScenarioError": "errors", "ControllerMismatch": "errors",
          "Scenario": "scenario", "load_scenario": "scenario", "parse_scenario": "scenario",
          "scenario_names": "scenario", "DefaultLoop": "controllers", "StateSpaceController": "controllers",
          "PreviewController": "controllers", "check_controller": "controllers", "FIGURES": "batchsim",
          "GustSpec": "batchsim", "RunDraws": "batchsim", "SimResult": "batchsim", "SimSetup": "batchsim",
          "simulate": "batchsim", "Built": "build", "build_setup": "build", "draws": "build",
          "run_seed": "build"}


def __getattr__(name):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'gcs.verify' has no attribute {name!r}")
    return getattr(importlib.import_module(f"gcs.verify.{module}"), name)
