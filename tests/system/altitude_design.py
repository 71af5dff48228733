"""The plane's altitude-loop design chain, shared by the tune-upload and closed-loop tests.

In-process :class:`~autopilot.runner.Runner` in lockstep (the same airframe, flight
code and parameters the ``autopilot`` process runs):

1. :func:`sweep`: fly GUIDED straight and level, commit a proportional identification
   controller into the ``SSC_*`` slot through the parameter store (the path a
   PARAM_SET takes), then run the SystemID chirp on axis 23 (the altitude-loop input)
   and record the loop input, the pitch demand and the height — identification in
   closed loop with a stabilising gain, as the seed paper does;
2. :func:`identify`: the pitch-demand → height frequency response by the indirect
   method (H_r→h / H_r→θ, unbiased by the feedback), a transfer-function fit
   (gcs.ident, CIFER cost) with a slow pole at −ε standing for the integrator
   (H∞ synthesis needs no pole on the imaginary axis), and a multiplicative
   uncertainty weight bounding the fit error inside the band and a 0.1 s lag beyond;
3. :func:`synthesise`: Franchek weights, H∞ (mixsyn) for γ, then the mixed H2/H∞ LMI
   design with a pole region, reduction, the verification gate and Tustin at 100 Hz;
4. :func:`staircase`: the same seed flown on a staircase of GUIDED altitude targets
   with TECS or with a committed controller; errors against the shaped reference
   both loops track (:class:`~autopilot.flight.control.statespace.HeightReference`)
   and against the raw staircase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DESIGN", "Design", "commit_params", "sweep", "identify", "synthesise", "staircase",
           "controller_file", "identification_params"]

DT = 0.01
K_ID = 0.02          # rad of pitch demand per m of height error: the identification loop
BAND = (0.2, 4.5)    # rad/s: what a 150 s chirp of 0.02-1 Hz supports
EPS = 0.05           # rad/s: the integrator's stand-in pole


@dataclass(frozen=True)
class Design:
    """Specifications and design choices of the altitude controller.

    kappa : pitch-demand limit (rad) = TECS_PITCH_MAX; delta, hbar : error limit and
    step (m) of the step-through-G_R specification; G_R a 3 s first-order approach with
    a 0.5 s lag (the TECS reference shaping); boost/corner : W1 low-frequency boost;
    scale : design output unit (1/scale m) which sets the weight of the control-effort
    (w3) and input-disturbance (rho) channels against the plant; region : closed-loop
    pole region; gamma_factor : γ over the H∞ optimum for the mixed design.
    """

    kappa: float = 0.26
    delta: float = 10.0
    hbar: float = 20.0
    boost: float = 10.0
    corner: float = 0.3
    scale: float = 0.03
    w3: float = 0.01
    rho: float = 1.0
    region: str = "halfplane:0.002,disc:50"
    gamma_factor: float = 2.0


DESIGN = Design()


def identification_params(gain=K_ID, umax=0.26):
    """A static-gain SSC set (order 0, D = gain), as ``gcs.synth.export`` writes it."""
    import control as ct

    from gcs.synth.export import controller_params

    return controller_params(ct.ss([], [], [], [[gain]], DT), -umax, umax)


def commit_params(runner, params):
    """Stage ``params`` (one PARAM_SET each, through the store) and commit their CRC."""
    prefix = next(n[:-3] for n in params if n.endswith("_CRC"))
    staged = {n: 0.0 for n in _matrix_names(prefix)}
    staged.update(params)
    for name, value in staged.items():
        runner.params.set(name, value, persist=False)
    runner.params.set(prefix + "COMMIT", 0, persist=False)
    runner.params.set(prefix + "COMMIT", params[prefix + "CRC"], persist=False)


def _matrix_names(prefix):
    return ([f"{prefix}A{i}{j}" for i in range(9) for j in range(9)]
            + [f"{prefix}B{i}" for i in range(9)] + [f"{prefix}C{i}" for i in range(9)])


def _airborne(seed):
    from autopilot.runner import Runner, RunnerConfig

    runner = Runner(RunnerConfig(frame="plane", links=(), lockstep=True, airborne=True, seed=seed))
    fc = runner.flight
    assert fc.arm(force=True).ok
    assert runner.run_until(lambda r: r.flight.set_mode(15).ok, 20.0), "GUIDED refused"
    return runner


def _target(runner, height):
    # 20 km north: straight flight for the whole run, altitude the only change
    outcome = runner.flight.set_position_target(20000.0, 0.0, -height, None, None, None, None)
    assert outcome.ok, outcome


def sweep(seed=3, duration=150.0):
    """Closed-loop chirp on the altitude-loop input; returns (r, pitch demand, height) arrays."""
    runner = _airborne(seed)
    _target(runner, 100.0)
    runner.run_for(10.0)
    commit_params(runner, identification_params())
    runner.run_for(10.0)
    fc = runner.flight
    assert fc.pilot.ssc_flying
    for name, value in dict(SID_AXIS=23, SID_TYPE=0, SID_MAGNITUDE=4.0, SID_F_START_HZ=0.02,
                            SID_F_STOP_HZ=1.0, SID_T_FADE_IN=5.0, SID_T_REC=duration,
                            SID_T_FADE_OUT=2.0).items():
        runner.params.set(name, value, persist=False)
    assert fc.aux_function(184, 2).ok
    rows = []
    while fc.sysid.active:
        runner.step(1)
        rows.append((fc.pilot.height_offset, fc.pilot.nav_pitch, -fc.nav.position_ned[2]))
    assert any("SystemID Finished" in m[2] for m in runner.messages), runner.messages[-5:]
    return np.array(rows)


def identify(rows):
    """Nominal plant P0 (pitch demand rad → height m) and uncertainty weight W2hat."""
    import control as ct

    from gcs.ident.frequency import FrequencyResponse, SpectralOptions, frequency_responses
    from gcs.ident.tffit import fit_transfer_function
    from gcs.ident.uncertainty import fit_multiplicative_weight

    r, theta, h = rows.T
    frs = frequency_responses((r - r.mean())[:, None], np.column_stack([theta - theta.mean(),
                                                                        h - h.mean()]),
                              DT, input_names=["r"], output_names=["theta", "h"],
                              options=SpectralOptions(band=(BAND[0], 6.0)))
    frt, frh = frs[("r", "theta")], frs[("r", "h")]
    fr = FrequencyResponse(omega=frt.omega, response=frh.response / frt.response,
                           coherence=np.minimum(frt.coherence, frh.coherence),
                           random_error=np.maximum(frt.random_error, frh.random_error),
                           averages=frt.averages, input_name="pitch_demand", output_name="height",
                           input_unit="rad", output_unit="m", kind="composite")
    fit = fit_transfer_function(fr, 0, 1, band=BAND, n_points=30,
                                known_factor=lambda w: 1.0 / (1j * w + EPS))
    P0 = ct.tf(fit.num, np.polymul([1.0, EPS], fit.den))
    w = fr.omega
    ok = fr.good(0.6) & (w <= BAND[1])
    rel = np.abs(fr.response[ok] / np.array([complex(P0(1j * x)) for x in w[ok]]) - 1.0)
    above = np.geomspace(5.0, 100.0, 12)
    envelope = np.concatenate([np.maximum(rel, 0.1),
                               np.maximum(rel.max(), 1.5 * np.abs(np.exp(-1j * above * 0.1) - 1))])
    W2hat = fit_multiplicative_weight(np.concatenate([w[ok], above]), envelope, order=1)[0]
    return P0, W2hat, fr, fit


def synthesise(P0, W2hat, design=DESIGN):
    """Mixed H2/H∞ altitude controller; returns (discrete controller in m → rad, GateReport, info)."""
    import control as ct

    from gcs.synth import (GateSpec, discretize_controller, franchek_weights, hinf_mixsyn,
                           mixed_synthesis, parse_region, reduce_controller, verify_design)

    s = ct.tf("s")
    G_R = 1 / ((3 * s + 1) * (0.5 * s + 1))
    lam = design.scale
    Ps = P0 * lam
    hbar, delta = design.hbar * lam, design.delta * lam
    fw = franchek_weights(Ps, W2hat, G_R, design.kappa, delta, hbar,
                          low_frequency_boost=design.boost, boost_corner=design.corner)
    hres = hinf_mixsyn(Ps, fw.W1, fw.W2, design.w3, rho=design.rho, factor=design.gamma_factor)
    region = parse_region(design.region)
    mres = mixed_synthesis(Ps, hres.gamma, fw.W1, fw.W2, design.w3, design.rho, region, h2_noise=0.1)
    red = reduce_controller(mres.controller, None, max_pole=1.0 / DT)
    # Franchek's |W1 S| + |W2 T| < 1 is a sufficient condition for the step specs; the
    # gate checks those specs directly (peak_control, peak_error), so the weights are
    # not passed and the sum is reported in `info` instead
    spec = GateSpec(dt=DT, region=region, W2hat=W2hat, G_R=G_R, kappa=design.kappa, hbar=hbar,
                    delta=delta)
    report = verify_design(Ps, mres.controller, spec, reduced=red.controller)
    from gcs.synth.gate import loop_functions
    from gcs.synth._lti import freqresp_mag
    lf = loop_functions(ct.ss(Ps), red.controller)
    omega = np.geomspace(1e-3, 1e3, 4000)
    franchek = float(np.max(freqresp_mag(ct.series(lf["S"], ct.ss(fw.W1)), omega)
                            + freqresp_mag(ct.series(lf["T"], ct.ss(fw.W2)), omega)))
    K = red.controller * lam        # u = K e with e in metres
    _gm, _pm, _sm, _wg, wc, _ws = ct.stability_margins(ct.series(ct.ss(K), ct.ss(P0)))
    Kd = discretize_controller(K, DT, float(wc) if np.isfinite(wc) and 0 < wc < np.pi / DT else None)
    info = dict(gamma_opt=hres.gamma_opt, gamma=hres.gamma, hinf=mres.hinf_norm, h2=mres.h2_norm,
                order=red.order, crossover=float(wc), franchek_sum=franchek)
    return Kd, report, info


def controller_file(path, Kd, report, kappa=DESIGN.kappa):
    """Export through the gate (``gcs.synth.export.export_controller``); returns the dict."""
    from gcs.synth.export import export_controller

    return export_controller(path, Kd, report, -kappa, kappa)


def staircase(seed, params=None, steps=(120.0, 100.0, 80.0, 100.0, 120.0, 100.0), hold=30.0):
    """Fly GUIDED altitude steps every ``hold`` s; returns error figures (m).

    ``params``: a controller set to commit first (None: TECS flies). Errors: ``max``/``rms``
    against the shaped reference the flying loop tracks, ``raw_max``/``raw_rms`` against
    the staircase itself (the step itself dominates the maximum).
    """
    runner = _airborne(seed)
    _target(runner, 100.0)
    runner.run_for(20.0)
    if params is not None:
        commit_params(runner, params)
    runner.run_for(10.0)
    fc = runner.flight
    shaped, raw = [], []
    for height in steps:
        _target(runner, height)
        for _ in range(int(round(hold / DT))):
            runner.step(1)
            pilot = fc.pilot
            h = -fc.nav.position_ned[2]
            ref = pilot.height_ref.height if pilot.ssc_flying else pilot.last_tecs.height_demand
            shaped.append(ref - h)
            raw.append(height - fc.height_above_home())
    shaped, raw = np.array(shaped), np.array(raw)
    return dict(max=float(np.max(np.abs(shaped))), rms=float(np.sqrt(np.mean(shaped ** 2))),
                raw_max=float(np.max(np.abs(raw))), raw_rms=float(np.sqrt(np.mean(raw ** 2))),
                ssc_flying=fc.pilot.ssc_flying,
                messages=[m[2] for m in runner.messages if m[2].startswith("SSC")])
