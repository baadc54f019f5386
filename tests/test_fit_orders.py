"""The default model orders: extended when the top of the stabilisation diagram is still
converging (issue 22), left alone when it has converged."""
from __future__ import annotations

import numpy as np
import pytest

from modaltool.fitting import orders as O
from modaltool.fitting.stabilisation import Cluster, StabilisationDiagram
from modaltool.measure.frf import FRFSet
from modaltool.model.capture import Channel

F = np.arange(0.125, 200.0, 0.125)
BAND = (1.0, 199.0)


def eighteen_modes(seed=1):
    """Accelerance of 18 modes 10-190 Hz (ζ 0.5 %, random real shapes over 3 outputs) with
    complex noise 1 % of each FRF's RMS: pLSCF needs about order 50 to converge on them all."""
    rng = np.random.default_rng(seed)
    fr = np.linspace(10.0, 190.0, 18)
    z = 0.005
    lam = -z * 2 * np.pi * fr + 2j * np.pi * fr * np.sqrt(1 - z * z)
    phi = rng.standard_normal((3, fr.size))
    s = 2j * np.pi * F
    H = sum(phi[:, k, None] * (1 / (s - lam[k]) + 1 / (s - lam[k].conj()))[None]
            for k in range(fr.size)) * (s ** 2)[None]
    rms = np.sqrt(np.mean(np.abs(H) ** 2, axis=1, keepdims=True))
    H = H + rms * 1e-2 * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
    return fr, H


def found(fr, clusters, rel=0.005):
    got = np.array([c.frequency_hz for c in clusters])
    return sum(1 for x in fr if got.size and np.min(np.abs(got - x)) / x < rel)


class TestBandDiagram:
    def test_stopping_short_is_extended_and_finds_the_modes(self):
        fr, H = eighteen_modes()
        d0, cl0 = O.band_diagram("lscf", F, H, list(range(2, 45, 2)), BAND)
        assert d0.orders[-1] == 44 and found(fr, cl0) < 6  # the modes have begun to converge
        assert O.still_converging(d0, cl0, F, H)
        d, cl = O.band_diagram("lscf", F, H, list(range(2, 45, 2)), BAND, extend_to=160)
        assert d.orders == list(range(2, 89, 2))  # doubled, once
        assert found(fr, cl) == 18
        # the orders added are those a fit to order 88 has: the same poles
        full, _ = O.band_diagram("lscf", F, H, list(range(2, 89, 2)), BAND)
        for a, b in zip(d.poles, full.poles, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-9)

    def test_converged_diagram_keeps_its_orders(self):
        fr, H = eighteen_modes()
        d, cl = O.band_diagram("lscf", F, H, list(range(2, 61, 2)), BAND, extend_to=160)
        assert d.orders == list(range(2, 61, 2))
        assert found(fr, cl) == 18
        assert not O.still_converging(d, cl, F, H)

    def test_never_past_the_cap(self):
        fr, H = eighteen_modes()
        d, _ = O.band_diagram("lscf", F, H, list(range(2, 45, 2)), BAND, extend_to=60)
        assert d.orders[-1] == 60


def diagram(statuses, lam=-0.01 * 2 * np.pi * 50 + 2j * np.pi * 50, residue=1.0):
    n = len(statuses)
    return StabilisationDiagram(list(range(2, 2 * n + 1, 2)), [np.array([lam])] * n,
                                [np.full((1, 1), residue, complex)] * n,
                                [[s] for s in statuses], {}, (1.0, 100.0))


