"""Tuned mass damper against REFERENCES.md §5 (✓ vectors)."""
from __future__ import annotations

import math

import pytest

from modaltool.capture import Channel
from modaltool.design import design_tmd
from modaltool.design.tmd import peak_amplification, tmd_tuning
from modaltool.errors import InputError
from modaltool.modal import ModalModel, Mode

S4 = dict(rel=5e-4)


def test_den_hartog():
    d = design_tmd(frequency_hz=8, damping_ratio=0.01, modal_mass_kg=100, mass_kg=2)
    h = d.den_hartog
    assert h.frequency_hz == pytest.approx(7.843, **S4)
    assert h.stiffness_n_per_m == pytest.approx(4857, **S4)
    assert h.damping_ratio == pytest.approx(0.08575, **S4)
    assert h.damping_n_s_per_m == pytest.approx(16.90, **S4)
    # the textbook form referenced to the primary gives the same c
    assert h.damping_ratio_primary == pytest.approx(math.sqrt(3 * 0.02 / (8 * 1.02 ** 3)), rel=1e-12)


def test_damped_primary_optimum():
    d = design_tmd(frequency_hz=8, damping_ratio=0.01, modal_mass_kg=100, mass_kg=2)
    assert d.method == "damped"
    assert d.absorber.frequency_hz == pytest.approx(7.827, **S4)
    assert d.absorber.damping_ratio == pytest.approx(0.08741, **S4)
    assert d.peak_after == pytest.approx(8.569, **S4)
    assert d.peak_before == pytest.approx(50.00, **S4)
    assert d.effective_damping_ratio == pytest.approx(1 / (2 * 8.569), **S4)
    assert d.stroke_m_per_n > 0
    # it beats every closed form on the damped primary
    for m in ("den-hartog", "hinf", "h2", "sadek"):
        assert design_tmd(frequency_hz=8, damping_ratio=0.01, modal_mass_kg=100, mass_kg=2,
                          method=m).peak_after >= d.peak_after - 1e-9


def test_exact_hinf():
    f, z = tmd_tuning(0.02, 0.0, "hinf")
    assert f == pytest.approx(0.9804, **S4)
    assert z == pytest.approx(0.08583, **S4)
    assert peak_amplification(0.02, f, z, 0.0)[0] == pytest.approx(10.05, **S4)
    # numerical optimum with an undamped primary reproduces the exact H∞
    fn, zn = tmd_tuning(0.02, 0.0, "damped")
    assert fn == pytest.approx(f, rel=1e-5) and zn == pytest.approx(z, rel=1e-3)


def test_h2_and_sadek_closed_forms():
    mu = 0.05
    f, z = tmd_tuning(mu, 0.0, "h2")
    assert f == pytest.approx(math.sqrt(1 + mu / 2) / (1 + mu))
    assert z == pytest.approx(math.sqrt(mu * (1 + 3 * mu / 4) / (4 * (1 + mu) * (1 + mu / 2))))
    f, z = tmd_tuning(mu, 0.02, "sadek")
    assert f == pytest.approx((1 - 0.02 * math.sqrt(mu / (1 + mu))) / (1 + mu))
    assert z == pytest.approx(0.02 / (1 + mu) + math.sqrt(mu / (1 + mu)))


def _model(mass):
    out = (Channel.from_name("tcp:+X", "acceleration"),)
    return ModalModel([Mode(8.0, 0.01, modal_mass_kg=mass)], out, (Channel("", "tcp", "+X", "force"),))


def test_from_model_and_mass_ratio():
    a = design_tmd(_model(100.0), mass_ratio=0.02)
    assert a.absorber.mass_kg == pytest.approx(2.0)
    assert a.absorber.frequency_hz == pytest.approx(7.827, **S4)
    assert a.to_dict()["den_hartog"]["stiffness_n_per_m"] == pytest.approx(4857, **S4)
    assert set(a.to_dict()["absorber"]) >= {"mass_kg", "frequency_hz", "stiffness_n_per_m",
                                             "damping_n_s_per_m", "damping_ratio"}


def test_errors():
    with pytest.raises(InputError, match="no modal mass.*--modal-mass"):
        design_tmd(_model(None), mass_kg=2)
    assert design_tmd(_model(None), mass_kg=2, modal_mass_kg=100).mass_ratio == pytest.approx(0.02)
    with pytest.raises(InputError, match="exactly one"):
        design_tmd(_model(100.0))
    with pytest.raises(InputError, match="exactly one"):
        design_tmd(_model(100.0), mass_kg=2, mass_ratio=0.02)
    with pytest.raises(InputError, match="method"):
        design_tmd(_model(100.0), mass_kg=2, method="magic")
    with pytest.raises(InputError, match="absorber mass"):
        design_tmd(_model(100.0), mass_kg=-2)
