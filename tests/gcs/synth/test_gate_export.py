import struct
import zlib

import numpy as np
import control as ct
import pytest

from gcs.files.param_file import read_param_file
from gcs.synth import (GateFailure, GateSpec, SynthesisError, controller_params,
                       discretize_controller, export_controller, param_crc, verify_design)
from gcs.synth.export import format_params

from .conftest import DT, reduced


def test_destabilising_controller_is_refused(paper, gate_spec, tmp_path):
    K = ct.ss(ct.tf([-5.0], [1.0]))      # positive feedback in the u = K e convention
    rep = verify_design(paper["P0"], K, gate_spec())
    assert not rep.passed
    names = {c.name for c in rep.failed}
    assert {"stable", "discrete_stable"} <= names
    out = tmp_path / "k.param"
    Kd = discretize_controller(ct.ss(ct.tf([1.0], [1.0, 1.0])), DT)
    with pytest.raises(GateFailure, match="stable"):
        export_controller(out, Kd, rep, -0.6, 0.6)
    assert not out.exists()


def test_cancelled_lightly_damped_poles_are_flagged(paper):
    # a notch on P0's ζ = 0.2 poles, the classical mixed-sensitivity pitfall
    K = ct.tf([1, 0.6, 2.25], [1, 3, 2.25]) * ct.tf([0.5], [1, 0])
    rep = verify_design(paper["P0"], K, GateSpec())
    assert not rep["no_cancellation"].passed


def test_export_roundtrip_and_crc(paper, hinf_design, gate_spec, tmp_path):
    Kr = reduced(hinf_design.controller)
    rep = verify_design(paper["P0"], hinf_design.controller, gate_spec(), reduced=Kr)
    assert rep.passed, rep.summary()
    Kd = discretize_controller(Kr, DT, 0.1)
    out = tmp_path / "ssc.param"
    params = export_controller(out, Kd, rep, -0.6, 0.6)
    back = read_param_file(out)
    assert list(back) == list(params) and all(len(n) <= 16 for n in back)
    n = back["SSC_ORDER"]
    assert n == Kd.nstates and back["SSC_DT"] == pytest.approx(DT)
    A = np.array([[back[f"SSC_A{i}{j}"] for j in range(n)] for i in range(n)])
    B = np.array([back[f"SSC_B{i}"] for i in range(n)])
    C = np.array([back[f"SSC_C{i}"] for i in range(n)])
    # the autopilot's recomputation from the values it reads back
    vals = [n, back["SSC_DT"], *A.ravel(), *B, *C, back["SSC_D"], back["SSC_UMIN"], back["SSC_UMAX"]]
    crc = zlib.crc32(b"".join(struct.pack("<f", v) for v in vals))
    assert (crc - (1 << 32) if crc >= 1 << 31 else crc) == back["SSC_CRC"]
    np.testing.assert_allclose(A, Kd.A, rtol=1e-6, atol=1e-7)


def test_export_refuses_bad_controllers():
    with pytest.raises(SynthesisError, match="discrete"):
        controller_params(ct.ss(ct.tf([1], [1, 1])), -1, 1)
    with pytest.raises(SynthesisError, match="reduce"):
        controller_params(ct.c2d(ct.rss(10, 1, 1, strictly_proper=True), 0.01), -1, 1)
    with pytest.raises(SynthesisError, match="UMIN"):
        controller_params(ct.c2d(ct.ss(ct.tf([1], [1, 1])), 0.01), 1, -1)
    with pytest.raises(SynthesisError, match="name"):
        format_params({"THIS_NAME_IS_TOO_LONG": 1.0})
    assert isinstance(param_crc(1, 0.01, [[0.5]], [1], [1], [0], -1, 1), int)


def test_paper_eq20_controller_sign_and_crossover(paper):
    # documented check, not a design: eq. 20 with P0 crosses over near 1.7e-7 rad/s
    K = ct.tf([-1.618e-4, -3.583e-4, -3.951e-3, -2.789e-4, -9.8e-6],
              [1, 3.493, 28.07, 32.59, 11.65, 0])
    L = K * paper["P0"]
    wc = ct.stability_margins(L)[4]
    assert wc == pytest.approx(1.657e-7, rel=1e-2)
    # its gains are all negative: in our u = K e convention the loop is unstable (slow
    # pole at +1.66e-7); it is stable only as u = −K e, i.e. the paper uses the other sign
    assert ct.poles(ct.feedback(L, 1)).real.max() > 0
    assert ct.poles(ct.feedback(-L, 1)).real.max() < 0
    rep = verify_design(paper["P0"], K, GateSpec())
    assert not rep["stable"].passed


def test_export_with_the_feed_forward_and_its_checksum(tmp_path):
    Kd = discretize_controller(ct.ss(ct.tf([0.05, 0.01], [1.0, 0.002])), DT)
    plain = controller_params(Kd, -0.26, 0.26)
    two = controller_params(Kd, -0.26, 0.26, ff=0.0182)
    assert "SSC_FF" not in plain and two["SSC_FF"] == pytest.approx(0.0182, rel=1e-7)
    assert list(two)[-2:] == ["SSC_FF", "SSC_CRC"]
    # FF = 0 written explicitly keeps the 1-DOF checksum; a non-zero FF is appended to the bytes
    assert controller_params(Kd, -0.26, 0.26, ff=0.0)["SSC_CRC"] == plain["SSC_CRC"]
    vals = [two[k] for k in ("SSC_ORDER", "SSC_DT", "SSC_A00", "SSC_B0", "SSC_C0", "SSC_D", "SSC_UMIN",
                             "SSC_UMAX", "SSC_FF")]
    crc = zlib.crc32(b"".join(struct.pack("<f", v) for v in vals))
    assert (crc - (1 << 32) if crc >= 1 << 31 else crc) == two["SSC_CRC"] != plain["SSC_CRC"]
    with pytest.raises(SynthesisError, match="feed-forward gain nan is not finite"):
        controller_params(Kd, -0.26, 0.26, ff=float("nan"))
    # a refused report writes nothing, feed-forward or not
    rep = verify_design(ct.tf([1.0], [1.0, 1.0]), ct.ss(ct.tf([-5.0], [1.0])), GateSpec())
    with pytest.raises(GateFailure):
        export_controller(tmp_path / "k.param", Kd, rep, -0.26, 0.26, ff=0.0182)
    assert not (tmp_path / "k.param").exists()
