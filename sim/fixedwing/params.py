"""Physical parameters of the fixed-wing airframe and their packed layout.

The default set is the Aerosonde small UAV published by Beard & McLain
("Small Unmanned Aircraft", public parameters). Every field carries its valid
range (``sim.validation.bounded``); :func:`pack` validates a parameter set and
flattens it, in field order, into the float64 vector the compiled derivative
reads through the ``I_*`` index constants below.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from sim.errors import SimConfigError
from sim.validation import bounded, check_finite, validate_params

__all__ = ["FixedWingParams", "pack", "N_PACKED", "PACKED_FIELDS"]

_BIG = 1.0e3  # generous bound on dimensionless coefficients: catches unit mistakes, not design


@dataclass(frozen=True)
class FixedWingParams:
    """Aerosonde-class fixed-wing parameters (SI units, radians).

    Attributes
    ----------
    mass : float
        Total mass (kg).
    jx, jy, jz, jxz : float
        Inertia about body axes and the xz product (kg·m²); the tensor is
        ``[[jx, 0, -jxz], [0, jy, 0], [-jxz, 0, jz]]``.
    wing_area, span, chord : float
        Reference area S (m²), span b (m) and mean chord c (m).
    rho : float
        Air density (kg/m³), held constant (low-altitude flight).
    oswald : float
        Oswald efficiency e of the induced-drag term.
    c_l_0 ... c_m_delta_e : float
        Longitudinal coefficients: lift, drag and pitching moment, with
        ``*_q`` multiplying ``c q / (2 Va)`` and ``*_delta_e`` the elevator.
    stall_m, alpha0 : float
        Sharpness (1/rad) and angle (rad) of the stall blend σ(α) between the
        linear lift curve and the flat-plate lift ``2 sign(α) sin²α cos α``.
    epsilon : float
        The ε of the published table. Beard & McLain's equations do not use it;
        it is kept so the set matches the table.
    c_d_p : float
        Parasitic drag of the polynomial polar
        ``CD(α) = CDp + (CL0 + CLα α)² / (π e AR)`` the model uses.
    c_d_0, c_d_alpha : float
        The table's linear drag fit ``CD0 + CDα α``; kept for reference and for
        linear-design users, not used by the nonlinear model.
    c_y_*, c_ell_*, c_n_* : float
        Lateral coefficients: side force, rolling and yawing moment, with
        ``*_p``/``*_r`` multiplying ``b p / (2 Va)`` and ``b r / (2 Va)``.
    prop_area, prop_c, motor_k : float
        Thrust model ``T = ½ ρ S_prop C_prop ((k_motor δt)² − Va²)`` (Beard &
        McLain, 1st ed.) along body x: disc area of the 20 in propeller (m²),
        thrust coefficient, and the exit speed at full throttle (m/s). C_prop and
        k_motor are chosen so level trim at 25 m/s needs about 0.6 throttle and
        static thrust is about 0.45 of the weight (the book's C_prop = 1,
        k_motor = 80 give over 7 times the weight).
    tau_elevator, tau_aileron, tau_rudder, tau_throttle : float
        First-order lag time constants of the actuators (s).
    rate_elevator, rate_aileron, rate_rudder, rate_throttle : float
        Actuator rate limits (rad/s, throttle 1/s).
    max_elevator, max_aileron, max_rudder : float
        Symmetric deflection limits (rad). Throttle is always limited to 0..1.
    ground_altitude : float
        Height of the flat ground plane (m, up positive; NED ``pd = −ground_altitude``).
    nose_gear_x, main_gear_x, main_gear_y, gear_z : float
        Body-axis positions of the tricycle gear contact points (m): nose wheel
        at ``(nose_gear_x, 0, gear_z)``, main wheels at ``(main_gear_x, ±main_gear_y, gear_z)``.
    gear_stiffness, gear_damping : float
        Spring (N/m) and damper (N·s/m) of each contact point.
    mu_roll, mu_side : float
        Rolling and side friction coefficients of the wheels.
    friction_speed : float
        Speed (m/s) below which Coulomb friction is blended to viscous, so the
        equations stay smooth at rest.
    nose_steer : float
        Nose-wheel steering angle per rudder deflection (rad/rad). Positive:
        the wheel turns the nose the same way as the rudder yaws it in the air
        (a positive, nose-left ``δr`` turns the wheel left).
    """

    # Mass and geometry
    mass: float = bounded(11.0, 0.1, 1.0e4)
    jx: float = bounded(0.8244, 1.0e-4, 1.0e5)
    jy: float = bounded(1.135, 1.0e-4, 1.0e5)
    jz: float = bounded(1.759, 1.0e-4, 1.0e5)
    jxz: float = bounded(0.1204, -1.0e5, 1.0e5)
    wing_area: float = bounded(0.55, 1.0e-3, 1.0e3)
    span: float = bounded(2.8956, 1.0e-2, 1.0e2)
    chord: float = bounded(0.18994, 1.0e-3, 1.0e2)
    rho: float = bounded(1.2682, 0.01, 2.0)
    oswald: float = bounded(0.9, 0.1, 1.0)
    # Longitudinal aerodynamics
    c_l_0: float = bounded(0.23, -_BIG, _BIG)
    c_l_alpha: float = bounded(5.61, 0.0, _BIG)
    c_l_q: float = bounded(7.95, -_BIG, _BIG)
    c_l_delta_e: float = bounded(0.13, -_BIG, _BIG)
    c_d_0: float = bounded(0.0424, 0.0, _BIG)
    c_d_alpha: float = bounded(0.132, -_BIG, _BIG)
    c_d_p: float = bounded(0.043, 0.0, _BIG)
    c_d_q: float = bounded(0.0, -_BIG, _BIG)
    c_d_delta_e: float = bounded(0.0135, -_BIG, _BIG)
    c_m_0: float = bounded(0.0135, -_BIG, _BIG)
    c_m_alpha: float = bounded(-2.74, -_BIG, _BIG)
    c_m_q: float = bounded(-38.21, -_BIG, _BIG)
    c_m_delta_e: float = bounded(-0.99, -_BIG, _BIG)
    stall_m: float = bounded(50.0, 1.0, 1.0e3)
    alpha0: float = bounded(0.47, 0.05, 1.5)
    epsilon: float = bounded(0.16, 0.0, _BIG)
    # Lateral aerodynamics
    c_y_0: float = bounded(0.0, -_BIG, _BIG)
    c_y_beta: float = bounded(-0.98, -_BIG, _BIG)
    c_y_p: float = bounded(0.0, -_BIG, _BIG)
    c_y_r: float = bounded(0.0, -_BIG, _BIG)
    c_y_delta_a: float = bounded(0.075, -_BIG, _BIG)
    c_y_delta_r: float = bounded(0.19, -_BIG, _BIG)
    c_ell_0: float = bounded(0.0, -_BIG, _BIG)
    c_ell_beta: float = bounded(-0.13, -_BIG, _BIG)
    c_ell_p: float = bounded(-0.51, -_BIG, _BIG)
    c_ell_r: float = bounded(0.25, -_BIG, _BIG)
    c_ell_delta_a: float = bounded(0.17, -_BIG, _BIG)
    c_ell_delta_r: float = bounded(0.0024, -_BIG, _BIG)
    c_n_0: float = bounded(0.0, -_BIG, _BIG)
    c_n_beta: float = bounded(0.073, -_BIG, _BIG)
    c_n_p: float = bounded(0.069, -_BIG, _BIG)
    c_n_r: float = bounded(-0.095, -_BIG, _BIG)
    c_n_delta_a: float = bounded(-0.011, -_BIG, _BIG)
    c_n_delta_r: float = bounded(-0.069, -_BIG, _BIG)
    # Propulsion
    prop_area: float = bounded(0.2027, 1.0e-4, 1.0e2)
    prop_c: float = bounded(0.08, 0.0, 10.0)
    motor_k: float = bounded(68.0, 0.0, 1.0e3)
    # Actuators
    tau_elevator: float = bounded(0.03, 1.0e-3, 5.0)
    tau_aileron: float = bounded(0.03, 1.0e-3, 5.0)
    tau_rudder: float = bounded(0.03, 1.0e-3, 5.0)
    tau_throttle: float = bounded(0.2, 1.0e-3, 10.0)
    rate_elevator: float = bounded(6.0, 1.0e-2, 1.0e3)
    rate_aileron: float = bounded(6.0, 1.0e-2, 1.0e3)
    rate_rudder: float = bounded(6.0, 1.0e-2, 1.0e3)
    rate_throttle: float = bounded(5.0, 1.0e-2, 1.0e3)
    max_elevator: float = bounded(0.6, 0.01, 1.5)
    max_aileron: float = bounded(0.5, 0.01, 1.5)
    max_rudder: float = bounded(0.5, 0.01, 1.5)
    # Ground contact (tricycle gear on a flat plane)
    ground_altitude: float = bounded(0.0, -1.0e4, 1.0e4)
    nose_gear_x: float = bounded(0.5, 0.0, 50.0)
    main_gear_x: float = bounded(-0.1, -50.0, 0.0)
    main_gear_y: float = bounded(0.4, 0.01, 50.0)
    gear_z: float = bounded(0.25, 0.0, 10.0)
    gear_stiffness: float = bounded(2000.0, 1.0, 1.0e7)
    gear_damping: float = bounded(80.0, 0.0, 1.0e6)
    mu_roll: float = bounded(0.04, 0.0, 2.0)
    mu_side: float = bounded(0.8, 0.0, 2.0)
    friction_speed: float = bounded(0.1, 1.0e-3, 10.0)
    nose_steer: float = bounded(0.6, -2.0, 2.0)


PACKED_FIELDS = tuple(f.name for f in dataclasses.fields(FixedWingParams))
N_PACKED = len(PACKED_FIELDS)
_INDEX = {name: i for i, name in enumerate(PACKED_FIELDS)}


def pack(params: FixedWingParams) -> np.ndarray:
    """Validate ``params`` and return its fields as a float64 vector.

    Raises
    ------
    SimConfigError
        naming the field that is of the wrong type, non-finite, out of its
        range, or (``jxz``) makes the inertia tensor singular.
    """
    if not isinstance(params, FixedWingParams):
        raise SimConfigError("params", f"expected FixedWingParams, got {type(params).__name__}")
    # validate_params skips strings and None; every field here must be a number.
    for name in PACKED_FIELDS:
        check_finite(name, getattr(params, name))
    validate_params(params)
    # The rigid body inverts [[jx, -jxz], [-jxz, jz]]; it must stay positive definite.
    if params.jx * params.jz <= params.jxz ** 2:
        raise SimConfigError("jxz", f"jx·jz must exceed jxz² (got jxz={params.jxz!r})")
    return np.array([float(getattr(params, name)) for name in PACKED_FIELDS], dtype=np.float64)


# Index of each field in the packed vector (read by the compiled model).
I_MASS = _INDEX["mass"]
I_JX = _INDEX["jx"]
I_JY = _INDEX["jy"]
I_JZ = _INDEX["jz"]
I_JXZ = _INDEX["jxz"]
I_S = _INDEX["wing_area"]
I_B = _INDEX["span"]
I_C = _INDEX["chord"]
I_RHO = _INDEX["rho"]
I_E = _INDEX["oswald"]
I_CL0 = _INDEX["c_l_0"]
I_CLA = _INDEX["c_l_alpha"]
I_CLQ = _INDEX["c_l_q"]
I_CLDE = _INDEX["c_l_delta_e"]
I_CDP = _INDEX["c_d_p"]
I_CDQ = _INDEX["c_d_q"]
I_CDDE = _INDEX["c_d_delta_e"]
I_CM0 = _INDEX["c_m_0"]
I_CMA = _INDEX["c_m_alpha"]
I_CMQ = _INDEX["c_m_q"]
I_CMDE = _INDEX["c_m_delta_e"]
I_STALL_M = _INDEX["stall_m"]
I_ALPHA0 = _INDEX["alpha0"]
I_CY0 = _INDEX["c_y_0"]
I_CYB = _INDEX["c_y_beta"]
I_CYP = _INDEX["c_y_p"]
I_CYR = _INDEX["c_y_r"]
I_CYDA = _INDEX["c_y_delta_a"]
I_CYDR = _INDEX["c_y_delta_r"]
I_CL_0 = _INDEX["c_ell_0"]
I_CL_B = _INDEX["c_ell_beta"]
I_CL_P = _INDEX["c_ell_p"]
I_CL_R = _INDEX["c_ell_r"]
I_CL_DA = _INDEX["c_ell_delta_a"]
I_CL_DR = _INDEX["c_ell_delta_r"]
I_CN0 = _INDEX["c_n_0"]
I_CNB = _INDEX["c_n_beta"]
I_CNP = _INDEX["c_n_p"]
I_CNR = _INDEX["c_n_r"]
I_CNDA = _INDEX["c_n_delta_a"]
I_CNDR = _INDEX["c_n_delta_r"]
I_SPROP = _INDEX["prop_area"]
I_CPROP = _INDEX["prop_c"]
I_KMOTOR = _INDEX["motor_k"]
I_TAU_E = _INDEX["tau_elevator"]
I_TAU_A = _INDEX["tau_aileron"]
I_TAU_R = _INDEX["tau_rudder"]
I_TAU_T = _INDEX["tau_throttle"]
I_RATE_E = _INDEX["rate_elevator"]
I_RATE_A = _INDEX["rate_aileron"]
I_RATE_R = _INDEX["rate_rudder"]
I_RATE_T = _INDEX["rate_throttle"]
I_MAX_E = _INDEX["max_elevator"]
I_MAX_A = _INDEX["max_aileron"]
I_MAX_R = _INDEX["max_rudder"]
I_GROUND = _INDEX["ground_altitude"]
I_NOSE_X = _INDEX["nose_gear_x"]
I_MAIN_X = _INDEX["main_gear_x"]
I_MAIN_Y = _INDEX["main_gear_y"]
I_GEAR_Z = _INDEX["gear_z"]
I_GEAR_K = _INDEX["gear_stiffness"]
I_GEAR_C = _INDEX["gear_damping"]
I_MU_ROLL = _INDEX["mu_roll"]
I_MU_SIDE = _INDEX["mu_side"]
I_V_FRICTION = _INDEX["friction_speed"]
I_NOSE_STEER = _INDEX["nose_steer"]
