"""Controller synthesis from identified models: weights, H∞ / H2 / mixed H2/H∞ (LMI),
preview LQR, PID loop shaping, reduction and discretisation, the reference-rate
feed-forward of a 2-DOF loop, a verification gate and ``.param`` export. Pure numerics over python-control LTI objects; no MAVLink.

Sign convention throughout: e = r − y, u = K e (python-control's mixsyn convention;
``control.feedback(P*K, 1)`` is the closed loop).
"""

from .errors import GateFailure, SynthesisError
from .weights import (FranchekWeights, check_weight, fit_weight, franchek_weights,
                      minimum_phase)
from .plant import GeneralizedPlant, MixedPlant, mixed_plant, tracking_plant
from .hinf import HinfResult, hinf_controller, hinf_gamma_opt, hinf_mixsyn
from .h2 import H2Result, h2_controller, h2_tracking
from .regions import Disc, HalfPlane, PoleRegion, Sector, parse_region
from .lmi import MixedResult, lmi_gamma_min, mixed_h2hinf, mixed_synthesis
from .preview import PreviewGains, preview_gains, preview_gains_dare
from .pid import (CascadeStage, PIDGains, design_cascade, helicopter_cascade,
                  pid_at_crossover, plane_pitch_altitude_cascade)
from .reduce import ReductionResult, reduce_controller
from .discretize import check_sampling, discretize_controller, discretize_plant
from .feedforward import effort_limited_share, rate_feedforward, reference_step, velocity_gain
from .gate import Check, GateReport, GateSpec, verify_design
from .export import controller_params, export_controller, export_pid, param_crc

__all__ = [
    "SynthesisError", "GateFailure",
    "FranchekWeights", "franchek_weights", "fit_weight", "minimum_phase", "check_weight",
    "GeneralizedPlant", "MixedPlant", "tracking_plant", "mixed_plant",
    "HinfResult", "hinf_mixsyn", "hinf_gamma_opt", "hinf_controller",
    "H2Result", "h2_controller", "h2_tracking",
    "HalfPlane", "Disc", "Sector", "PoleRegion", "parse_region",
    "MixedResult", "mixed_h2hinf", "mixed_synthesis", "lmi_gamma_min",
    "PreviewGains", "preview_gains", "preview_gains_dare",
    "PIDGains", "pid_at_crossover", "CascadeStage", "design_cascade", "helicopter_cascade",
    "plane_pitch_altitude_cascade",
    "ReductionResult", "reduce_controller",
    "discretize_controller", "discretize_plant", "check_sampling",
    "velocity_gain", "rate_feedforward", "reference_step", "effort_limited_share",
    "Check", "GateSpec", "GateReport", "verify_design",
    "controller_params", "export_controller", "export_pid", "param_crc",
]
