"""Output-only modal analysis (issue 25): correlations, half-spectra and the operational pLSCF
against closed forms and simulated ambient records of known modal models."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from modaltool.errors import DataQualityWarning, InputError
from modaltool.measure.oma import half_spectra, output_correlations
from modaltool.model.capture import Channel
from modaltool.model.modal import mac
from modaltool.model.record import Record

FS = 128.0
MODES = [(6.0, 0.02), (14.0, 0.015), (14.6, 0.015), (31.0, 0.02)]  # a close pair at 14/14.6 Hz
PHI = np.array([[1.0, 0.6, 0.2], [0.3, 1.0, -0.4], [-0.8, 0.2, 1.0], [0.5, -0.7, 0.6]])
NAMES = ("a:+X", "b:+Y", "c:+Z")


def modal_record(n=400_000, seed=0, forces=2, noise=0.0):
    """Responses ``y = Σ_r φ_r q_r`` of modal coordinates driven through the exact discrete
    SDOF recursion by white forces at the first ``forces`` channels (modal force φ_r·F)."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(seed)
    F = rng.standard_normal((forces, n))
    dt = 1 / FS
    y = np.zeros((PHI.shape[1], n))
    for (f0, z), phi in zip(MODES, PHI, strict=True):
        wn = 2 * math.pi * f0
        wd = wn * math.sqrt(1 - z * z)
        a1, a2 = 2 * math.exp(-z * wn * dt) * math.cos(wd * dt), -math.exp(-2 * z * wn * dt)
        q = lfilter([1.0], [1.0, -a1, -a2], phi[:forces] @ F)
        y += np.outer(phi, q)
    y += noise * y.std(axis=1, keepdims=True) * rng.standard_normal(y.shape)
    return Record(FS, y, tuple(Channel.from_name(c, "acceleration") for c in NAMES))


def test_correlations_are_unbiased_and_linear():
    rng = np.random.default_rng(0)
    e = rng.standard_normal(50_000)
    y = np.vstack([e, 0.5 * np.roll(e, 7)])
    R, n_seg = output_correlations(y, 10, refs=[0], segment=10_000)
    assert n_seg == 5
    assert R[7, 1, 0] == pytest.approx(0.5, abs=0.02)
    assert R[0, 0, 0] == pytest.approx(1.0, abs=0.02)
    assert np.all(np.abs(np.delete(R[:, 1, 0], 7)) < 0.03)
    # one channel against itself is even: the lag-0 value is its variance
    assert R[0, 1, 0] == pytest.approx(0.0, abs=0.03)


@pytest.mark.parametrize("kw, match", [
    ({"max_lag": 0}, "at least 1"),
    ({"max_lag": 10, "refs": [3]}, "not among"),
    ({"max_lag": 600}, "too short"),
])
def test_correlation_errors(kw, match):
    with pytest.raises(InputError, match=match):
        output_correlations(np.ones((2, 1000)), **kw)


def test_warped_half_spectrum_is_exactly_continuous_pole_terms():
    """A sampled correlation R_k = Re(e^{μk}) (μ = (λ − 1/τ)Δt, the lag window included) has
    the half-spectrum Δt·[1/2 + Σ_{k≥1} R_k z^{−k}]; on the warped axis ω' = (2/Δt)tan(ωΔt/2)
    it is exactly A'/(jω' − μ') + conj. + a constant (fitting/oma.py)."""
    from modaltool.fitting.oma import unwarp_pole, warp

    dt, tau = 1 / FS, 3.0
    lam = complex(-0.02 * 2 * math.pi * 31, 2 * math.pi * 31)
    mu = lam - 1 / tau
    k = np.arange(8000)  # e^{Re μ k} is 1e-100 by the last lag
    R = np.real(np.exp(mu * k * dt))
    R[0] *= 0.5
    f = np.linspace(1.0, 50.0, 97)
    z = np.exp(2j * math.pi * f * dt)
    S = dt * (R[None, :] * z[:, None] ** (-k[None, :])).sum(axis=1)
    jw = 2j * math.pi * warp(f, FS)
    mw = (2 / dt) * (np.exp(mu * dt) - 1) / (np.exp(mu * dt) + 1)
    A = 0.5 * (1 - dt ** 2 * mw ** 2 / 4)
    model = (A / (jw - mw) + np.conj(A) / (jw - np.conj(mw))
             - dt ** 2 / 4 * 0.5 * (mw + np.conj(mw)))
    np.testing.assert_allclose(S, model, rtol=1e-9, atol=1e-12)
    # and the plain axis is off by (ωΔt)²/12 near fs/4
    plain = 0.5 / (2j * math.pi * f - mu / 1) + 0.5 / (2j * math.pi * f - np.conj(mu))
    assert np.max(np.abs(S - plain) / np.abs(S)) > 0.05
    # the warped pole maps back to the true one
    assert abs(unwarp_pole(mw, FS, tau) - lam) < 1e-9 * abs(lam)


