"""The pole refinement keeps a pole at the peak it started from (fitting/refine.py): a weak
start on a stretch with no peak of its own must not slide to the next mode's peak, where it
would model what that mode's pole already does and leave its own peak unexplained."""
from __future__ import annotations

import math

import numpy as np

from modaltool.fitting.refine import WANDER, WANDER_LINES, refine, wandered
from modaltool.model.modal import pole_from


def _accelerance(f, poles, residues):
    s = 2j * math.pi * f
    rec = sum(r / (s - p) + np.conj(r) / (s - np.conj(p)) for p, r in zip(poles, residues, strict=True))
    return (s ** 2 * rec)[None, :]


def test_wandered_by_hand():
    f = np.arange(0.0, 400.0, 0.5)  # 0.5 Hz lines
    start = np.array([pole_from(200.0, 0.01)])  # ζf = 2 Hz
    # 3.9 Hz: under two half-power half-widths (4 Hz): not wandered
    assert not wandered(f, start, np.array([pole_from(203.9, 0.01)]), "accelerance")[0]
    # 4.2 Hz: over 2 ζf and over 3 lines: wandered
    assert wandered(f, start, np.array([pole_from(204.2, 0.01)]), "accelerance")[0]
    # a lightly damped pole (ζf = 0.02 Hz) moving 1.4 Hz: 70 ζf but under 3 lines (1.5 Hz)
    light = np.array([pole_from(200.0, 0.0001)])
    assert not wandered(f, light, np.array([pole_from(201.4, 0.0001)]), "accelerance")[0]
    assert wandered(f, light, np.array([pole_from(201.6, 0.0001)]), "accelerance")[0]
    assert (WANDER, WANDER_LINES) == (2.0, 3.0)


def test_refine_keeps_a_wandered_pole_where_it_started(monkeypatch):
    """The refinement's answer for each pole goes through :func:`wandered`: a pole carried
    145 Hz away (as the 1602 Hz pole of a real spruce plate was, to its 1457 Hz bump) is kept at
    its start; one moved within its peak takes the refined value."""
    import modaltool.fitting.refine as refine_mod

    f = np.arange(50.0, 250.0, 0.5)
    start = np.array([pole_from(100.0, 0.01), pole_from(160.0, 0.015)])
    moved = np.array([pole_from(100.4, 0.011), pole_from(120.0, 0.015)])  # 0.4 ζf; 17 ζf and 80 lines
    monkeypatch.setattr(refine_mod, "refine_poles", lambda *a, **k: moved.copy())
    Y = _accelerance(f, start, [-1j * 1e-3, -1j * 1e-4])
    new, _ = refine(f, Y, "accelerance", start)
    assert new[0] == moved[0]
    assert new[1] == start[1]


def test_where_a_wandered_pole_went_is_an_arrival_when_no_pole_is_there(monkeypatch):
    """The pole at 160 Hz carried to 120 Hz stays at 160 Hz; 120 Hz, 20 % from every pole, is
    an arrival (a peak the start poles did not model: a harmonic's line, on an output-only
    record). Carried to 100.6 Hz instead, within 1 % of the 100 Hz pole, it is none."""
    import modaltool.fitting.refine as refine_mod
    from modaltool.fitting.refine import refine_arrivals

    f = np.arange(50.0, 250.0, 0.5)
    start = np.array([pole_from(100.0, 0.01), pole_from(160.0, 0.015)])
    Y = _accelerance(f, start, [-1j * 1e-3, -1j * 1e-4])
    for to, arrives in ((120.0, True), (100.6, False)):
        moved = np.array([pole_from(100.0, 0.01), pole_from(to, 0.015)])
        monkeypatch.setattr(refine_mod, "refine_poles", lambda *a, m=moved, **k: m.copy())
        kept, _, arrivals = refine_arrivals(f, Y, "accelerance", start)
        assert kept[1] == start[1]
        assert (arrivals.tolist() == [moved[1]]) if arrives else arrivals.size == 0
