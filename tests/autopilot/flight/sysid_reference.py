"""Reference definitions of the excitation signals, written independently of the code under test.

``ardupilot_chirp`` is ArduPilot's ``Chirp::init`` + ``Chirp::update``
(libraries/AP_Math/chirp.cpp) ported line by line; the others restate the defining
formulas (the thesis's sweep u(t) = a·sin(π(f0 + f(t))·t), the doublet and the
3-2-1-1). Also: reading SIDS/SIDD segments back from a DataFlash log with DFReader.
"""

from __future__ import annotations

import math

from pymavlink import DFReader

__all__ = ["ardupilot_chirp", "thesis_sweep", "doublet", "multistep_3211", "reference",
           "sid_segments"]


def ardupilot_chirp(time, magnitude, record, f_start, f_stop, fade_in, fade_out, const_freq):
    """Chirp::update(time, magnitude) after Chirp::init(record, f_start, f_stop, fade_in,
    fade_out, const_freq); returns (output, waveform_freq_rads)."""
    wMin = 2 * math.pi * f_start
    wMax = 2 * math.pi * f_stop
    B = math.log(wMax / wMin)
    if time <= 0.0:
        window = 0.0
    elif time <= fade_in:
        window = 0.5 - 0.5 * math.cos(math.pi * time / fade_in)
    elif time <= record - fade_out:
        window = 1.0
    elif time <= record:
        window = 0.5 - 0.5 * math.cos(math.pi * (time - (record - fade_out)) / fade_out + math.pi)
    else:
        window = 0.0
    if time <= 0.0:
        freq = wMin
        output = 0.0
    elif time <= const_freq:
        freq = wMin
        output = window * magnitude * math.sin(wMin * time - wMin * const_freq)
    elif time <= record:
        if wMin == wMax:
            freq = wMin
            output = window * magnitude * math.sin(wMin * time)
        else:
            freq = wMin * math.exp(B * (time - const_freq) / (record - const_freq))
            output = window * magnitude * math.sin(
                (wMin * (record - const_freq) / B) * (math.exp(B * (time - const_freq) / (record - const_freq)) - 1))
    else:
        freq = wMax
        output = 0.0
    return output, freq


def _raised_cosine(t, record, fade_in, fade_out):
    if t <= 0.0 or t > record:
        return 0.0
    if t <= fade_in:
        return 0.5 * (1.0 - math.cos(math.pi * t / fade_in))
    if fade_out > 0.0 and t >= record - fade_out:
        return 0.5 * (1.0 - math.cos(math.pi * (record - t) / fade_out))
    return 1.0


def thesis_sweep(t, a, f0, f1, record, fade_in, fade_out):
    """u(t) = a·w(t)·sin(π(f0 + f(τ))·τ), τ = t − T_c, f(τ) = f0 + (f1 − f0)τ/(T_rec − T_c),
    after two cycles at f0 (T_c = 2/f0) ending at a zero crossing."""
    if t <= 0.0 or t > record:
        return 0.0
    tc = 2.0 / f0
    w = _raised_cosine(t, record, fade_in, fade_out)
    if t <= tc:
        return a * w * math.sin(2 * math.pi * f0 * (t - tc))
    tau = t - tc
    f = f0 + (f1 - f0) * tau / (record - tc)
    return a * w * math.sin(math.pi * (f0 + f) * tau)


def doublet(t, a, f0, lead):
    """+a on [lead, lead + Δt), −a on [lead + Δt, lead + 2Δt), Δt = 1/(2 f0)."""
    dt = 0.5 / f0
    if lead <= t < lead + dt:
        return a
    if lead + dt <= t < lead + 2 * dt:
        return -a
    return 0.0


def multistep_3211(t, a, f1, lead):
    """+a 3Δt, −a 2Δt, +a Δt, −a Δt from `lead`, Δt = 1/(2 f1)."""
    dt = 0.5 / f1
    edges = [lead, lead + 3 * dt, lead + 5 * dt, lead + 6 * dt, lead + 7 * dt]
    for sign, lo, hi in zip((1, -1, 1, -1), edges[:-1], edges[1:]):
        if lo <= t < hi:
            return sign * a
    return 0.0


def reference(kind, t, magnitude, f0, f1, record, fade_in, fade_out):
    """The defining formula of SID_TYPE `kind` at signal time `t`."""
    if kind == 0:
        return ardupilot_chirp(t, magnitude, record, f0, f1, fade_in, fade_out, 2.0 / f0)[0]
    if kind == 1:
        return thesis_sweep(t, magnitude, f0, f1, record, fade_in, fade_out)
    if kind == 2:
        return doublet(t, magnitude, f0, fade_in)
    return multistep_3211(t, magnitude, f1, fade_in)


def sid_segments(path):
    """[(SIDS message, [SIDD messages])] in log order, read with pymavlink's DFReader."""
    log = DFReader.DFReader_binary(str(path))
    segments = []
    while True:
        m = log.recv_match(type=["SIDS", "SIDD"])
        if m is None:
            break
        if m.get_type() == "SIDS":
            segments.append((m, []))
        elif segments:
            segments[-1][1].append(m)
    return segments
