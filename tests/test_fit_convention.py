"""FRFs in the e^(−jωt) sign convention (or exported conjugated) are told by their phase, which
rises through every resonance, and fitted as their conjugates with a warning
(modaltool/fitting/convention.py, fit_modes)."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from helpers import hammer
from modaltool.errors import DataQualityWarning
from modaltool.fitting import fit_modes
from modaltool.fitting.convention import MIN_TURN, conjugated, phase_turns
from modaltool.measure.frf import FRFSet
from modaltool.model.capture import Channel
from modaltool.model.modal import ModalModel, Mode, synthesize

F = np.arange(0.25, 200.0, 0.25)
OUTS = tuple(Channel.from_name(f"p{i}:+X", "acceleration") for i in range(3))
MODEL = ModalModel([Mode(22.0, 0.02, shape=[0.3, 0.2, -0.1]),
                    Mode(61.0, 0.01, shape=[0.2, -0.3, 0.25]),
                    Mode(130.0, 0.015, shape=[0.25, 0.1, 0.3])], OUTS, hammer("+X", "p0"))

pytestmark = pytest.mark.filterwarnings("ignore:the damping of the mode")


def _sdof(f, fn, zeta):
    lam = complex(-zeta * 2 * math.pi * fn, 2 * math.pi * fn * math.sqrt(1 - zeta ** 2))
    s = 2j * math.pi * f
    return 1 / (s - lam) + 1 / (s - np.conj(lam))


def test_the_phase_turn_of_one_mode_by_hand():
    """An SDOF receptance, ζ 2 % at 40 Hz on 0.25 Hz lines: the summed power is at least a
    quarter of the peak's within ±√3 ζf = ±1.39 Hz (lines 38.75…41.25), one line more each
    side; its phase falls by 2·atan(1.64/0.8) = 2.24 rad over them, and the weighted statistic
    (more weight where the phase moves fastest) is larger, within (π/2, π)."""
    f = np.arange(1.0, 100.0, 0.25)
    H = _sdof(f, 40.0, 0.02)[None, :]
    ((hz, turn, power),) = phase_turns(f, H)
    assert hz == 40.0
    assert -math.pi < turn < -math.pi / 2
    assert power == pytest.approx(float(np.max(np.abs(H) ** 2)), rel=1e-12)
    ((_, turn_c, _),) = phase_turns(f, H.conj())
    assert turn_c == pytest.approx(-turn, rel=1e-12)


def test_conjugated_is_told_from_every_peak():
    Y = synthesize(MODEL, F).reshape(3, -1)
    assert conjugated(F, Y) == (False, [])
    conj, at = conjugated(F, Y.conj())
    assert conj
    assert at == pytest.approx([22.0, 61.0, 130.0], abs=0.25)


def test_one_rising_peak_among_falling_ones_is_not_a_convention():
    """A real set can show one peak whose phase rises (a channel fault, two close modes):
    one vote among several, so the FRFs are not conjugated."""
    Y = synthesize(MODEL, F).reshape(3, -1).copy()
    near = np.abs(F - 130.0) <= 8.0
    Y[:, near] = Y[:, near].conj()
    turns = phase_turns(F, Y)
    assert sum(t >= MIN_TURN for _, t, _ in turns) == 1
    assert conjugated(F, Y) == (False, [])


def test_noise_alone_has_no_convention():
    rng = np.random.default_rng(5)
    Y = rng.standard_normal((2, F.size)) + 1j * rng.standard_normal((2, F.size))
    assert conjugated(F, Y) == (False, [])


def test_a_conjugated_file_is_fitted_as_its_conjugate_and_says_so():
    H = synthesize(MODEL, F)
    good = fit_modes(FRFSet(F, H, None, MODEL.outputs, MODEL.inputs))
    with pytest.warns(DataQualityWarning, match=r"phase rises through the resonances at 22, 61, "
                      r"130 Hz.*e\^\(−jωt\).*fitted as their conjugates"):
        fit = fit_modes(FRFSet(F, H.conj(), None, MODEL.outputs, MODEL.inputs))
    assert [m.frequency_hz for m in fit.modes] == pytest.approx([22.0, 61.0, 130.0], rel=1e-9)
    assert [m.damping_ratio for m in fit.modes] == pytest.approx([0.02, 0.01, 0.015], rel=1e-7)
    assert [m.modal_mass_kg for m in fit.modes] == pytest.approx(
        [m.modal_mass_kg for m in good.modes], rel=1e-7)
    assert any("phase rises" in w for w in fit.meta["warnings"])
    assert not any("phase rises" in w for w in good.meta.get("warnings", []))


def test_an_ordinary_fit_does_not_warn_of_the_convention():
    H = synthesize(MODEL, F)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        fit_modes(FRFSet(F, H, None, MODEL.outputs, MODEL.inputs))
    assert not [w for w in said if "phase rises" in str(w.message)]
