"""docs/contributing.md's recipes, each followed once: a new file format, fitting method, input
shaper, figure and drive signal, registered in the one place the recipe names and then used
through the library and the command line."""
from __future__ import annotations

import math
import sys
import types

import numpy as np
import pytest
from click.testing import CliRunner

import modaltool as mt
from helpers import sdof


@pytest.fixture
def module(monkeypatch):
    """A throw-away module ``modaltool_contrib_test`` to hold the new code (as a new file would)."""
    mod = types.ModuleType("modaltool_contrib_test")
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    return mod


# ---- a new file format -------------------------------------------------------------------------


def test_recipe_new_format(sdof_model, module, tmp_path):
    """A text format '.tiny': a first line 'tiny FS', then rows 'force response'."""
    from modaltool.io import FORMATS, Format, register_format
    from modaltool.model.capture import Capture, Channel

    def sniff(path):
        with open(path, "rb") as fh:
            return fh.read(5) == b"tiny "

    def read_capture(path, **_options):
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().split("\n")
        fs = float(lines[0].split()[1])
        data = np.array([[float(x) for x in row.split()] for row in lines[1:] if row.strip()])
        return Capture(fs, data[None, :, 0], data[None, None, :, 1],
                       Channel.from_name("tcp:+X", "force", "N"),
                       (Channel.from_name("tcp:+X", "acceleration", "m/s^2"),),
                       {"source": str(path)})

    module.SUFFIXES, module.sniff, module.read_capture = (".tiny",), sniff, read_capture
    # a capture to write in the new format: a simulated bump test, one continuous record
    cap = mt.simulate(sdof_model, n_hits=3, fs=512, seed=4)
    force, resp = cap.force.ravel(), cap.response[:, 0, :].ravel()
    path = tmp_path / "bump.tiny"
    path.write_text(f"tiny {cap.fs}\n" + "\n".join(f"{float(a)!r} {float(b)!r}"
                                                 for a, b in zip(force, resp, strict=True)),
                    encoding="utf-8")
    register_format(Format("tiny", module.SUFFIXES, module.sniff, True, module.read_capture))
    try:
        got = mt.read_capture(path)
        assert got.fs == cap.fs and np.array_equal(got.force.ravel(), force)
        d = mt.describe(path)
        assert d["kind"] == "capture" and d["usable_hits"] == 3
        from modaltool.cli import main

        r = CliRunner().invoke(main, ["info", str(path)])
        assert r.exit_code == 0, r.output
        assert str(path) in r.output and "512" in r.output
    finally:
        del FORMATS["tiny"]


# ---- a new fitting method ----------------------------------------------------------------------


def test_recipe_new_fitting_method(kr16_model, module):
    from modaltool.fitting.lscf import lscf
    from modaltool.registry import FIT_METHODS

    calls = []

    def poles(frequency_hz, H, orders):
        calls.append(len(orders))
        return lscf(frequency_hz, H, orders)

    module.poles = poles
    FIT_METHODS.add("lscf-copy", label="pLSCF (copy)", help="the recipe's test method",
                    target="modaltool_contrib_test:poles")
    try:
        model = kr16_model
        cap = mt.simulate(model, n_hits=4, fs=1024, seed=2)
        frf = mt.estimate_frf(cap)
        ref = mt.fit_modes(frf)
        new = mt.fit_modes(frf, method="lscf-copy")
        assert calls, "the registered method was not called"
        assert len(new.modes) == len(ref.modes)
        for a, b in zip(new.modes, ref.modes, strict=True):
            assert a.frequency_hz == pytest.approx(b.frequency_hz, rel=1e-9)
        from modaltool.cli import main

        assert "lscf-copy" in CliRunner().invoke(main, ["fit", "--help"]).output
    finally:
        FIT_METHODS.remove("lscf-copy")
    with pytest.raises(mt.InputError, match="`method` must be one of lscf, rfp, got 'lscf-copy'"):
        mt.fit_modes(frf, method="lscf-copy")


# ---- a new input shaper ------------------------------------------------------------------------