def test_half_spectra_peak_at_the_modes():
    rec = modal_record(200_000)
    hs = half_spectra(rec.response, FS, n_lines=512)
    assert hs.S.shape == (3, 3, 512) and hs.frequency[-1] == pytest.approx(FS / 2)
    tr = np.real(np.einsum("iif->f", hs.S))  # Re S⁺ = S/2 ≥ 0: the auto-spectra
    for f0, _ in (MODES[0], MODES[3]):
        band = np.abs(hs.frequency - f0) < 2
        assert abs(hs.frequency[band][np.argmax(tr[band])] - f0) <= 2 * FS / 1024


class TestFitOutputOnly:
    def test_modes_of_a_simulated_ambient_record(self):
        from modaltool.fitting.oma import fit_output_only

        rec = modal_record(noise=0.05)
        with pytest.warns(DataQualityWarning, match="unscaled"):
            m = fit_output_only(rec, band=(2.0, 50.0))
        got = [x.frequency_hz for x in m.modes]
        assert len(got) == len(MODES), got
        for x, (f0, z), phi in zip(m.modes, MODES, PHI, strict=True):
            assert x.frequency_hz == pytest.approx(f0, rel=0.005)
            assert x.damping_ratio == pytest.approx(z, rel=0.3)
            assert x.modal_mass_kg is None
            assert mac(x.shape, phi) > 0.98
        assert m.meta["input_kind"] == "output-only"
        assert m.meta["output_only"]["references"] == list(NAMES)
        assert m.meta["fit"]["references"]["side"] == "inputs"
        assert "unscaled" in m.meta["warnings"][0]

    def test_named_references(self):
        from modaltool.fitting.oma import fit_output_only

        rec = modal_record(200_000)
        with pytest.warns(DataQualityWarning):
            m = fit_output_only(rec, references=["a:+X", "c:+Z"], band=(2.0, 50.0))
        assert m.meta["output_only"]["references"] == ["a:+X", "c:+Z"]
        with pytest.raises(InputError, match="no response channel named"):
            fit_output_only(rec, references=["q:+X"])
        with pytest.raises(InputError, match="twice"):
            fit_output_only(rec, references=["a:+X", "a:+X"])

    def test_command_line(self, tmp_path):
        from click.testing import CliRunner

        from modaltool.cli import main
        from modaltool.io.report import read_report
        from modaltool.io.ringdown import write_ringdown

        path = tmp_path / "ambient.h5"
        write_ringdown(modal_record(noise=0.05), path)
        out = tmp_path / "r.yaml"
        res = CliRunner().invoke(main, ["fit", "--output-only", str(path), "--band", "2:50",
                                        "-o", str(out)])
        assert res.exit_code == 0, res.output
        rep = read_report(out)
        assert [round(x.frequency_hz) for x in rep.modes] == [6, 14, 15, 31]
        assert rep.meta["input_kind"] == "output-only"
        res = CliRunner().invoke(main, ["fit", "--output-only", str(path), "--band", "2:50",
                                        "--references", "a:+X,b:+Y", "--json"])
        assert res.exit_code == 0, res.output
        assert json.loads(res.stdout)["input_kind"] == "output-only"
        res = CliRunner().invoke(main, ["fit", "--output-only", str(path), "--references",
                                        "inputs"])
        assert res.exit_code == 2 and "responses only" in res.output
        assert "Traceback" not in res.output
        res = CliRunner().invoke(main, ["fit", "--ringdown", str(path), "--references", "a:+X"])
        assert res.exit_code == 2 and "--references takes" in res.output
        res = CliRunner().invoke(main, ["fit", "--ringdown", "--output-only", str(path)])
        assert res.exit_code == 2 and "give one of" in res.output
        res = CliRunner().invoke(main, ["fit", "--output-only", "--ssi", str(path), "--band",
                                        "2:50", "-o", str(out)])
        assert res.exit_code == 0, res.output
        assert read_report(out).meta["fit"]["pole_estimator"] == "SSI-cov"
        assert ", ssi, band 2-50 Hz" in res.stdout.splitlines()[0]  # the estimator, not "lscf"
        for extra in (["--ringdown"], []):
            res = CliRunner().invoke(main, ["fit", "--ssi", str(path)] + extra)
            assert res.exit_code == 2 and "--ssi takes --output-only" in res.output


