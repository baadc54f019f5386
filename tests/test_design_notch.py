"""Notch biquads against REFERENCES.md §6."""
from __future__ import annotations

import numpy as np
import pytest

from modaltool.design import DesignWarning, design_notch, notch_biquad
from modaltool.design.notch import notch_response
from modaltool.errors import InputError


def test_reference_coefficients():
    b, a = notch_biquad(35.59, 0.01, 0.1, 1000)
    np.testing.assert_allclose(b, [0.980475, -1.907893, 0.976136], atol=5e-7)
    np.testing.assert_allclose(a, [1, -1.907893, 0.956610], atol=5e-7)
    assert 20 * np.log10(abs(notch_response(b, a, 35.59, 1000))) == pytest.approx(-20.00, abs=1e-6)
    assert abs(notch_response(b, a, 1e-6, 1000)) == pytest.approx(1.0, abs=1e-9)


def test_design_depth_width_phase():
    d = design_notch(35.59, fs=1000, depth_db=20, crossover_hz=10)
    f = d.filters[0]
    assert f.zeta_pole == 0.1 and f.zeta_zero == pytest.approx(0.01)
    assert f.b == pytest.approx((0.980475, -1.907893, 0.976136), abs=5e-7)
    assert f.phase_deg_at_crossover < 0  # a notch lags below its frequency
    w = design_notch(35.59, fs=1000, depth_db=40, width_hz=5).filters[0]
    assert w.zeta_pole == pytest.approx(5 / (2 * 35.59)) and w.zeta_zero == pytest.approx(w.zeta_pole / 100)
    assert set(f.to_dict()) >= {"frequency_hz", "zeta_zero", "zeta_pole", "b", "a"}


def test_kr16_dominant_and_modes(kr16_model):
    d = design_notch(kr16_model, fs=1000, modes=[1, 2])
    assert [f.frequency_hz for f in d.filters] == [15.0, 23.5]


def test_warning_and_errors():
    with pytest.warns(DesignWarning, match="above 0.4 fs"):
        design_notch(450.0, fs=1000)
    with pytest.raises(InputError, match="Nyquist"):
        design_notch(500.0, fs=1000)
    with pytest.raises(InputError, match="fs"):
        design_notch(50.0, fs=0)
    with pytest.raises(InputError, match="depth_db"):
        design_notch(50.0, fs=1000, depth_db=-3)
