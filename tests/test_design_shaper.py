"""Input shapers against docs/references.md §4 (✓ vectors) and their invariants."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modaltool.model.capture import Channel
from modaltool.design import (DesignWarning, apply_shaper, convolve, design_shaper, insensitivity,
                              residual_vibration, shaper_impulses, si_shaper)
from modaltool.design.ei import EI_MAX_DAMPING
from modaltool.design.shaper import design_shapers, insensitivity_band, quantize
from modaltool.cli.text import shaper_ranking_table, shaper_table
from modaltool.errors import InputError
from modaltool.model.modal import ModalModel, Mode

S4 = dict(rtol=5e-4, atol=0)  # 4 significant figures


class TestClosedForms:
    def test_zv(self):
        A, t = shaper_impulses("zv", 15, 0.05)
        K = np.exp(-0.05 * np.pi / np.sqrt(1 - 0.05 ** 2))
        assert K == pytest.approx(0.8545, rel=5e-4)
        np.testing.assert_allclose(A, [0.5392, 0.4608], **S4)
        np.testing.assert_allclose(t * 1e3, [0, 33.38], rtol=5e-4, atol=1e-9)

    def test_zvd(self):
        A, t = shaper_impulses("zvd", 15, 0.05)
        np.testing.assert_allclose(A, [0.2908, 0.4969, 0.2123], **S4)
        np.testing.assert_allclose(t * 1e3, [0, 33.38, 66.75], rtol=5e-4, atol=1e-9)

    def test_zvdd(self):
        A, t = shaper_impulses("zvdd", 15, 0.05)
        np.testing.assert_allclose(A, [0.1568, 0.4019, 0.3434, 0.09782], **S4)
        np.testing.assert_allclose(np.diff(t) * 1e3, 33.38, **S4)

    def test_mzv(self):
        A, t = shaper_impulses("mzv", 15, 0.05)
        np.testing.assert_allclose(A, [0.3282, 0.4125, 0.2592], **S4)
        np.testing.assert_allclose(t * 1e3, [0, 25.03, 50.06], rtol=5e-4, atol=1e-9)

    def test_si_15_percent(self):
        A, t = si_shaper((0.85, 1.15), 0.0, 0.05)
        np.testing.assert_allclose(A, [0.2625, 0.4750, 0.2625], **S4)
        np.testing.assert_allclose(t, [0, 0.4707, 0.9415], rtol=5e-4, atol=1e-9)

    def test_convolved_two_mode(self):
        A, t = convolve(shaper_impulses("zv", 15, 0.05), shaper_impulses("zv", 40, 0.02))
        np.testing.assert_allclose(A, [0.2781, 0.2611, 0.2376, 0.2231], **S4)
        np.testing.assert_allclose(t * 1e3, [0, 12.50, 33.38, 45.88], rtol=5e-4, atol=1e-9)
        assert residual_vibration(A, t, 15, 0.05) < 1e-12
        assert residual_vibration(A, t, 40, 0.02) < 1e-12

    # The ✓ table is grid-computed (each value ≈ +5e-5 above the exact band width), so compare
    # to ±1 in the 4th decimal.
    @pytest.mark.parametrize("typ, expected", [("zv", 0.0637), ("zvd", 0.2872),
                                               ("2hei", 0.7246), ("3hei", 0.9639)])
    def test_insensitivity_table(self, typ, expected):
        A, t = shaper_impulses(typ, 1.0, 0.0, 0.05)
        assert insensitivity(A, t, 1.0, 0.0, 0.05) == pytest.approx(expected, abs=1.1e-4)

    @pytest.mark.parametrize("typ, z", [("zv", 0.0), ("zvd", 0.0), ("zvdd", 0.05), ("mzv", 0.0),
                                        ("mzv", 0.1), ("ei", 0.0), ("ei", 0.2), ("2hei", 0.1),
                                        ("3hei", 0.05)])
    def test_insensitivity_same_rule_for_every_shaper(self, typ, z):
        # independent: the contiguous run of a fine grid with V ≤ 5 % (touching counts) around
        # f; MZV was 3.2 % too wide at ζ 0 under the EI hump rule
        A, t = shaper_impulses(typ, 1.0, z, 0.05)
        r = np.linspace(0.2, 2.0, 180_001)
        ok = residual_vibration(A, t, r, z) <= 0.05 * (1 + 1e-8)
        i = int(np.argmin(np.abs(r - 1.0)))
        lo = hi = i
        while ok[lo - 1]:
            lo -= 1
        while ok[hi + 1]:
            hi += 1
        assert insensitivity(A, t, 1.0, z, 0.05) == pytest.approx(r[hi] - r[lo], abs=2.1e-5)

    def test_insensitivity_capped_is_flagged(self):
        # at ζ 0.6 ZVD keeps V below 5 % up to the search limit: a lower bound, said so
        d = design_shaper(10.0, "zvd", damping_ratio=0.6)
        assert d.insensitivity_capped == (True,)
        assert d.insensitivity[0] == pytest.approx(20 - insensitivity_band(
            d.shaper.amplitudes, d.shaper.times_s, 10.0, 0.6)[0])
        assert d.to_dict()["insensitivity_capped"] == [True]
        assert "more than" in shaper_table(d)
        assert design_shaper(10.0, "zvd", damping_ratio=0.05).insensitivity_capped == (False,)

    def test_zv_insensitivity_closed_form(self):
        A, t = shaper_impulses("zv", 1.0, 0.0)
        # the band counts V ≤ vtol·(1 + 1e-8) (so a hump solved to vtol is inside): edges move ~1e-9
        assert insensitivity(A, t, 1.0) == pytest.approx(4 / np.pi * np.arcsin(0.05), rel=1e-7)


class TestInvariants:
    @settings(max_examples=40, deadline=None)
    @given(f=st.floats(0.5, 500), zr=st.floats(0.0, 1.0),
           typ=st.sampled_from(["zv", "zvd", "zvdd", "mzv", "2hei", "3hei"]))
    def test_zero_at_design_mode_and_unit_sum(self, f, zr, typ):
        z = zr * EI_MAX_DAMPING.get(typ, 0.5)
        A, t = shaper_impulses(typ, f, z)
        assert A.sum() == pytest.approx(1.0, abs=1e-14)
        assert np.all(A > 0) and t[0] == 0 and np.all(np.diff(t) > 0)
        if typ in ("zv", "zvd", "zvdd", "mzv"):
            assert residual_vibration(A, t, f, z) < 1e-12

    @settings(max_examples=15, deadline=None)
    @given(f=st.floats(1, 100), z=st.floats(0.0, 0.5))
    def test_ei_at_vtol(self, f, z):
        A, t = shaper_impulses("ei", f, z, 0.05)
        assert A.sum() == pytest.approx(1.0)
        assert residual_vibration(A, t, f, z) == pytest.approx(0.05, rel=1e-8)

    @pytest.mark.parametrize("band, zeta, vtol", [((10, 20), (0.0, 0.05), 0.05),
                                                  ((40, 46), 0.02, 0.02), ((5, 6), 0.1, 0.05)])
    def test_si_meets_vtol_over_its_band(self, band, zeta, vtol):
        A, t = si_shaper(band, zeta, vtol)
        assert A.sum() == pytest.approx(1.0) and np.all(A >= 0)
        f = np.linspace(*band, 2001)
        for z in np.atleast_1d(zeta):
            assert residual_vibration(A, t, f, z).max() <= vtol * (1 + 1e-5)

    def test_umzv_zero_and_warning(self):
        with pytest.raises(InputError, match="negative impulses"):
            design_shaper(10.0, "um-zv", damping_ratio=0.05)
        with pytest.warns(DesignWarning, match="negative impulses"):
            d = design_shaper(10.0, "um-zv", damping_ratio=0.05, allow_negative=True)
        np.testing.assert_allclose(d.shaper.amplitudes, [1, -1, 1])
        assert d.residuals[0]["residual"] < 1e-9
        A, t = shaper_impulses("um-zv", 1.0, 0.0)
        np.testing.assert_allclose(t, [0, 1 / 6, 1 / 3], atol=1e-9)


def _model(f, z, m=10.0):
    out = (Channel.from_name("tcp:+X", "acceleration"),)
    return ModalModel([Mode(f, z, modal_mass_kg=m)], out, (Channel("", "tcp", "+X", "force"),))


class TestDesign:
    def test_dominant_mode_is_largest_peak(self):
        out = (Channel.from_name("tcp:+X", "acceleration"),)
        model = ModalModel([Mode(10, 0.05, modal_mass_kg=1.0), Mode(30, 0.01, modal_mass_kg=2.0)],
                           out, (Channel("", "tcp", "+X", "force"),))
        d = design_shaper(model, "zv")
        assert d.modes[0].frequency_hz == 30 and d.modes[0].number == 2
        no_mass = ModalModel([Mode(30, 0.01), Mode(10, 0.05)], out, (Channel("", "tcp", "+X", "force"),))
        assert design_shaper(no_mass, "zv").modes[0].frequency_hz == 10

    def test_modes_convolved(self, kr16_model):
        d = design_shaper(kr16_model, "zvd", modes=[1, 3])
        for r in d.residuals:
            assert r["residual"] < 1e-12
        with pytest.raises(InputError, match="mode 7 is not in the report"):
            design_shaper(kr16_model, "zvd", modes=[7])

    def test_several_reports_si_over_span(self):
        models = [_model(14.0, 0.04), _model(16.5, 0.06)]
        d = design_shaper(models, names=["a.yaml", "b.yaml"])
        # a 5 % margin beyond the reports' span: before, the band was exactly 14-16.5 Hz and
        # the extreme reports sat on its edges at V = 5.000 %
        assert d.type == "si" and d.bands_hz[0] == pytest.approx((14.0 * 0.95, 16.5 * 1.05))
        assert [r["report"] for r in d.residuals] == ["a.yaml", "b.yaml"]
        assert all(r["residual"] < 0.95 * 0.05 for r in d.residuals)
        dd = d.to_dict()
        assert set(["type", "modes", "impulses", "duration_s", "insensitivity",
                    "residual_vibration"]) <= set(dd)
        tight = design_shaper(models, spread=0.0, names=["a.yaml", "b.yaml"])
        assert tight.bands_hz[0] == pytest.approx((14.0, 16.5))

    def test_servo_period_longer_than_shaper_warns(self):
        with pytest.warns(DesignWarning) as rec:
            design_shaper(30.0, "zv", damping_ratio=0.05, servo_period_s=0.04)
        assert any("servo period 40 ms is not shorter than the shaper" in str(w.message)
                   for w in rec)

    def test_several_types_ranked(self):
        ds = design_shapers(15.0, ["ei", "zvd", "mzv", "zv"], damping_ratio=0.05)
        assert [d.type for d in ds] == ["zv", "mzv", "ei", "zvd"]
        durations = [d.duration_s for d in ds]
        assert durations == sorted(durations)
        for d in ds:  # each design is the one the single-type call gives
            np.testing.assert_array_equal(
                d.shaper.amplitudes, design_shaper(15.0, d.type, damping_ratio=0.05).shaper.amplitudes)
        text = shaper_ranking_table(ds)
        assert text.splitlines()[2].split()[:2] == ["1", "ZV"]
        with pytest.raises(InputError, match="repeated"):
            design_shapers(15.0, ["zv", "zv"])

    def test_servo_period(self):
        d = design_shaper(15.0, "zvd", damping_ratio=0.05, servo_period_s=0.001)
        t = d.shaper.times_s / 0.001
        np.testing.assert_allclose(t, np.round(t), atol=1e-9)
        assert d.shaper.amplitudes.sum() == pytest.approx(1.0, abs=1e-12)
        assert d.residuals[0]["residual"] < 1e-3
        A, tq = quantize(*shaper_impulses("zv", 15, 0.05), 0.004, [(15, 0.05)])
        assert residual_vibration(A, tq, 15, 0.05) < 1e-3

    def test_servo_period_without_the_residual_before_rounding(self):
        """A ShaperDesign made by hand with a servo period but no residual before rounding
        (the field may be None) writes its dict without that key; to_dict iterated None before
        (mypy found it)."""
        from dataclasses import replace

        d = design_shaper(15.0, "zvd", damping_ratio=0.05, servo_period_s=0.001)
        full = d.to_dict()
        assert full["servo_period_s"] == 0.001
        assert len(full["residual_before_rounding"]) == 1
        bare = replace(d, residual_before_rounding=None).to_dict()
        assert bare["servo_period_s"] == 0.001
        assert "residual_before_rounding" not in bare
        assert {k: v for k, v in full.items() if k != "residual_before_rounding"} == bare
        assert "ms servo grid; residual before rounding " in shaper_table(d)
        assert "ms servo grid\n" in shaper_table(replace(d, residual_before_rounding=None))

    def test_spread_and_band(self):
        d = design_shaper(15.0, "si", damping_ratio=0.05, spread=0.2)
        assert d.bands_hz[0] == pytest.approx((12.0, 18.0))
        with pytest.raises(InputError, match="spread"):
            design_shaper(15.0, "si", spread=1.5)
        with pytest.raises(InputError, match="shaper type"):
            design_shaper(15.0, "zz")
        with pytest.raises(InputError, match="vtol"):
            design_shaper(15.0, "ei", vtol=0)

    def test_bad_numbers(self):
        with pytest.raises(InputError, match="frequency_hz"):
            shaper_impulses("zv", -1, 0.1)
        with pytest.raises(InputError, match="damping_ratio"):
            shaper_impulses("zv", 1, 1.0)
        with pytest.raises(InputError, match="SI band"):
            si_shaper((5, 4))


class TestApply:
    def test_final_position_exact_and_vibration_cancelled(self):
        A, t = shaper_impulses("zv", 5.0, 0.0)
        time = np.arange(0, 1.0, 1e-3)
        x = np.column_stack([np.clip(time / 0.3, 0, 1) * 0.123456789, np.sin(time)])
        tout, y = apply_shaper(A, t, time, x)
        assert tout.size == time.size + int(np.ceil(t[-1] / 1e-3 - 1e-9))
        assert np.all(y[-1] == x[-1])
        one_t, one = apply_shaper(A, t, time, x[:, 0])
        assert one.ndim == 1 and one[-1] == x[-1, 0]

    def test_nonuniform_time_refused(self):
        with pytest.raises(InputError, match="uniform"):
            apply_shaper([1.0], [0.0], [0, 1, 3], [0, 1, 2])