def test_band_kurtosis_tells_a_sinusoid_from_noise():
    from modaltool.fitting.harmonics import band_kurtosis

    t = np.arange(100_000) / 100.0
    rng = np.random.default_rng(3)
    mixed = np.cos(2 * np.pi * 10 * t) + 0.3 * rng.standard_normal(t.size)
    k = band_kurtosis(np.vstack([np.sin(2 * np.pi * 10 * t), rng.standard_normal(t.size),
                                 mixed]), 100.0, 10.0, 0.2)
    assert k[0] == pytest.approx(1.5, abs=0.02)  # a sinusoid's arcsine density
    assert k[1] == pytest.approx(3.0, abs=0.1)  # Gaussian
    assert 1.5 < k[2] < 2.0
    with pytest.raises(InputError, match="not inside"):
        band_kurtosis(np.ones((1, 100)), 100.0, 60.0, 1.0)


def test_a_motor_harmonic_is_listed_not_a_mode():
    """The same ambient record with a strong sinusoid between two modes: the harmonic is listed
    under harmonics, the modes are the same."""
    from modaltool.fitting.oma import fit_output_only

    rec = modal_record(noise=0.05)
    t = np.arange(rec.response.shape[1]) / FS
    y = rec.response + 3 * rec.response.std(axis=1, keepdims=True) * np.cos(
        2 * np.pi * 10.0 * t + np.array([[0.0], [1.0], [2.0]]))
    rec2 = Record(FS, y, rec.response_channels)
    import warnings

    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        m = fit_output_only(rec2, band=(2.0, 50.0))
    text = [str(w.message) for w in said]
    assert any("periodic components, not modes" in t and "10 Hz" in t for t in text), text
    assert not any("10.2" in t for t in text), text  # no frequency of the warped axis
    assert [round(h["frequency_hz"], 2) for h in m.meta["harmonics"]] == [10.0]
    assert m.meta["harmonics"][0]["kurtosis"] < 1.7
    got = [x.frequency_hz for x in m.modes]
    np.testing.assert_allclose(got, [f for f, _ in MODES], rtol=0.005)
    assert all(x.extra["kurtosis"] > 2.6 for x in m.modes)


def test_jackknife_over_segments():
    """Leave-one-group-out standard deviations: present for every mode, small against the
    damping, and the leave-out correlations are the record's without that group."""
    from modaltool.fitting.oma import fit_output_only
    from modaltool.measure.oma import leave_out_correlations

    rec = modal_record(noise=0.05)
    R, n_seg, sums = output_correlations(rec.response, 64, groups=4, segment=50_000)
    assert sums.n_groups == 4 and n_seg == 8
    # the full estimate is the count-weighted mean of the groups'
    np.testing.assert_allclose(sums.acc.sum(0) / sums.count.sum(0)[:, None, None], R)
    # leaving out a group = the correlations of the segments of the other groups
    y = rec.response
    keep = [s for s in range(8) if s % 4 != 1]
    R_other = sum(output_correlations(y[:, 50_000 * s:50_000 * (s + 1)], 64,
                                      segment=50_000)[0] for s in keep) / len(keep)
    np.testing.assert_allclose(leave_out_correlations(sums, 1), R_other, rtol=1e-9)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        m = fit_output_only(rec, band=(2.0, 50.0))
    assert m.meta["fit"]["jackknife_groups"] == 6
    for x in m.modes:
        assert 0 < x.frequency_std_hz < 0.01 * x.frequency_hz
        assert 0 < x.damping_std < 0.5 * x.damping_ratio


