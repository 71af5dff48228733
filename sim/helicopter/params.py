"""Physical parameters of the helicopter airframe and their packed form.

:class:`HelicopterParams` holds the truth model of an X-Cell-class miniature
helicopter (the BabyLion of the reference thesis) as stability derivatives at
hover plus the physical numbers needed for trim: mass, inertia, rotor geometry,
control ranges, servo and yaw-gyro dynamics, and the skid ground contact.
:func:`pack` checks a parameter set and flattens it, together with a few
derived rotor quantities, into the float vector the compiled derivative reads;
``PACKED_NAMES`` names every entry and the ``I_*`` constants index it.

Sign conventions: body axes forward-right-down; ``a_s > 0`` tilts the rotor
aft, ``b_s > 0`` to the right. Collective and tail-rotor derivatives are per
radian of blade pitch; cyclic-to-flapping derivatives are per unit stick.
The main rotor turns clockwise seen from above, so its torque yaws the body
nose-left and the tail rotor pushes the tail to the left.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from sim.errors import SimConfigError
from sim.rigid_body import GRAVITY
from sim.validation import bounded, validate_params

__all__ = [
    "HelicopterParams", "RotorDerived", "derived", "pack", "PACKED_NAMES", "N_PACKED",
    "collective_pitch", "tail_pitch",
]


@dataclass(frozen=True)
class HelicopterParams:
    """Helicopter truth model (SI units, radians).

    Defaults are the derived truth set of the reference notes; every field is
    range-checked by :func:`pack`.

    Attributes
    ----------
    mass : float
        Take-off mass (kg).
    Ixx, Iyy, Izz, Ixz : float
        Body inertia (kg·m²).
    Xu, Yv : float
        Rotor drag derivatives (1/s); fuselage drag is added on top as a
        quadratic term with zero slope at hover.
    Mu, Lv, Lu, Mv : float
        Speed-stability moment derivatives (rad/(m·s)).
    Lbs, Mas, Las, Mbs : float
        Rotor hub moments per radian of flapping (1/s²).
    tau : float
        Effective rotor/stabiliser-bar flapping time constant (s).
    Abs, Bas : float
        Cross-coupling of the flapping equations (1/s).
    Alon, Blat, Alat, Blon : float
        Flapping rate per unit cyclic servo position (1/s per unit stick).
    Zw : float
        Heave damping (1/s).
    Zcol : float
        Heave acceleration per radian of collective pitch (m/s² per rad).
    Zr : float
        Heave coupling with yaw rate (m/s per rad).
    Nv : float
        Weathercock yaw derivative (rad/(m·s)).
    Nr : float
        Bare-airframe yaw damping, without the gyro (1/s).
    Nped : float
        Yaw acceleration per radian of tail-rotor pitch (1/s² per rad).
    yaw_gyro : float
        1 engages the RC yaw-rate gyro, 0 removes it (values between scale it).
    gyro_rate_gain, gyro_feedback_gain : float
        Tail pitch taken off per rad/s of yaw rate and per unit of the gyro's
        feedback state (rad per rad/s).
    gyro_washout : float
        Decay rate of the gyro feedback state (1/s).
    servo_wn, servo_zeta : float
        Natural frequency (rad/s) and damping ratio of every servo.
    collective_min, collective_max : float
        Blade pitch at collective stick −1 and +1 (rad).
    tail_pitch_max : float
        Tail-rotor blade pitch at pedal stick ±1 (rad).
    tail_zero_thrust_pitch : float
        Tail-rotor pitch where the linearised tail thrust crosses zero (rad).
    tail_rotor_arm : float
        Distance of the tail-rotor hub behind the centre of gravity (m).
    tail_rotor_height : float
        Height of the tail-rotor hub above the centre of gravity (m).
    rotor_radius : float
        Main-rotor radius (m).
    rotor_speed : float
        Main-rotor speed (rad/s).
    lift_slope : float
        Blade lift-curve slope (1/rad).
    blade_drag_coeff : float
        Blade profile drag coefficient (for rotor power and torque).
    induced_power_factor : float
        Ratio of actual to ideal induced power.
    air_density : float
        Air density (kg/m³).
    fuselage_area_x, fuselage_area_y, fuselage_area_z : float
        Fuselage flat-plate drag areas along each body axis (m²).
    gear_x, gear_y, gear_z : float
        Skid contact points sit at body (±gear_x, ±gear_y, gear_z) (m).
    ground_stiffness, ground_damping : float
        Total vertical stiffness (N/m) and damping (N·s/m) of the four contacts.
    ground_friction : float
        Coulomb friction coefficient of the skids.
    friction_damping : float
        Total slope (N·s/m) of the skid friction force at small slip, shared by
        the four contacts; the force then saturates at the Coulomb limit. Larger
        values hold a parked vehicle more firmly but need shorter time steps
        (the default is stable with RK4 up to about 5 ms).
    """

    mass: float = bounded(8.845, 0.1, 500.0)
    Ixx: float = bounded(0.296, 1e-4, 500.0)
    Iyy: float = bounded(0.436, 1e-4, 500.0)
    Izz: float = bounded(0.625, 1e-4, 500.0)
    Ixz: float = bounded(0.0, -100.0, 100.0)
    Xu: float = bounded(-0.026, -10.0, 0.0)
    Yv: float = bounded(-0.026, -10.0, 0.0)
    Mu: float = bounded(0.41, -50.0, 50.0)
    Lv: float = bounded(-0.60, -50.0, 50.0)
    Lu: float = bounded(0.0, -50.0, 50.0)
    Mv: float = bounded(0.0, -50.0, 50.0)
    Lbs: float = bounded(224.7, 0.0, 5000.0)
    Mas: float = bounded(152.7, 0.0, 5000.0)
    Las: float = bounded(0.0, -5000.0, 5000.0)
    Mbs: float = bounded(0.0, -5000.0, 5000.0)
    tau: float = bounded(0.117, 0.005, 5.0)
    Abs: float = bounded(1.64, -100.0, 100.0)
    Bas: float = bounded(-1.64, -100.0, 100.0)
    Alon: float = bounded(1.20, -50.0, 50.0)
    Blat: float = bounded(1.20, -50.0, 50.0)
    Alat: float = bounded(0.066, -50.0, 50.0)
    Blon: float = bounded(-0.066, -50.0, 50.0)
    Zw: float = bounded(-0.633, -20.0, 0.0)
    Zcol: float = bounded(-91.0, -1000.0, -1.0)
    Zr: float = bounded(0.0, -50.0, 50.0)
    Nv: float = bounded(0.575, -50.0, 50.0)
    Nr: float = bounded(-0.606, -50.0, 0.0)
    Nped: float = bounded(91.4, 1.0, 2000.0)
    yaw_gyro: float = bounded(1.0, 0.0, 1.0)
    gyro_rate_gain: float = bounded(0.08, 0.0, 10.0)
    gyro_feedback_gain: float = bounded(0.2, -10.0, 10.0)
    gyro_washout: float = bounded(0.5, 0.0, 100.0)
    servo_wn: float = bounded(38.2, 1.0, 500.0)
    servo_zeta: float = bounded(0.51, 0.05, 5.0)
    collective_min: float = bounded(math.radians(-12.5), math.radians(-30.0), math.radians(30.0))
    collective_max: float = bounded(math.radians(18.0), math.radians(-30.0), math.radians(30.0))
    tail_pitch_max: float = bounded(math.radians(20.0), math.radians(1.0), math.radians(45.0))
    # 3.9 N of tail thrust at 5.7° (notes) with slope Nped·Izz/arm = 54.4 N/rad.
    tail_zero_thrust_pitch: float = bounded(math.radians(1.6), math.radians(-20.0), math.radians(20.0))
    tail_rotor_arm: float = bounded(1.05, 0.05, 20.0)
    tail_rotor_height: float = bounded(0.0, -5.0, 5.0)
    rotor_radius: float = bounded(0.686, 0.05, 20.0)
    rotor_speed: float = bounded(1500.0 * 2.0 * math.pi / 60.0, 1.0, 1000.0)
    lift_slope: float = bounded(6.0, 1.0, 7.0)
    blade_drag_coeff: float = bounded(0.010, 0.0, 0.1)
    induced_power_factor: float = bounded(1.15, 1.0, 2.0)
    air_density: float = bounded(1.225, 0.3, 1.5)
    fuselage_area_x: float = bounded(0.10, 0.0, 50.0)
    fuselage_area_y: float = bounded(0.22, 0.0, 50.0)
    fuselage_area_z: float = bounded(0.15, 0.0, 50.0)
    gear_x: float = bounded(0.20, 0.01, 10.0)
    gear_y: float = bounded(0.18, 0.01, 10.0)
    gear_z: float = bounded(0.25, 0.01, 10.0)
    ground_stiffness: float = bounded(1.0e4, 10.0, 1.0e7)
    ground_damping: float = bounded(600.0, 0.0, 1.0e6)
    ground_friction: float = bounded(0.6, 0.0, 2.0)
    friction_damping: float = bounded(1500.0, 0.0, 1.0e6)


@dataclass(frozen=True)
class RotorDerived:
    """Rotor quantities derived from a parameter set at hover (out of ground effect).

    Attributes
    ----------
    thrust_slope : float
        Main-rotor thrust per radian of collective, ``−mass·Zcol`` (N/rad).
    solidity : float
        Rotor solidity σ implied by ``Zcol`` and blade-element/momentum theory.
    chord : float
        Blade chord for a two-bladed rotor of that solidity (m).
    hover_inflow : float
        Hover inflow ratio λ = v_i/(ΩR).
    hover_collective : float
        Blade pitch that carries the weight in hover (rad).
    zero_thrust_collective : float
        Collective where the linearised thrust crosses zero (rad).
    induced_power_coeff : float
        ``κ/√(2ρA)``: induced power is this times ``|T|^1.5`` (W/N^1.5).
    profile_power : float
        Blade profile power ``ρA(ΩR)³σ·cd0/8`` (W).
    hover_power : float
        Main-rotor power at hover with thrust = weight (W).
    tail_thrust_slope : float
        Tail thrust per radian of tail pitch, ``Nped·Izz/arm`` (N/rad).
    hover_tail_thrust : float
        Tail thrust that balances the hover rotor torque (N).
    hover_tail_pitch : float
        Tail pitch giving that thrust (rad).
    """

    thrust_slope: float
    solidity: float
    chord: float
    hover_inflow: float
    hover_collective: float
    zero_thrust_collective: float
    induced_power_coeff: float
    profile_power: float
    hover_power: float
    tail_thrust_slope: float
    hover_tail_thrust: float
    hover_tail_pitch: float


def _check_relations(params: HelicopterParams) -> None:
    if params.collective_max <= params.collective_min:
        raise SimConfigError("collective_max", f"must exceed collective_min ({params.collective_min!r}),"
                                               f" got {params.collective_max!r}")
    det = params.Ixx * params.Izz - params.Ixz ** 2
    if det <= 0.0:
        raise SimConfigError("Ixz", f"inertia tensor must be positive definite, got Ixz={params.Ixz!r}")


def derived(params: HelicopterParams) -> RotorDerived:
    """Hover rotor quantities implied by ``params`` (validated first).

    The thrust model is the tangent at hover of a blade-element/momentum rotor:
    with ``C_T = (σa/2)(θ/3 − λ/2)`` and ``λ = √(C_T/2)``, ``dT/dθ`` fixes σa from
    ``Zcol``; the hover collective is then ``θ_h = 6C_T/(σa) + 1.5λ``.

    Raises
    ------
    SimConfigError
        if a field is invalid or ``Zcol`` is too large for the rotor geometry.
    """
    validate_params(params)
    _check_relations(params)
    m, g = params.mass, GRAVITY
    area = math.pi * params.rotor_radius ** 2
    tip = params.rotor_speed * params.rotor_radius
    k = params.air_density * area * tip ** 2  # thrust per unit C_T
    ct_h = m * g / k
    lam_h = math.sqrt(0.5 * ct_h)
    slope = -m * params.Zcol
    # dC_T/dθ = (σa/6)/(1 + σa/(16λ)) solved for σa; positive only if Zcol is feasible.
    denom = k / 6.0 - slope / (16.0 * lam_h)
    if denom <= 0.0:
        raise SimConfigError("Zcol", f"{params.Zcol!r} m/s²/rad needs more thrust sensitivity than"
                                     " this rotor (radius, speed, density) can give")
    sigma_a = slope / denom
    theta_h = 6.0 * ct_h / sigma_a + 1.5 * lam_h
    sigma = sigma_a / params.lift_slope
    chord = sigma * math.pi * params.rotor_radius / 2.0
    ki = params.induced_power_factor / math.sqrt(2.0 * params.air_density * area)
    p0 = params.air_density * area * tip ** 3 * sigma * params.blade_drag_coeff / 8.0
    power = ki * (m * g) ** 1.5 + p0
    tail_slope = params.Nped * params.Izz / params.tail_rotor_arm
    tail_thrust = power / params.rotor_speed / params.tail_rotor_arm
    return RotorDerived(
        thrust_slope=slope, solidity=sigma, chord=chord, hover_inflow=lam_h,
        hover_collective=theta_h, zero_thrust_collective=theta_h - m * g / slope,
        induced_power_coeff=ki, profile_power=p0, hover_power=power,
        tail_thrust_slope=tail_slope, hover_tail_thrust=tail_thrust,
        hover_tail_pitch=params.tail_zero_thrust_pitch + tail_thrust / tail_slope,
    )


# Packed vector: every HelicopterParams field in declaration order, then the
# derived rotor constants the derivative needs.
_FIELD_NAMES = tuple(f.name for f in dataclasses.fields(HelicopterParams))
_DERIVED_NAMES = ("thrust_slope", "zero_thrust_collective", "induced_power_coeff",
                  "profile_power", "tail_thrust_slope")
PACKED_NAMES = _FIELD_NAMES + _DERIVED_NAMES
N_PACKED = len(PACKED_NAMES)


def pack(params: HelicopterParams) -> np.ndarray:
    """Validate ``params`` and return the float64 vector read by the derivative.

    Raises
    ------
    SimConfigError
        naming the first invalid field.
    """
    if not isinstance(params, HelicopterParams):
        raise SimConfigError("params", f"expected HelicopterParams, got {type(params).__name__}")
    d = derived(params)
    values = [float(getattr(params, n)) for n in _FIELD_NAMES]
    values += [float(getattr(d, n)) for n in _DERIVED_NAMES]
    return np.array(values, dtype=np.float64)


def collective_pitch(params: HelicopterParams, stick: float) -> float:
    """Main-rotor blade pitch (rad) at collective servo position ``stick`` (−1…1)."""
    s = min(1.0, max(-1.0, float(stick)))
    mid = 0.5 * (params.collective_max + params.collective_min)
    half = 0.5 * (params.collective_max - params.collective_min)
    return mid + half * s


def tail_pitch(params: HelicopterParams, stick: float) -> float:
    """Tail-rotor blade pitch (rad) at pedal servo position ``stick``, gyro aside."""
    return params.tail_pitch_max * min(1.0, max(-1.0, float(stick)))


def _index(name: str) -> int:
    return PACKED_NAMES.index(name)


# Indices into the packed vector (compile-time constants for the derivative).
I_MASS, I_IXX, I_IYY, I_IZZ, I_IXZ = (_index(n) for n in ("mass", "Ixx", "Iyy", "Izz", "Ixz"))
I_XU, I_YV, I_MU, I_LV, I_LU, I_MV = (_index(n) for n in ("Xu", "Yv", "Mu", "Lv", "Lu", "Mv"))
I_LBS, I_MAS, I_LAS, I_MBS = (_index(n) for n in ("Lbs", "Mas", "Las", "Mbs"))
I_TAU, I_ABS, I_BAS = (_index(n) for n in ("tau", "Abs", "Bas"))
I_ALON, I_BLAT, I_ALAT, I_BLON = (_index(n) for n in ("Alon", "Blat", "Alat", "Blon"))
I_ZW, I_ZCOL, I_ZR, I_NV, I_NR, I_NPED = (_index(n) for n in ("Zw", "Zcol", "Zr", "Nv", "Nr", "Nped"))
I_YAW_GYRO, I_GYRO_RATE, I_GYRO_FB, I_GYRO_WASHOUT = (
    _index(n) for n in ("yaw_gyro", "gyro_rate_gain", "gyro_feedback_gain", "gyro_washout"))
I_SERVO_WN, I_SERVO_ZETA = _index("servo_wn"), _index("servo_zeta")
I_COL_MIN, I_COL_MAX, I_TAIL_MAX, I_TAIL_ZERO = (
    _index(n) for n in ("collective_min", "collective_max", "tail_pitch_max", "tail_zero_thrust_pitch"))
I_TAIL_ARM, I_TAIL_HEIGHT = _index("tail_rotor_arm"), _index("tail_rotor_height")
I_ROTOR_SPEED, I_RHO = _index("rotor_speed"), _index("air_density")
I_AREA_X, I_AREA_Y, I_AREA_Z = (_index(n) for n in ("fuselage_area_x", "fuselage_area_y", "fuselage_area_z"))
I_GEAR_X, I_GEAR_Y, I_GEAR_Z = (_index(n) for n in ("gear_x", "gear_y", "gear_z"))
I_GROUND_K, I_GROUND_C, I_GROUND_MU, I_FRICTION_C = (
    _index(n) for n in ("ground_stiffness", "ground_damping", "ground_friction", "friction_damping"))
I_THRUST_SLOPE, I_THETA0, I_INDUCED, I_PROFILE, I_TAIL_SLOPE = (_index(n) for n in _DERIVED_NAMES)
