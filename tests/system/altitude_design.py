"""The plane's altitude-loop design chain, shared by the tune-upload and closed-loop tests.

In-process :class:`~autopilot.runner.Runner` in lockstep (the same airframe, flight
code and parameters the ``autopilot`` process runs):

1. :func:`sweep`: fly GUIDED straight and level, commit a proportional identification
   controller into the ``SSC_*`` slot through the parameter store (the path a
   PARAM_SET takes), then run the SystemID chirp on axis 23 (the altitude-loop input)
   and record the loop input, the pitch demand and the height — identification in
   closed loop with a stabilising gain, as the seed paper does;
2. :func:`identify` (``gcs.verify.design``): the pitch-demand → height frequency
   response by the indirect method (H_r→h / H_r→θ, unbiased by the feedback), a
   transfer-function fit (gcs.ident, CIFER cost) with a slow pole at −ε standing for the
   integrator (H∞ synthesis needs no pole on the imaginary axis), and a multiplicative
   uncertainty weight bounding the fit error inside the band and a 0.1 s lag beyond;
3. :func:`synthesise` (``gcs.verify.design``): Franchek weights, H∞ (mixsyn) for γ, then
   the mixed H2/H∞ LMI design with a pole region, reduction, the verification gate and
   Tustin at 100 Hz;
4. :func:`staircase`: the same seed flown on a staircase of GUIDED altitude targets
   with TECS or with a committed controller; errors against the shaped reference
   both loops track (:class:`~autopilot.flight.control.statespace.HeightReference`)
   and against the raw staircase.
"""

from __future__ import annotations

import numpy as np

# identify, synthesise and the design record are product code (gcs.verify.design); this
# module keeps the in-process emulator flights (sweep, staircase) the system tests fly
from gcs.verify.design import (BAND, DESIGN, DT, EPS, K_ID, Design, controller_file,  # noqa: F401
                               identification_params, identify, synthesise)

__all__ = ["DESIGN", "Design", "commit_params", "sweep", "identify", "synthesise", "staircase",
           "controller_file", "identification_params"]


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
