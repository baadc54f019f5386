"""The quality model of a fitted mode (modaltool.fitting.quality): MPD, MCF, the coherence that
noise alone reaches, each pole's share in its own band, the verdict; doubtful poles listed as
candidates (report, table, JSON), never as modes; one peak, one pole (checks.merge_unresolved)."""
from __future__ import annotations

import cmath
import json
import math
import warnings

import numpy as np
import pytest
import yaml

from modaltool.errors import DataQualityWarning
from modaltool.fitting import fit_modes
from modaltool.fitting.checks import merge_unresolved, second_cmif_peak
from modaltool.fitting.quality import (coherence_noise_level, local_share, mcf, mode_quality,
                                       mpd, verdict)
from modaltool.fitting.lsfd import lsfd
from modaltool.fitting.select import noise_weights
from modaltool.model.capture import Channel
from modaltool.model.frfset import FRFSet
from modaltool.model.modal import ModalModel, Mode, mpc, pole_from, synthesize

OUTS = tuple(Channel.from_name(n, "acceleration") for n in ("tcp:+X", "tcp:+Y", "tcp:+Z"))
INS = (Channel("", "tcp", "+X", "force"),)


# ---------------------------------------------------------------------------------------------
# shape figures against closed forms

def test_mpd_of_a_circular_pair_is_45_degrees():
    assert mpd([1.0, 1j]) == pytest.approx(45.0, abs=1e-9)


def test_mpd_of_two_real_and_one_quadrature_component_is_30_degrees():
    # the best line is the real axis (S_xx = 2 > S_yy = 1); deviations 0, 0, 90°, equal weights
    assert mpd([1.0, 1.0, 1j]) == pytest.approx(30.0, abs=1e-9)


def test_mpd_of_a_pair_apart_by_alpha_is_half_alpha():
    # equal magnitudes: the best line bisects them, each deviates alpha / 2
    for alpha in (2.0, 20.0, 60.0):
        v = [1.0, cmath.exp(1j * math.radians(alpha))]
        assert mpd(v) == pytest.approx(alpha / 2, abs=1e-9)


def test_mpd_and_mcf_of_a_rotated_real_shape_are_zero():
    v = np.exp(0.7j) * np.array([1.0, -2.0, 0.5, 3.0])
    assert mpd(v) == pytest.approx(0.0, abs=1e-9)
    assert mcf(v) == pytest.approx(0.0, abs=1e-12)