def test_ssi_cov_and_the_operational_plscf_agree():
    """The two estimators of issue 25 on one simulated ambient record: SSI-cov's stable
    clusters (the FRF path's stabilisation and clustering) and the operational pLSCF's modes
    agree within 0.5 % in frequency and 30 % in damping, mode for mode."""
    import warnings

    from modaltool.fitting.oma import fit_output_only
    from modaltool.fitting.ssi import ssi_cov
    from modaltool.fitting.stabilisation import cluster_poles, stabilisation_diagram

    rec = modal_record(noise=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        m = fit_output_only(rec, band=(2.0, 50.0))
        per = ssi_cov(rec.response, FS, list(range(8, 33, 2)), f_min_hz=2.0)
    cl = cluster_poles(stabilisation_diagram(per, (2.0, 50.0)))
    for x in m.modes:
        near = [c for c in cl if abs(c.frequency_hz - x.frequency_hz) < 0.005 * x.frequency_hz]
        assert near, (x.frequency_hz, [c.frequency_hz for c in cl])
        assert near[0].damping_ratio == pytest.approx(x.damping_ratio, rel=0.3)


def test_fit_output_only_with_ssi_cov():
    """--method ssi: SSI-cov's poles through the same stabilisation, clustering, validation and
    LSFD on the half-spectra give the same modes."""
    import warnings

    from modaltool.fitting.oma import fit_output_only

    rec = modal_record(noise=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        m = fit_output_only(rec, band=(2.0, 50.0), method="ssi", jackknife=False)
    assert m.meta["fit"]["pole_estimator"] == "SSI-cov"
    np.testing.assert_allclose([x.frequency_hz for x in m.modes], [f for f, _ in MODES],
                               rtol=0.005)
    np.testing.assert_allclose([x.damping_ratio for x in m.modes], [z for _, z in MODES],
                               rtol=0.3)
    with pytest.raises(InputError, match="method=lscf or ssi"):
        fit_output_only(rec, method="rfp")


def test_a_capture_force_is_left_out_with_a_note(tmp_path):
    """`fit --output-only` of a capture (a force channel beside the responses): the force is not
    used, and the fit says so rather than claiming none was measured."""
    import warnings

    from modaltool.fitting.oma import fit_output_only
    from modaltool.io.ringdown import read_ringdown

    path = tmp_path / "with_force.csv"
    rec = modal_record(60_000)
    rows = ["time [s],force [N]," + ",".join(f"{c} [m/s^2]" for c in NAMES)]
    for k in range(rec.response.shape[1]):
        rows.append(f"{k / FS:.8f},0.0," + ",".join(f"{v:.6g}" for v in rec.response[:, k]))
    path.write_text("\n".join(rows) + "\n")
    back = read_ringdown(path)
    assert back.meta["ignored_force"] is True
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        m = fit_output_only(back, band=(2.0, 50.0), jackknife=False)
    text = [str(w.message) for w in said]
    assert any("force channel is not used" in t for t in text), text
    assert "force channel is not used" in m.meta["warnings"][1]
    assert "ignored_force" not in read_ringdown_meta(rec, tmp_path)


def read_ringdown_meta(rec, folder):
    """The meta of a responses-only record written and read back (no force: no note)."""
    from modaltool.io.ringdown import read_ringdown, write_ringdown

    write_ringdown(rec, folder / "plain.h5")
    return read_ringdown(folder / "plain.h5").meta
