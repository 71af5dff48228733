"""ARX / OE / BJ on data from known systems; cross-check with SIPPY."""

import numpy as np
import pytest
import scipy.signal

from gcs.ident.errors import NoExcitationError, RecordTooShortError
from gcs.ident.polynomial import arx, bj, fit_percent, oe, reflect_stable, select_order, theil_u

pytestmark = pytest.mark.timeout(120)

B, C, D, F = [0.5, 0.3], [1.0, 0.5], [1.0, -0.8], [1.0, -1.2, 0.5]


def _bj_data(n=8000, seed=0, sigma=0.1):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    e = sigma * rng.standard_normal(n)
    y = scipy.signal.lfilter([0.0] + B, F, u) + scipy.signal.lfilter(C, D, e)
    return u, y


def _poly_errors(b, c, d, f):
    """Relative error of each polynomial's free coefficients."""
    pairs = ((b, B), (c[1:], C[1:]), (d[1:], D[1:]), (f[1:], F[1:]))
    return [float(np.linalg.norm(np.asarray(x) - np.asarray(t)) / np.linalg.norm(t)) for x, t in pairs]


def _sippy_polys(m):
    num = np.array(m.NUMERATOR[0][0], float)
    den = np.trim_zeros(np.array(m.DENOMINATOR[0][0], float), "b")
    nk = int(np.argmax(np.abs(num) > 0))
    b = np.trim_zeros(num[nk:], "b")
    return b, np.array(m.NUMERATOR_H[0][0], float), np.array(m.DENOMINATOR_H[0][0], float), den


def test_bj_recovers_polynomials_and_beats_sippy():
    sippy = pytest.importorskip("sippy_unipi")
    u, y = _bj_data()
    ours = bj(u, y, 2, 1, 1, 2, 1)
    err_ours = _poly_errors(ours.b, ours.c, ours.d, ours.f)
    assert max(err_ours) < 0.05, err_ours
    ref = sippy.system_identification(y.copy(), u.copy(), "BJ", BJ_orders=[2, 1, 1, 2, 1])
    err_sippy = _poly_errors(*_sippy_polys(ref))
    print(f"BJ polynomial errors ours {np.round(err_ours, 4)} sippy {np.round(err_sippy, 4)}")
    assert max(err_ours) <= max(err_sippy)


def test_oe_and_arx_on_known_systems():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(5000)
    y0 = scipy.signal.lfilter([0.0] + B, F, u)
    m = oe(u, y0 + 0.1 * rng.standard_normal(u.size), 2, 2, 1)
    assert np.allclose(m.b, B, rtol=0.03) and np.allclose(m.f, F, atol=0.02)
    ya = scipy.signal.lfilter([0.0] + B, F, u) + scipy.signal.lfilter([1.0], F, 0.05 * rng.standard_normal(u.size))
    a = arx(u, ya, 2, 2, 1)
    assert np.allclose(a.f, F, atol=0.02) and np.allclose(a.b, B, atol=0.02)


def test_validation_figures_and_order_selection():
    u, y = _bj_data(6000, seed=3)
    sel = select_order(u[:4000], y[:4000], u[4000:], y[4000:], kind="oe", nb=(1, 2), nf=(1, 2), nk=(1,))
    assert sel.orders[0] == 2 and sel.orders[3] == 2
    y_hat = sel.best.simulate(u[4000:])
    y_true = scipy.signal.lfilter([0.0] + B, F, u)[4000:]
    assert fit_percent(y_true, y_hat) > 95
    assert theil_u(y_true, y_hat) < 0.05
    assert theil_u(y, y) == 0.0 and fit_percent(y, y) == 100.0


def test_reflection_keeps_polynomials_stable():
    p = reflect_stable([1.0, -2.5, 1.0])  # roots 2 and 0.5
    assert np.all(np.abs(np.roots(p)) < 1)


def test_bad_data_is_diagnosed():
    with pytest.raises(NoExcitationError):
        bj(np.zeros(500), np.random.default_rng(0).standard_normal(500), 2, 1, 1, 2, 1)
    with pytest.raises(RecordTooShortError):
        bj(np.arange(10.0), np.arange(10.0), 2, 1, 1, 2, 1)


def test_model_converts_to_control():
    u, y = _bj_data(3000)
    g = bj(u, y, 2, 1, 1, 2, 1, dt=0.01).to_control()
    assert g.dt == 0.01
    assert np.all(np.abs(g.poles()) < 1)