class TestTracks:
    lam = -0.01 * 2 * np.pi * 50 + 2j * np.pi * 50
    Y = (1 / (2j * np.pi * F - lam))[None, :]  # a mode of unit residue: peak 1/σ

    def test_a_strong_pole_stable_at_the_top_is_a_track(self):
        d = diagram(["o"] * 16 + ["d", "s", "v", "s"])
        f0 = abs(self.lam) / (2 * np.pi)
        assert O.unconverged_tracks(d, [], F, self.Y) == [pytest.approx(f0, rel=1e-12)]

    def test_frequency_alone_is_not_enough(self):
        d = diagram(["o"] * 16 + ["f"] * 4)
        assert O.unconverged_tracks(d, [], F, self.Y) == []

    def test_a_weak_pole_is_noise(self):
        # peak ‖R‖/σ a quarter of the data's: under TRACK_STRENGTH
        d = diagram(["o"] * 16 + ["s"] * 4, residue=0.25)
        assert O.unconverged_tracks(d, [], F, self.Y) == []
        d = diagram(["o"] * 16 + ["s"] * 4, residue=0.35)
        assert len(O.unconverged_tracks(d, [], F, self.Y)) == 1

    def test_a_cluster_there_covers_it(self):
        d = diagram(["o"] * 16 + ["s"] * 4)
        c = Cluster(self.lam * (1 + 0.002), [(2, self.lam)])
        assert O.unconverged_tracks(d, [c], F, self.Y) == []

    def test_settled_clusters_are_not_extended_for_one_track(self):
        # one late cluster in five: under LATE_SHARE, though a strong track is at the top
        d = diagram(["o"] * 16 + ["s"] * 4)
        early = [Cluster(-1 + 2j * np.pi * f0, [(4, 0j)]) for f0 in (10.0, 20.0, 30.0, 70.0)]
        late = [Cluster(-1 + 2j * np.pi * 80.0, [(36, 0j)])]
        assert not O.still_converging(d, early + late, F, self.Y)
        assert O.still_converging(d, early[:2] + late, F, self.Y)


def test_scalar_order_of_matrix_orders():
    from modaltool.fitting.references import matrix_orders

    for mo, n_ref in [(40, 3), (60, 2), (100, 3), (76, 6)]:
        top = matrix_orders([mo], n_ref)[-1]
        back = O.scalar_order(top, n_ref)
        assert back % 2 == 0 and matrix_orders([back], n_ref)[-1] >= top
    assert O.scalar_order(60, 1) == 60 and O.scalar_order(500, 3) == O.ORDER_CAP


class TestFitModes:
    """End to end: the provenance records the orders the diagram holds."""

    def frfs(self):
        _, H = eighteen_modes()
        outs = tuple(Channel.from_name(f"p{i}:+X", "acceleration") for i in range(1, 4))
        ins = (Channel.from_name("p0:+X", "force"),)
        return FRFSet(F, H[:, None, :], None, outs, ins)

    @pytest.mark.filterwarnings("ignore::modaltool.errors.DataQualityWarning")
    def test_a_peak_count_that_stops_short_is_extended(self, monkeypatch):
        from modaltool.fitting import core

        monkeypatch.setattr(core, "default_max_order", lambda f, Y: 44)
        model = core.fit_modes(self.frfs())
        assert model.meta["fit"]["max_order"] == 88
        assert model.meta["fit"]["orders"] == [2, 88]
        assert model.meta["stabilisation"]["orders"][-1] == 88
        fr = np.linspace(10.0, 190.0, 18)
        got = np.array([m.frequency_hz for m in model.modes])
        assert all(np.min(np.abs(got - x)) / x < 0.005 for x in fr)

    @pytest.mark.filterwarnings("ignore::modaltool.errors.DataQualityWarning")
    def test_a_converged_diagram_keeps_the_default(self):
        from modaltool.fitting.core import fit_modes

        frf = self.frfs()
        model = fit_modes(frf)
        acc = frf.to("accelerance")
        sel = (acc.frequency >= model.band[0]) & (acc.frequency <= model.band[1])
        mo = O.default_max_order(acc.frequency[sel], acc.H[..., sel].reshape(3, -1))
        assert model.meta["fit"]["max_order"] == mo
        assert model.meta["stabilisation"]["orders"][-1] == mo


def test_doctests():
    import doctest

    assert doctest.testmod(O).failed == 0