def test_mcf_of_a_circular_shape_is_one_half_and_mpc_is_one_minus_two_mcf_squared():
    assert mcf([1.0, 1j]) == pytest.approx(0.5, abs=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(20):
        v = rng.standard_normal(5) + 1j * rng.standard_normal(5)
        assert mpc(v) == pytest.approx((1 - 2 * mcf(v)) ** 2, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# the coherence of noise

def test_coherence_noise_level_closed_form():
    # 1 - 0.01^(1/(n-1)): 8 averages -> 0.48205, 74 -> 1 - exp(ln 0.01 / 73) = 0.061136
    assert coherence_noise_level(8) == pytest.approx(1 - 0.01 ** (1 / 7), rel=1e-12)
    assert coherence_noise_level(8) == pytest.approx(0.482052, abs=1e-6)
    assert coherence_noise_level(74) == pytest.approx(0.061136, abs=1e-6)
    assert coherence_noise_level(1) is None
    assert coherence_noise_level(None) is None


def test_coherence_of_unrelated_noise_exceeds_the_level_one_time_in_a_hundred():
    """Monte Carlo: the ordinary coherence of two unrelated complex Gaussian spectra over n
    averages exceeds the 1 % level in about 1 % of 40 000 trials (binomial 3-sigma band)."""
    rng = np.random.default_rng(11)
    n, trials = 8, 40_000
    X = rng.standard_normal((trials, n)) + 1j * rng.standard_normal((trials, n))
    Y = rng.standard_normal((trials, n)) + 1j * rng.standard_normal((trials, n))
    coh = np.abs(np.sum(X * Y.conj(), 1)) ** 2 / (np.sum(np.abs(X) ** 2, 1)
                                                   * np.sum(np.abs(Y) ** 2, 1))
    frac = float(np.mean(coh > coherence_noise_level(n)))
    sigma = math.sqrt(0.01 * 0.99 / trials)
    assert abs(frac - 0.01) < 3 * sigma


# ---------------------------------------------------------------------------------------------
# the share of a pole in its own band

def _two_mode_set(noise=1e-3, seed=0):
    f = np.arange(1.0, 300.0, 0.25)
    truth = ModalModel([Mode(60.0, 0.01, shape=[0.3, 0.1, 0.05]),
                        Mode(140.0, 0.015, shape=[0.05, 0.28, 0.1])], OUTS, INS)
    H = synthesize(truth, f)
    rng = np.random.default_rng(seed)
    H = H + noise * np.abs(H).mean() * (rng.standard_normal(H.shape)
                                        + 1j * rng.standard_normal(H.shape))
    return f, H.reshape(3, -1)


def test_a_real_pole_is_needed_in_its_band_and_a_pole_in_an_empty_stretch_is_not():
    f, Y = _two_mode_set()
    lam = np.array([pole_from(60.0, 0.01), pole_from(140.0, 0.015), pole_from(230.0, 0.01)])
    wk = noise_weights(f, Y, lam, "accelerance")
    F_real, snr_real = local_share(f, Y, lam, "accelerance", wk, 0, lsfd(f, Y, lam, "accelerance").residues)
    F_fake, snr_fake = local_share(f, Y, lam, "accelerance", wk, 2, lsfd(f, Y, lam, "accelerance").residues)
    assert F_real > 1e4 and snr_real > 100
    assert F_fake < 25


def test_mode_quality_reports_every_figure_and_ratios_to_the_others():
    f, Y = _two_mode_set()
    lam = np.array([pole_from(60.0, 0.01), pole_from(140.0, 0.015)])
    from modaltool.fitting.lsfd import lsfd

    res = lsfd(f, Y, lam, "accelerance")
    C = np.full(Y.shape, 0.99)
    qs = mode_quality(f, Y, C, 5, lam, res.residues, "accelerance",
                      noise_weights(f, Y, lam, "accelerance"), damping=[0.01, 0.04],
                      masses=[10.0, 10.0])
    assert set(qs[0]) >= {"mpc", "mpd_deg", "mcf", "coherence", "coherence_noise", "local_f",
                          "local_snr", "damping_ratio_vs_others", "modal_mass_vs_others"}
    assert qs[0]["mpc"] == pytest.approx(1.0, abs=1e-3)
    assert qs[0]["coherence"] == pytest.approx(0.99)
    assert qs[0]["coherence_noise"] == pytest.approx(1 - 0.01 ** 0.25, abs=1e-4)
    assert qs[0]["damping_ratio_vs_others"] == pytest.approx(0.25)
    assert qs[1]["damping_ratio_vs_others"] == pytest.approx(4.0)
    assert verdict(qs[0], n_shape=3) == [] and verdict(qs[1], n_shape=3) == []


# ---------------------------------------------------------------------------------------------
# the rule

GOOD = {"mpc": 0.99, "mpd_deg": 2.0, "mcf": 0.002, "coherence": 0.95, "coherence_noise": 0.48,
        "n_averages": 8, "local_f": 1e4, "local_snr": 300.0, "damping_ratio_vs_others": 1.2,
        "modal_mass_vs_others": 0.8}


def test_verdict_of_a_good_mode_is_empty():
    assert verdict(GOOD, n_shape=3) == []


def test_coherence_no_better_than_noise_is_enough_to_doubt():
    why = verdict(dict(GOOD, coherence=0.3), n_shape=3)
    assert len(why) == 1 and "coherence 0.30" in why[0] and "8 averages" in why[0]


def test_a_pole_its_own_band_does_not_need_is_doubtful():
    assert "own band" in verdict(dict(GOOD, local_f=4.0), n_shape=3)[0]
    assert "noise levels" in verdict(dict(GOOD, local_snr=1.5), n_shape=3)[0]


def test_one_soft_sign_is_not_enough_two_are():
    assert verdict(dict(GOOD, mpc=0.3, mpd_deg=35.0), n_shape=3) == []
    assert verdict(dict(GOOD, damping_ratio_vs_others=50.0), n_shape=3) == []
    assert verdict(dict(GOOD, local_snr=4.0), n_shape=3) == []
    # heavier than 5x the others' and weak: the wheel's 112 Hz pole (ζ 8.1 %, 8.8x, 3.3 levels)
    why = verdict(dict(GOOD, damping_ratio_vs_others=8.8, local_snr=3.3), n_shape=3)
    assert len(why) == 2 and "damping 8.8" in why[0] and "weak" in why[1]
    # lighter: only under a twentieth counts
    assert verdict(dict(GOOD, damping_ratio_vs_others=0.1, local_snr=4.0), n_shape=3) == []
    why = verdict(dict(GOOD, mpc=0.3, mpd_deg=35.0, damping_ratio_vs_others=0.01), n_shape=3)
    assert len(why) == 2 and "complex shape" in why[0] and "damping" in why[1]
    # a shape of one component says nothing about its phase
    assert verdict(dict(GOOD, mpc=0.3, mpd_deg=35.0, modal_mass_vs_others=5e3), n_shape=1) == []


# ---------------------------------------------------------------------------------------------
# end to end: a pole at a near-noise coherence with 8 averages is a candidate, not a mode

def _spiky_set(n_averages=8, coherence_at_spike=0.3):
    """Three modes and a sharp spike at 300 Hz where the coherence is ``coherence_at_spike``
    (test_fit_noise_poles' set), measured over ``n_averages`` averages."""
    from dataclasses import replace

    from test_fit_noise_poles import _set_with_a_spike

    return replace(_set_with_a_spike(coherence_at_spike), n_averages=n_averages)


def _fit(frf, **opts):
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always", DataQualityWarning)
        model = fit_modes(frf, **opts)
    return model, [str(w.message) for w in got if issubclass(w.category, DataQualityWarning)]


def test_a_doubtful_pole_is_a_candidate_with_its_reasons_and_one_warning():
    model, said = _fit(_spiky_set())
    assert [round(m.frequency_hz) for m in model.modes] == [40, 95, 170]
    cands = model.meta["candidates"]
    assert [round(c["frequency_hz"]) for c in cands] == [300]
    assert any("coherence 0.30" in r for r in cands[0]["reasons"])
    assert cands[0]["quality"]["coherence_noise"] == pytest.approx(0.482, abs=1e-3)
    text = [s for s in said if "candidates, not modes" in s]
    assert len(text) == 1 and "300" in text[0]
    assert text[0] in model.meta["warnings"]
    for m in model.modes:  # every mode carries its figures
        assert m.extra["quality"]["local_f"] > 25 and m.extra["quality"]["coherence"] > 0.9


def test_the_same_pole_with_many_averages_is_a_mode():
    # with 74 averages noise alone stays under 0.061: a coherence of 0.3 is a measured relation
    model, _ = _fit(_spiky_set(n_averages=74))
    assert [round(m.frequency_hz) for m in model.modes] == [40, 95, 170, 300]
    assert "candidates" not in model.meta


def test_near_keeps_a_doubtful_pole_as_a_mode_and_says_why():
    model, said = _fit(_spiky_set(), near=[300.0])
    assert [round(m.frequency_hz) for m in model.modes] == [300]
    assert any("doubtful mode kept as asked" in s and "300" in s for s in said)


def test_candidates_go_to_the_report_table_json_and_record(tmp_path):
    from click.testing import CliRunner

    from modaltool.cli import main
    from modaltool.io import write_frf
    from modaltool.io.report import read_report

    src = tmp_path / "frf.h5"
    write_frf(_spiky_set(), src)
    out = tmp_path / "r.yaml"
    r = CliRunner().invoke(main, ["fit", str(src), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "candidates, not modes (1" in r.output and "300.0" in r.output
    doc = yaml.safe_load(out.read_text())
    assert [round(c["frequency_hz"]) for c in doc["candidates"]] == [300]
    assert len(doc["modes"]) == 3 and "quality" in doc["modes"][0]["extra"]
    back = read_report(out)
    assert back.meta["candidates"][0]["reasons"] == doc["candidates"][0]["reasons"]
    rj = CliRunner().invoke(main, ["fit", str(src), "--json"])
    js = json.loads(rj.stdout.strip().splitlines()[-1])
    assert [round(c["frequency_hz"]) for c in js["candidates"]] == [300]
    html = tmp_path / "rec.html"
    rr = CliRunner().invoke(main, ["record", str(out), "-o", str(html)])
    assert rr.exit_code == 0, rr.output
    assert "Candidates, not modes (1)" in html.read_text()


# ---------------------------------------------------------------------------------------------
# one peak, one pole

def test_two_poles_within_one_peak_with_one_shape_are_merged():
    # 0.2 % apart, ζ 0.43 % and 0.09 % (the real set's split): within half the wider
    # bandwidth (0.0086 f), residue vectors alike
    f = np.arange(400.0, 600.0, 0.1)
    p1, p2 = pole_from(500.0, 0.0043), pole_from(501.0, 0.0009)
    shape = np.array([1.0, -0.5, 0.3])
    res = np.array([shape * 1e-3, shape * 0.8e-3 * (1 + 0.05j)])
    out, merged = merge_unresolved(f, np.array([p1, p2]), res)
    assert out.size == 1 and merged == [pytest.approx(500.5, abs=0.01)]


def test_two_close_poles_with_distinct_shapes_stay_two():
    f = np.arange(400.0, 600.0, 0.1)
    p1, p2 = pole_from(500.0, 0.0043), pole_from(501.0, 0.0009)
    res = np.array([[1e-3, 0.0, 0.1e-3], [0.05e-3, 1e-3, 0.0]])  # +X and +Y
    out, merged = merge_unresolved(f, np.array([p1, p2]), res)
    assert out.size == 2 and merged == []


def test_a_second_cmif_curve_keeps_a_pair_with_alike_residues_apart():
    f = np.arange(90.0, 110.0, 0.05)

    def h(fr, z=0.01):
        return 1 / (fr ** 2 - f ** 2 + 2j * z * fr * f)

    H = np.array([[h(100.0), 0 * f], [0 * f, h(100.2)]])
    assert second_cmif_peak(f, H, 100.0, 100.2)
    assert not second_cmif_peak(f, H[:, :1], 100.0, 100.2)
    res = np.array([[1e-3, 1e-3, 1e-3], [1e-3, 1e-3, 1.02e-3]])
    lam = np.array([pole_from(100.0, 0.01), pole_from(100.2, 0.01)])
    out, _ = merge_unresolved(f, lam, res, second_peak=lambda lo, hi: True)
    assert out.size == 2
    out, _ = merge_unresolved(f, lam, res)
    assert out.size == 1


# ---------------------------------------------------------------------------------------------
# a mode judged in its own band: the wing's case

def test_modes_a_loud_unmodelled_stretch_hides_from_the_global_test_are_taken_back():
    """FRFs whose top 30 % holds loud content no pole models (the wing's FRFs to their Nyquist
    line): the global validation's noise level is that content's, and the 40 and 120 Hz modes
    failed it (only 300 Hz was reported); judged in their own bands they are modes."""
    f = np.arange(0.5, 1000.0, 0.5)
    truth = ModalModel([Mode(40.0, 0.01, shape=[0.3, 0.1, 0.05]),
                        Mode(120.0, 0.01, shape=[0.05, 0.28, 0.1]),
                        Mode(300.0, 0.005, shape=[0.3, 0.2, -0.1])], OUTS, INS)
    H = synthesize(truth, f)
    rng = np.random.default_rng(0)
    pk = np.abs(H).max()
    H = H + 1e-4 * pk * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
    k = np.ones(15) / 15
    loud = (np.convolve(rng.standard_normal(f.size), k, "same")
            + 1j * np.convolve(rng.standard_normal(f.size), k, "same"))
    top = f > 700
    H[..., top] += pk * loud[top] * np.array([1, 0.7, 0.4])[:, None, None]
    model, _ = _fit(FRFSet(f, H, None, OUTS, INS))
    got = [m.frequency_hz for m in model.modes]
    assert len(got) == 3
    for g, t in zip(got, (40.0, 120.0, 300.0)):
        assert g == pytest.approx(t, rel=1e-3)
    assert [round(x) for x in model.meta["fit"]["recovered_locally_hz"]] == [40, 120]
    for m, t in zip(model.modes, truth.modes):
        assert m.damping_ratio == pytest.approx(t.damping_ratio, rel=0.05)


def test_a_report_whose_candidates_lack_reasons_is_refused(tmp_path):
    from modaltool.errors import InputError
    from modaltool.io.report import read_report, write_report

    model, _ = _fit(_spiky_set())
    p = tmp_path / "r.yaml"
    write_report(model, p)
    doc = yaml.safe_load(p.read_text())
    del doc["candidates"][0]["reasons"]
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError, match="candidates"):
        read_report(p)


def test_the_local_noise_is_judged_off_the_peaks(monkeypatch):
    """``local_share``'s noise variance is that of the residual off its poles' peaks. A pole a
    third of a line wide, white noise, and a misfit at the peak's three lines that no pole
    models (a resolution-limited peak's leakage, ±90° to the data): judged against the whole
    band's residual the misfit counts as noise; judged off the peak, the pole's F and snr are
    several times larger. Without the misfit the two estimates agree (noise is noise)."""
    import math

    import modaltool.fitting.quality as quality
    from modaltool.fitting.lsfd import lsfd
    from modaltool.fitting.quality import local_share

    f = np.arange(150.0, 250.0, 0.25)
    fn, zeta = 200.0, 0.0004  # ζf = 0.08 Hz: a third of a line
    lam = np.array([complex(-zeta * 2 * math.pi * fn, 2 * math.pi * fn * math.sqrt(1 - zeta ** 2))])
    s = 2j * math.pi * f
    clean = (1e-2 / (s - lam[0]) + 1e-2 / (s - np.conj(lam[0])))[None, :]
    rng = np.random.default_rng(11)
    noise = 1e-4 * (rng.standard_normal(clean.shape) + 1j * rng.standard_normal(clean.shape))
    idx = np.flatnonzero(np.abs(f - fn) <= 0.3)
    assert idx.size == 3
    misfit = np.zeros_like(clean)
    misfit[0, idx] = 0.5 * np.abs(clean[0, idx]) * np.array([1j, -1j, 1j])

    def both(Y):
        res = lsfd(f, Y, lam, "receptance")
        off = local_share(f, Y, lam, "receptance", np.ones(1), 0, res.residues)
        with monkeypatch.context() as m:
            m.setattr(quality, "_noise_variance", lambda fl, Yw, fitted, lam, ss, dof: ss / dof)
            whole = local_share(f, Y, lam, "receptance", np.ones(1), 0, res.residues)
        return off, whole

    (F, snr), (F_all, snr_all) = both(clean + noise + misfit)
    assert F > 3 * F_all
    assert snr > 2 * snr_all
    (F, snr), (F_all, snr_all) = both(clean + noise)
    assert F == pytest.approx(F_all, rel=0.2)
    assert snr == pytest.approx(snr_all, rel=0.1)
