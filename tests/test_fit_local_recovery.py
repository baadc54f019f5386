"""The local recovery (selection._recover_local) when the global validation keeps no pole at
all: one FRF whose top holds far more energy than its modes (a real wing channel's FRF rises
60x over its last 30 Hz, and 6 of its 18 channels, fitted alone, had ended in "no stable mode
found" with every mode's cluster in the diagram)."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from modaltool.errors import FitError
from modaltool.fitting.core import fit_modes
from modaltool.fitting.selection import _recover_local
from modaltool.fitting.stabilisation import Cluster
from modaltool.measure.frf import FRFSet
from modaltool.model.capture import Channel
from modaltool.model.modal import pole_from

F = np.arange(0.3125, 1280.0, 0.3125)
MODES = [(51.8, 0.01, 1.0), (125.2, 0.008, 0.6), (328.4, 0.006, 0.5)]


def _frf(top: float, seed: int = 0) -> FRFSet:
    """Accelerance of three normal modes (unit modal mass, amplitude a), 0.1 % noise, and
    above 800 Hz complex noise rising as ((f − 800)/480)² to ``top`` × the modes' peak."""
    s = 2j * math.pi * F
    Y = np.zeros(F.size, complex)
    for fz, z, a in MODES:
        p = pole_from(fz, z)
        r = -1j * a / (2 * p.imag)
        Y += s ** 2 * (r / (s - p) + np.conj(r) / (s - np.conj(p)))
    rng = np.random.default_rng(seed)
    peak = np.abs(Y).max()
    ramp = np.clip((F - 800.0) / 480.0, 0.0, None) ** 2
    Y = Y + (top * ramp + 1e-3) * peak * (rng.standard_normal(F.size)
                                          + 1j * rng.standard_normal(F.size))
    return FRFSet(F, Y[None, None, :], None, (Channel.from_name("s1:+Z", "acceleration"),),
                  (Channel.from_name("p1:+Z", "force"),))


@pytest.mark.parametrize("top", [30.0])
def test_modes_under_a_loud_top_are_found_in_their_own_bands(top):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = fit_modes(_frf(top))
    assert [m.frequency_hz for m in model.modes] == pytest.approx([m[0] for m in MODES],
                                                                   rel=1e-3)
    assert [m.damping_ratio for m in model.modes] == pytest.approx([m[1] for m in MODES],
                                                                    rel=0.05)
    assert model.meta.get("candidates", []) == []
    assert model.meta["fit"]["recovered_locally_hz"] == pytest.approx([m[0] for m in MODES],
                                                                      rel=1e-3)


def test_recovery_from_no_kept_pole_by_hand():
    """No pole kept: each cluster is judged alone in its own band; the damping cap is the fit's
    (MAX_DAMPING) until a first pole is taken."""
    frf = _frf(30.0)
    Y = frf.H.reshape(1, -1)
    clusters = [Cluster(pole_from(fz * 1.001, z * 1.2), [(n, 0j) for n in range(2, 30, 2)],
                        np.ones(1, complex)) for fz, z, _ in MODES]
    lam, back = _recover_local(F, Y, "accelerance", np.array([], complex), clusters,
                               shape_idx=None, band=(1.0, 1270.0))
    assert back == pytest.approx([m[0] for m in MODES], rel=1e-3)
    assert np.abs(lam) / (2 * math.pi) == pytest.approx([m[0] for m in MODES], rel=1e-3)


def test_noise_alone_still_has_no_mode():
    rng = np.random.default_rng(3)
    Y = rng.standard_normal(F.size) + 1j * rng.standard_normal(F.size)
    frf = FRFSet(F, Y[None, None, :], None, (Channel.from_name("s1:+Z", "acceleration"),),
                 (Channel.from_name("p1:+Z", "force"),))
    with warnings.catch_warnings(), pytest.raises(FitError, match="no stable mode found"):
        warnings.simplefilter("ignore")
        fit_modes(frf)
