"""Simulated ambient records and the FDD / EFDD quick look (issue 25): closed-form spectra of
the simulation, the Welch spectral matrix against scipy, and EFDD against the model's modes."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from modaltool.errors import InputError
from modaltool.io.report import read_report
from modaltool.measure.fdd import efdd, fdd, fdd_peaks, fdd_quick_look, spectral_matrix
from modaltool.measure.synth_ambient import force_psd, response_psd, simulate_ambient

ROOT = Path(__file__).resolve().parent.parent
XY = ROOT / "tests" / "data" / "tcp_xy_model.yaml"  # 12, 20.0/20.1 (a close pair), 47 Hz
KR16 = ROOT / "sample_data" / "kr16_model.yaml"  # 8.6, 15, 27.5, 52 Hz


@pytest.fixture(scope="module")
def xy():
    return read_report(XY)


@pytest.fixture(scope="module")
def kr16():
    return read_report(KR16)


def welch(y, fs, nperseg):
    from scipy.signal import welch as w

    return w(y, fs=fs, window="hann", nperseg=nperseg)


# ---- force spectra by hand --------------------------------------------------------------------

def test_force_psd_closed_forms():
    fs, s = 256.0, 2.0
    assert force_psd([3.0, 90.0], fs=fs, force_rms=s) == pytest.approx([2 * s * s / fs] * 2)
    # pink: flat below fs/1024 = 0.25 Hz, 1/f above; integral over 0..fs/2 is σ²
    k = 128 / (0.25 * (1 + math.log(128 / 0.25)))
    assert force_psd([0.1, 0.25, 10.0], fs=fs, force_rms=s, colour="pink") == pytest.approx(
        [2 * s * s / fs * k, 2 * s * s / fs * k, 2 * s * s / fs * k * 0.025])
    # low-pass: half the power at the corner
    lp = force_psd([0.0, 20.0], fs=fs, colour="lowpass:20")
    assert lp[1] / lp[0] == pytest.approx(0.5)
    for colour in ("white", "pink", "lowpass:20"):
        f = np.linspace(0, fs / 2, 200001)
        assert np.trapezoid(force_psd(f, fs=fs, force_rms=s, colour=colour), f) == \
            pytest.approx(s * s, rel=2e-3)


# ---- the simulation against the closed form ---------------------------------------------------

@pytest.mark.parametrize("colour", ["white", "pink", "lowpass:15"])
def test_output_psd_matches_the_closed_form(xy, colour):
    rec = simulate_ambient(xy, duration_s=600.0, colour=colour, force_rms=3.0, seed=2)
    assert rec.response.shape == (3, 153600) and rec.command is None
    assert [c.unit for c in rec.response_channels] == ["m/s^2"] * 3
    f, G = welch(rec.response, rec.fs, 4096)
    true = response_psd(xy, f, fs=rec.fs, force_rms=3.0, colour=colour)
    band = (f > 5) & (f < 100)
    ratio = G[:, band] / true[:, band]
    # 74 Welch averages: the mean ratio over 1500 lines within 3 %, 95 % of lines within 40 %
    assert np.all(np.abs(ratio.mean(axis=1) - 1) < 0.03), ratio.mean(axis=1)
    assert np.percentile(np.abs(ratio - 1), 95) < 0.4
    # the RMS force is what was asked: the total response power agrees within 3 %
    assert np.trapezoid(G[:, band], f[band]) == pytest.approx(
        np.trapezoid(true[:, band], f[band]), rel=0.03)


def test_fewer_forces_and_sensor_noise(xy):
    rec = simulate_ambient(xy, duration_s=600.0, n_forces=1, noise_response=0.01, seed=3)
    assert rec.meta["simulated"]["forces"] == ["tcp:+X"]
    f, G = welch(rec.response, rec.fs, 4096)
    true = response_psd(xy, f, fs=rec.fs, n_forces=1) + 2 * 0.01 ** 2 / rec.fs
    band = (f > 5) & (f < 100)
    assert np.all(np.abs((G[:, band] / true[:, band]).mean(axis=1) - 1) < 0.03)
    # a force along X only: the 20.1 Hz Y mode (no X in its shape) is not driven; the Y
    # channel's PSD at 20.1 Hz is below what forces at every channel give
    every = response_psd(xy, [20.1], fs=rec.fs)[1, 0]
    assert response_psd(xy, [20.1], fs=rec.fs, n_forces=1)[1, 0] < 1e-2 * every


def test_harmonic_shows_at_its_frequency(xy):
    rec = simulate_ambient(xy, duration_s=600.0, harmonic=(16.0, 0.05), seed=4)
    plain = simulate_ambient(xy, duration_s=600.0, seed=4)
    h = rec.meta["simulated"]["harmonic"]
    assert h["frequency_hz"] == 16.0 and len(h["phase_rad"]) == 3
    diff = rec.response - plain.response  # the same forces: the difference is the sinusoid
    t = np.arange(rec.n_samples) / rec.fs
    want = 0.05 * np.sin(2 * math.pi * 16.0 * t[None, :] + np.array(h["phase_rad"])[:, None])
    assert np.max(np.abs(diff - want)) < 1e-12
    f, G = welch(rec.response, rec.fs, 4096)
    k = int(np.argmax(G[0] * ((f > 13) & (f < 19))))
    assert f[k] == pytest.approx(16.0, abs=f[1])
    # a sinusoid of amplitude A carries A²/2 of power: the lines around it sum to it
    near = np.abs(f - 16.0) < 4 * f[1]
    assert np.sum(G[0, near] - plain_psd(plain, near)) * f[1] == pytest.approx(0.05 ** 2 / 2,
                                                                              rel=0.05)


def plain_psd(rec, near):
    return welch(rec.response, rec.fs, 4096)[1][0, near]


def test_same_seed_same_record(xy):
    a = simulate_ambient(xy, duration_s=20.0, seed=7)
    b = simulate_ambient(xy, duration_s=20.0, seed=7)
    c = simulate_ambient(xy, duration_s=20.0, seed=8)
    assert np.array_equal(a.response, b.response) and not np.array_equal(a.response, c.response)


@pytest.mark.parametrize("kw, msg", [
    ({"fs": 0.0}, "`fs` must be a positive"),
    ({"duration_s": -1.0}, "`duration_s` must be a positive"),
    ({"force_rms": float("nan")}, "`force_rms`"),
    ({"noise_response": -0.1}, "`noise_response`"),
    ({"fs": 60.0}, "Nyquist"),
    ({"n_forces": 4}, "`n_forces` must be an integer from 1 to 3"),
    ({"n_forces": 0}, "`n_forces`"),
    ({"colour": "blue"}, "`colour` must be white, pink or lowpass"),
    ({"colour": "lowpass:x"}, "low-pass corner"),
    ({"harmonic": (200.0, 1.0)}, "not between 0 and the Nyquist"),
    ({"harmonic": (20.0, 0.0)}, "harmonic amplitude"),
    ({"harmonic": "20"}, "`harmonic` must be (f_hz, amplitude_m_s2)"),
    ({"duration_s": 0.1}, "too short"),
])
def test_refusals(xy, kw, msg):
    with pytest.raises(InputError, match=re.escape(msg)):
        simulate_ambient(xy, **kw)


# ---- FDD / EFDD -------------------------------------------------------------------------------

def test_spectral_matrix_is_welch(xy):
    from scipy.signal import csd

    rec = simulate_ambient(xy, duration_s=60.0, seed=5)
    f, G, k = spectral_matrix(rec.response, rec.fs, nperseg=512)
    fw, W = welch(rec.response, rec.fs, 512)
    assert k == 2 * 15360 // 512 - 1 and np.allclose(f, fw)
    assert np.allclose(G[:, 1, 1].real, W[1], rtol=1e-10, atol=0)
    # G[f, i, j] = E[Y_i Y_j*]: scipy's csd(x, y) is E[X* Y], so G[:, 0, 2] = csd(y2, y0)
    assert np.allclose(G[:, 0, 2], csd(rec.response[2], rec.response[0], fs=rec.fs,
                                       nperseg=512)[1], rtol=1e-10, atol=1e-20)
    assert np.allclose(G, np.conj(np.transpose(G, (0, 2, 1))))


def test_spectral_matrix_refusals():
    y = np.zeros((2, 1000))
    with pytest.raises(InputError, match="longer than the record"):
        spectral_matrix(y, 100.0, nperseg=2048)
    with pytest.raises(InputError, match="integer ≥ 16"):
        spectral_matrix(y, 100.0, nperseg=8.5)


@pytest.fixture(scope="module")
def quick_xy(xy):
    rec = simulate_ambient(xy, duration_s=600.0, colour="pink", noise_response=1e-4, seed=1)
    return fdd(rec, nperseg=4096, band=(2.0, 100.0))


def test_first_singular_value_peaks_at_each_mode(quick_xy, kr16):
    res = quick_xy
    df = res["df_hz"]
    peaks = fdd_peaks(res)
    # 12 and 47 Hz; the 20.0/20.1 pair is 0.1 Hz apart, under two lines: one peak
    assert len(peaks) == 3
    for p, want in zip(peaks, (12.0, 20.0, 47.0), strict=True):
        # 74 averages move the top of a bell by its random error: within its half-power
        # half-width ζf (plus a line) of a mode (the pair's peak: of 20.0 or of 20.1 Hz)
        assert min(abs(p - want), abs(p - 20.1)) <= 0.015 * want + df, (p, want)
    # the close pair is in the second singular value: it peaks there too
    s2 = res["singular_values"][:, 1]
    near = np.abs(res["frequency_hz"] - 20.05) < 1.0
    assert s2[near].max() > 30 * np.median(s2)
    rec = simulate_ambient(kr16, duration_s=600.0, seed=6)
    res16 = fdd(rec, nperseg=4096, band=(2.0, 100.0))
    got = fdd_peaks(res16)
    assert len(got) == 4
    for p, m in zip(got, kr16.modes, strict=True):
        assert abs(p - m.frequency_hz) <= m.damping_ratio * m.frequency_hz + res16["df_hz"]


def test_closed_form_singular_values_peak_within_one_line(kr16):
    """The exact spectral matrix H S_f Hᴴ (no averaging error): its first singular value peaks
    within one line of each mode."""
    from modaltool.measure.synth_mimo import shaker_model
    from modaltool.model.modal import synthesize

    fs, df = 256.0, 256.0 / 4096
    f = np.arange(1, 1601) * df
    H = synthesize(shaker_model(kr16, ["tcp:+X", "tcp:+Y", "tcp:+Z"]), f)
    G = np.einsum("oif,pif->fop", H, np.conj(H)) * force_psd(f, fs=fs)[:, None, None]
    res = {"frequency_hz": f, "singular_values": np.linalg.svd(G, compute_uv=False)}
    got = fdd_peaks(res)
    assert len(got) == 4
    for p, m in zip(got, kr16.modes, strict=True):
        assert abs(p - m.frequency_hz) <= df, (p, m.frequency_hz)


def test_efdd_frequency_and_damping_of_well_separated_modes(quick_xy, xy, kr16):
    for f0, zeta in ((12.0, 0.015), (47.0, 0.015)):
        m = efdd(quick_xy, f0)
        assert m["frequency_hz"] == pytest.approx(f0, rel=0.005), m["frequency_hz"]
        assert m["damping_ratio"] == pytest.approx(zeta, rel=0.30), m["damping_ratio"]
        assert m["bell_hz"][0] < f0 < m["bell_hz"][1] and m["n_extrema"] >= 3
        assert m["correlation"][0] == 1.0
    # the shape is the mode's (unscaled): MAC with the model's shape above 0.99
    from modaltool.model.modal import mac

    shape = np.array(xy.modes[3].shape, complex)
    assert mac(efdd(quick_xy, 47.0)["shape"], shape) > 0.99
    rec = simulate_ambient(kr16, duration_s=600.0, seed=6, colour="lowpass:40")
    look = fdd_quick_look(rec, nperseg=4096, band=(2.0, 100.0), peaks=[27.5, 52.0])
    for m, want in zip(look["modes"], kr16.modes[2:], strict=True):
        assert m["frequency_hz"] == pytest.approx(want.frequency_hz, rel=0.005)
        assert m["damping_ratio"] == pytest.approx(want.damping_ratio, rel=0.30)


def test_efdd_of_a_close_pair_is_refused_not_guessed(quick_xy):
    # the first singular vector flips between the X and the Y mode: no bell to fit
    with pytest.raises(InputError, match="the bell at .* spans .* a close pair"):
        efdd(quick_xy, 20.0)
    look_modes = [efdd(quick_xy, 12.0)]
    assert look_modes[0]["n_lines"] >= 3


def test_efdd_and_fdd_refusals(quick_xy, xy):
    with pytest.raises(InputError, match="outside the lines"):
        efdd(quick_xy, 300.0)
    rec = simulate_ambient(xy, duration_s=60.0)
    with pytest.raises(InputError, match="is empty"):
        fdd(rec, band=(50.0, 10.0))
    with pytest.raises(InputError, match="holds 1 lines"):
        fdd(rec, nperseg=256, band=(10.0, 10.5))


# ---- the CLI: simulate --ambient, info, plot fdd ----------------------------------------------

def run(args):
    from click.testing import CliRunner

    from modaltool.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def ambient_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("amb") / "ambient.h5"
    res = run(["simulate", XY, "--ambient", "-o", path, "--duration", "300", "--fs", "256",
               "--harmonic", "16:0.05", "--noise-response", "0.001", "--force-rms", "2",
               "--seed", "3"])
    assert res.exit_code == 0, res.output
    assert "ambient, 300 s at 256 Hz" in res.output and "harmonic 16 Hz" in res.output
    return path


def test_simulate_ambient_file_round_trips(ambient_file, xy):
    from modaltool.io.ringdown import read_ringdown

    rec = read_ringdown(ambient_file)
    want = simulate_ambient(xy, fs=256.0, duration_s=300.0, harmonic=(16.0, 0.05),
                            noise_response=0.001, force_rms=2.0, seed=3)
    assert rec.command is None and rec.fs == 256.0
    assert np.array_equal(rec.response, want.response)
    assert rec.meta["simulated"]["kind"] == "ambient"
    assert rec.meta["simulated"]["harmonic"]["frequency_hz"] == 16.0


def test_simulate_ambient_csv_and_json(tmp_path):
    import json

    from modaltool.io.ringdown import read_ringdown

    out = tmp_path / "a.csv"
    res = run(["simulate", XY, "--ambient", "-o", out, "--duration", "10", "--fs", "256",
               "--forces", "2", "--colour", "pink", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["forces"] == ["tcp:+X", "tcp:+Y"] and d["colour"] == "pink"
    assert read_ringdown(out).response.shape == (3, 2560)


def test_info_reads_the_ambient_record(ambient_file):
    res = run(["info", ambient_file])
    assert res.exit_code == 0, res.output
    assert "record of responses (no force), simulated ambient, 256 Hz, 300 s" in res.output
    assert "tcp:+X [m/s^2], tcp:+Y [m/s^2], tcp:+Z [m/s^2]" in res.output


@pytest.mark.parametrize("extra, msg", [
    (["--ringdown"], "give --ambient or --ringdown, not both"),
    (["--shakers", "tcp:+X"], "give --ambient or --shakers, not both"),
    (["--hit", "tcp:+Y"], "--hit does not go with --ambient"),
    (["--hits", "3"], "--hits does not go with --ambient"),
    (["--harmonic", "16"], "--harmonic '16': give F_HZ:AMP"),
    (["--harmonic", "600:1"], "not between 0 and the Nyquist"),
    (["--colour", "blue"], "`colour` must be white, pink or lowpass"),
    (["--forces", "7"], "`n_forces` must be an integer from 1 to 3"),
])
def test_simulate_ambient_refusals(tmp_path, extra, msg):
    out = tmp_path / "x.h5"
    res = run(["simulate", XY, "--ambient", "-o", out, "--duration", "10", *extra])
    assert res.exit_code == 2, res.output
    assert msg in res.output and "Traceback" not in res.output
    assert [ln for ln in res.output.splitlines() if ln.startswith("Error")] == \
        [next(ln for ln in res.output.splitlines() if msg in ln)]
    assert not out.exists()


def test_ambient_options_need_ambient(tmp_path):
    res = run(["simulate", XY, "-o", tmp_path / "x.h5", "--harmonic", "16:0.1"])
    assert res.exit_code == 2 and "--harmonic is an option of --ambient" in res.output


def test_plot_fdd(ambient_file, tmp_path):
    import json

    out = tmp_path / "fdd.png"
    res = run(["plot", "fdd", ambient_file, "-o", out, "--band", "2:100"])
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the 12 and 47 Hz modes named with their EFDD f; the close pair refused; the harmonic seen
    assert re.search(r"peak 1[12](\.\d+)? Hz: f 12\.0\d Hz", res.output), res.output
    assert re.search(r"f 4[67]\.\d+ Hz", res.output)
    # the sinusoid and the close pair: bells no wider than the window, no EFDD
    assert re.search(r"peak 16 Hz: no EFDD \(the bell at 16 Hz spans [1-4] line", res.output)
    assert re.search(r"peak 20(\.\d+)? Hz: no EFDD", res.output), res.output
    res = run(["plot", "fdd", ambient_file, "-o", tmp_path / "f.svg", "--peak", "47",
               "--segment", "2048", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["df_hz"] == 0.125 and len(d["peaks"]) == 1
    assert d["peaks"][0]["frequency_hz"] == pytest.approx(47.0, rel=0.005)
    assert d["peaks"][0]["damping_ratio"] == pytest.approx(0.015, rel=0.3)


def test_plot_fdd_refusals(ambient_file, tmp_path):
    res = run(["plot", "fdd", tmp_path / "none.h5", "-o", tmp_path / "f.png"])
    assert res.exit_code == 2 and "does not exist" in res.output
    res = run(["plot", "fdd", ambient_file, "-o", tmp_path / "f.png", "--segment", "10000000"])
    assert res.exit_code == 2 and "longer than the record" in res.output
    assert "ambient.h5" in res.output and not (tmp_path / "f.png").exists()
    res = run(["plot", "fdd", ambient_file, "-o", ambient_file])
    assert res.exit_code == 2


def test_plot_fdd_figure_without_fitted_peaks(quick_xy):
    from modaltool.plots import plot_fdd

    fig = plot_fdd(dict(quick_xy, modes=[{"peak_hz": 20.0, "error": "no bell"}]))
    assert len(fig.axes) == 1
    fig = plot_fdd(dict(quick_xy, modes=[efdd(quick_xy, 12.0)]))
    assert len(fig.axes) == 2 and "FDD of 3 channels" in fig.axes[0].get_title()


def test_efdd_with_an_odd_segment(xy):
    rec = simulate_ambient(xy, duration_s=600.0, seed=9)
    res = fdd(rec, nperseg=4095, band=(2.0, 100.0))
    assert res["nperseg"] == 4095 and res["df_hz"] == pytest.approx(256.0 / 4095)
    m = efdd(res, 47.0)
    assert m["frequency_hz"] == pytest.approx(47.0, rel=0.005)
    assert m["damping_ratio"] == pytest.approx(0.015, rel=0.3)
