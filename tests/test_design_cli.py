"""The design commands end to end: shaper, tmd, notch, lobes, estimate (CliRunner)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from modaltool.cli import main


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def report(tmp_path, modes, name="report.yaml"):
    p = tmp_path / name
    doc = {"modaltool_report": 1, "channels": ["tcp:+X"],
           "reference": {"point": "tcp", "direction": "+X"}, "modes": modes}
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.fixture
def r15(tmp_path):
    return report(tmp_path, [{"frequency_hz": 15.0, "damping_ratio": 0.05, "modal_mass_kg": 11.1}])


def test_shaper_zvd_prints_reference(r15):
    res = run("shaper", "--zvd", r15)
    assert res.exit_code == 0, res.output
    for s in ("0.2908", "0.4969", "0.2123", "33.38", "66.75"):
        assert s in res.stdout
    js = json.loads(run("shaper", "--zvd", r15, "--json").stdout)
    assert list(js)[:6] == ["type", "modes", "impulses", "duration_s", "insensitivity",
                            "residual_vibration"]
    assert js["type"] == "zvd"
    np.testing.assert_allclose([i["amplitude"] for i in js["impulses"]], [0.2908, 0.4969, 0.2123],
                               rtol=5e-4)
    assert js["duration_s"] == pytest.approx(0.06675, rel=5e-4)


def test_shaper_default_is_zvd_and_yaml_output(r15, tmp_path):
    out = tmp_path / "shaper.yaml"
    res = run("shaper", r15, "-o", out)
    assert res.exit_code == 0, res.output
    d = yaml.safe_load(out.read_text())
    assert d["type"] == "zvd" and len(d["impulses"]) == 3
    text = out.read_text()
    assert run("shaper", r15, "-o", out).exit_code == 0 and out.read_text() == text
    assert run("shaper", r15, "-o", r15).exit_code == 2  # output = input refused


def test_shaper_several_reports(tmp_path):
    a = report(tmp_path, [{"frequency_hz": 14.0, "damping_ratio": 0.05, "modal_mass_kg": 10}], "a.yaml")
    b = report(tmp_path, [{"frequency_hz": 17.0, "damping_ratio": 0.04, "modal_mass_kg": 10}], "b.yaml")
    res = run("shaper", a, b)
    assert res.exit_code == 0, res.output
    assert "SI shaper over 14.00-17.00 Hz" in res.stdout
    js = json.loads(run("shaper", a, b, "--json").stdout)
    assert [r["residual"] <= 0.05 * (1 + 1e-5) for r in js["residual_vibration"]] == [True, True]


def test_shaper_multimode_servo_negative(tmp_path):
    p = report(tmp_path, [{"frequency_hz": 15.0, "damping_ratio": 0.05},
                          {"frequency_hz": 40.0, "damping_ratio": 0.02}])
    js = json.loads(run("shaper", "--zv", "--mode", 1, "--mode", 2, p, "--json").stdout)
    assert len(js["impulses"]) == 4 and max(r["residual"] for r in js["residual_vibration"]) < 1e-12
    js = json.loads(run("shaper", "--zvd", "--servo-period", 0.001, p, "--json").stdout)
    assert all(abs(i["time_s"] / 0.001 - round(i["time_s"] / 0.001)) < 1e-9 for i in js["impulses"])
    assert "residual_before_rounding" in js
    res = run("shaper", "--negative", p)
    assert res.exit_code == 0 and "Warning: UM-ZV uses negative impulses" in res.stderr
    res = run("shaper", "--negative", "--zv", p)
    assert res.exit_code == 2 and "--negative selects UM-ZV" in res.stderr


def test_shaper_apply(r15, tmp_path):
    traj = tmp_path / "traj.csv"
    t = np.arange(0, 0.5, 0.001)
    rows = ["time [s],x [m],y [m]"] + [f"{float(ti)!r},{min(float(ti) / 0.2, 1) * 0.3!r},0.1" for ti in t]
    traj.write_text("\n".join(rows) + "\n")
    out = tmp_path / "shaped.csv"
    res = run("shaper", "--zv", r15, "--apply", traj, "-o", out)
    assert res.exit_code == 0, res.output
    lines = out.read_text().splitlines()
    assert lines[0] == "time [s],x [m],y [m]"
    last = [float(v) for v in lines[-1].split(",")]
    assert last[1] == 0.3 and last[2] == 0.1
    assert len(lines) - 1 == t.size + math.ceil(0.03338 / 0.001 - 1e-6)
    assert run("shaper", "--zv", r15, "--apply", traj).exit_code == 2


def test_tmd_prints_both(tmp_path):
    p = report(tmp_path, [{"frequency_hz": 8.0, "damping_ratio": 0.01, "modal_mass_kg": 100.0}])
    res = run("tmd", p, "--mass", 2)
    assert res.exit_code == 0, res.output
    for s in ("7.843", "4857", "16.90", "7.827", "0.08741", "8.569", "50.00", "Den Hartog"):
        assert s in res.stdout
    js = json.loads(run("tmd", p, "--mass-ratio", 0.02, "--json").stdout)
    for k in ("absorber", "den_hartog", "peak_before", "peak_after", "effective_damping_ratio"):
        assert k in js
    assert js["den_hartog"]["damping_n_s_per_m"] == pytest.approx(16.90, rel=5e-4)
    nomass = report(tmp_path, [{"frequency_hz": 8.0, "damping_ratio": 0.01}], "n.yaml")
    res = run("tmd", nomass, "--mass", 2)
    assert res.exit_code == 2 and "no modal mass" in res.stderr and len(res.stderr.splitlines()) == 1
    assert json.loads(run("tmd", nomass, "--mass", 2, "--modal-mass", 100, "--json").stdout)


def test_lobes(tmp_path):
    p = report(tmp_path, [{"frequency_hz": math.sqrt(5e6 / 100) / (2 * math.pi),
                           "damping_ratio": 0.02, "modal_mass_kg": 100.0}])
    res = run("lobes", p, "--kf", 8e8)
    assert res.exit_code == 0, res.output
    assert "0.2550 mm" in res.stdout
    csv = tmp_path / "lobes.csv"
    js = json.loads(run("lobes", p, "--kf", 8e8, "--json", "--csv", csv).stdout)
    assert js["absolute_limit_m"] == pytest.approx(0.2550e-3, rel=5e-4)
    assert js["best"] and {"rpm", "depth_m"} == set(js["best"][0]) and js["lobes"]
    assert csv.read_text().startswith("lobe,")
    res = run("lobes", p, "--model", "milling", "--kt", 8e8, "--flutes", 2, "--json")
    assert json.loads(res.stdout)["absolute_limit_m"] == pytest.approx(0.2453e-3, rel=5e-4)


def test_notch(tmp_path):
    p = report(tmp_path, [{"frequency_hz": 35.59, "damping_ratio": 0.02, "modal_mass_kg": 100.0}])
    res = run("notch", p, "--fs", 1000)
    assert res.exit_code == 0, res.output
    assert "b = [0.980475, -1.907893, 0.976136]" in res.stdout
    assert "a = [1.000000, -1.907893, 0.956610]" in res.stdout
    js = json.loads(run("notch", p, "--fs", 1000, "--json").stdout)
    assert set(js["filters"][0]) >= {"frequency_hz", "zeta_zero", "zeta_pole", "b", "a"}
    res = run("notch", p, "--fs", 80)
    assert res.exit_code == 0 and "Warning: notch at 35.59 Hz is above 0.4 fs" in res.stderr


def test_estimate():
    res = run("estimate", "two-mass", "--m1", 10, "--m2", 5, "--k", 1e5)
    assert res.exit_code == 0 and "22.51" in res.stdout and "27.57" in res.stdout
    res = run("estimate", "two-mass", "--j1", 1e-3, "--j2", 4e-3, "--k", 100)
    assert "25.16" in res.stdout and "56.27" in res.stdout
    res = run("estimate", "cantilever", "--length", 1, "--width", 0.05, "--height", 0.05)
    assert res.exit_code == 0 and "41.13" in res.stdout
    js = json.loads(run("estimate", "cantilever", "--length", 1, "--width", 0.05, "--height",
                        0.05, "--E", 69e9, "--json").stdout)
    assert js["frequencies_hz"][0] == pytest.approx(40.83, rel=5e-4)
    assert run("estimate", "two-mass", "--m1", 10, "--k", 1).exit_code == 2


BAD = {
    "empty": ("", "report is empty"),
    "not_yaml": ("modes: [1, 2\n", "not YAML"),
    "not_mapping": ("- 1\n", "not a mapping"),
    "version": ("modaltool_report: 7\n", "unknown report schema version"),
    "no_modes": ("modaltool_report: 1\nchannels: [a:+X]\nreference: {point: a, direction: +X}\n"
                 "modes: []\n", "modes must be a non-empty list"),
    "negative_f": ("modaltool_report: 1\nchannels: [a:+X]\nreference: {point: a, direction: +X}\n"
                   "modes: [{frequency_hz: -3, damping_ratio: 0.1}]\n", "modes[0].frequency_hz must be"),
    "zeta_ge_1": ("modaltool_report: 1\nchannels: [a:+X]\nreference: {point: a, direction: +X}\n"
                  "modes: [{frequency_hz: 3, damping_ratio: 1.0}]\n",
                  "modes[0].damping_ratio must be a number in [0, 1), got 1.0"),
    "string": ("modaltool_report: 1\nchannels: [a:+X]\nreference: {point: a, direction: +X}\n"
               "modes: [{frequency_hz: fast, damping_ratio: 0.1}]\n", "got 'fast'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("cmd", [["shaper"], ["tmd", "--mass", "1"], ["notch", "--fs", "1000"],
                                 ["lobes", "--kf", "1e8"]])
def test_bad_report_one_line_exit_2(tmp_path, case, cmd):
    text, match = BAD[case]
    p = tmp_path / "r.yaml"
    p.write_text(text)
    res = run(cmd[0], p, *cmd[1:])
    assert res.exit_code == 2
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {p}: ") and match in lines[0]
    assert res.stdout == ""


@pytest.mark.parametrize("cmd", [["shaper"], ["tmd"], ["notch"], ["lobes"], ["estimate"],
                                 ["estimate", "two-mass"], ["estimate", "cantilever"]])
def test_help(cmd):
    res = run(*cmd, "--help")
    assert res.exit_code == 0 and len(res.stdout.splitlines()) > 3


def test_lobes_from_frf_file(tmp_path):
    from modaltool.capture import Channel
    from modaltool.frf import FRFSet
    from modaltool.io import write_frf

    k, m, z = 5e6, 100.0, 0.02
    f = np.linspace(1, 100, 9901)
    w = 2 * np.pi * f
    G = 1 / (k - m * w * w + 2j * z * math.sqrt(k * m) * w)
    frf = FRFSet(f, (-(w ** 2) * G)[None, None, :], None,
                 (Channel.from_name("tcp:+X", "acceleration"),), (Channel("", "tcp", "+X", "force"),))
    p = tmp_path / "frf.h5"
    write_frf(frf, p)
    js = json.loads(run("lobes", p, "--kf", 8e8, "--json").stdout)
    assert js["absolute_limit_m"] == pytest.approx(0.2550e-3, rel=1e-3)


def test_sig_format():
    from modaltool.design.tables import sig

    assert sig(16.9028) == "16.90" and sig(4857.01) == "4857" and sig(61370.4) == "61370"
    assert sig(0.0857493) == "0.08575" and sig(None) == "-"