def test_recipe_new_shaper(module):
    """A two-impulse ZV written anew: A ∝ [1, K], t = [0, T_d/2] (docs/references.md §4)."""
    from modaltool.cli import main  # built before the shaper is added (its flags are fixed)
    from modaltool.design.shaper import design_shaper, residual_vibration, shaper_impulses
    from modaltool.registry import SHAPERS

    def impulses(frequency_hz, damping_ratio, vtol):
        K = math.exp(-damping_ratio * math.pi / math.sqrt(1 - damping_ratio ** 2))
        td = 1.0 / (frequency_hz * math.sqrt(1 - damping_ratio ** 2))
        return [1.0, K], [0.0, td / 2]

    module.impulses = impulses
    SHAPERS.add("zv2", label="ZV (recipe)", help="The recipe's test shaper.",
                target="modaltool_contrib_test:impulses", flag=True, overlay=True, schedule=True)
    try:
        A, t = shaper_impulses("zv2", 15.0, 0.05)
        assert A == pytest.approx([0.5392, 0.4608], abs=1e-4)  # references.md §4 ✓
        assert t[1] == pytest.approx(33.38e-3, abs=1e-5)
        assert residual_vibration(A, t, 15.0, 0.05) == pytest.approx(0.0, abs=1e-12)
        d = design_shaper(sdof(f=15.0, zeta=0.05), "zv2")
        assert d.type == "zv2" and d.shaper.amplitudes == pytest.approx(A)
        # flags are built when the command line is imported: a fresh process shows the new one
        code = ("import sys, types; m = types.ModuleType('modaltool_contrib_test'); "
                "sys.modules[m.__name__] = m\n"
                "from modaltool.registry import SHAPERS\n"
                "SHAPERS.add('zv2', label='ZV (recipe)', help='The recipe test shaper.', "
                "target='modaltool_contrib_test:impulses', flag=True, overlay=True, schedule=True)\n"
                "from click.testing import CliRunner\nfrom modaltool.cli import main\n"
                "print(CliRunner().invoke(main, ['shaper', '--help']).output)")
        import subprocess

        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=60)
        assert "--zv2" in out.stdout and "The recipe test shaper." in out.stdout, out.stderr
        assert "--zv2" not in CliRunner().invoke(main, ["shaper", "--help"]).output
    finally:
        SHAPERS.remove("zv2")
    with pytest.raises(mt.InputError, match="shaper type must be one of"):
        shaper_impulses("zv2", 15.0, 0.05)


# ---- a new figure ------------------------------------------------------------------------------


def test_recipe_new_figure(kr16_model, module):
    from modaltool.registry import FIGURES

    def plot_damping_ratios(model):
        from matplotlib.figure import Figure

        fig = Figure()
        ax = fig.add_subplot()
        ax.plot([m.frequency_hz for m in model.modes], [100 * m.damping_ratio for m in model.modes],
                "o")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("damping [%]")
        return fig

    module.plot_damping_ratios = plot_damping_ratios
    FIGURES.add("damping-ratios", help="damping over frequency (the recipe's figure)",
                target="modaltool_contrib_test:plot_damping_ratios", function="plot_damping_ratios")
    try:
        fig = mt.plot_damping_ratios(kr16_model)
        assert fig.axes[0].get_ylabel() == "damping [%]"
        assert len(fig.axes[0].lines[0].get_xdata()) == len(kr16_model.modes)
        assert "plot_damping_ratios" in dir(mt)
        from modaltool.cli.plot import _figures_epilog

        assert "damping over frequency (the recipe's figure)" in _figures_epilog()
    finally:
        FIGURES.remove("damping-ratios")
        mt.__dict__.pop("plot_damping_ratios", None)
    with pytest.raises(AttributeError):
        _ = mt.plot_damping_ratios


# ---- a new drive signal --------------------------------------------------------------------------


def test_recipe_new_drive_signal(module, tmp_path):
    """A periodic square wave of whole periods at the band's lowest line (its odd harmonics
    above): crest factor 1 by construction."""
    from modaltool.measure.excite import Built, band_lines
    from modaltool.registry import DRIVE_SIGNALS

    def square_drive(fs, band, *, period_s=None, n_periods=None):
        n = round(period_s * fs)
        k = band_lines(n, fs, band)[0]
        x = np.sign(np.sin(2 * np.pi * k * (np.arange(n) + 0.5) / n))
        return Built(np.tile(x, n_periods or 1), n, n_periods or 1, np.array([k * fs / n]), {})

    module.square_drive = square_drive
    DRIVE_SIGNALS.add("square", help="The recipe's square wave.",
                      target="modaltool_contrib_test:square_drive")
    try:
        e = mt.excitation("square", fs=1000.0, band=(5.0, 100.0), period_s=1.0, n_periods=2,
                          level=3.0)
        assert e.crest_factor == pytest.approx(1.0) and e.peak == pytest.approx(3.0)
        with pytest.raises(mt.InputError, match="--duty does not apply to a square drive"):
            mt.excitation("square", fs=1000.0, band=(5.0, 100.0), period_s=1.0, duty_pct=50)
        from modaltool.cli import main

        r = CliRunner().invoke(main, ["excite", "square", "--fs", "1000", "--band", "5:100",
                                      "--period", "1", "-o", str(tmp_path / "sq.csv"), "--json"])
        assert r.exit_code == 0, r.output
        assert (tmp_path / "sq.csv").read_text().startswith("time [s],drive\n")
    finally:
        DRIVE_SIGNALS.remove("square")
    with pytest.raises(mt.InputError, match="unknown drive signal 'square'"):
        mt.excitation("square", fs=1000.0, band=(5.0, 100.0), period_s=1.0)
