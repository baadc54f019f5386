"""The simulated two-direction TCP test (issue 23): `simulate --hit`, two captures merged into
the references tcp:+X and tcp:+Y, their FRFs against the model's closed form."""
import numpy as np
import pytest
from click.testing import CliRunner

from modaltool.cli import main
from modaltool.errors import InputError
from modaltool.io import read_capture, read_frf
from modaltool.io.report import read_report
from modaltool.measure.synth import hit_model, simulate
from modaltool.model.capture import Channel
from modaltool.model.modal import ModalModel, Mode, synthesize
from two_direction import MODEL, make_two_direction_set

TRIAX = ("tcp:+X", "tcp:+Y", "tcp:+Z")


@pytest.fixture(scope="module")
def xy(tmp_path_factory):
    return make_two_direction_set(tmp_path_factory.mktemp("xy"))


def closed_form(frequency_hz):
    """Accelerance H[3, 2, f] of the model hit at the TCP along +X and along +Y."""
    model = read_report(MODEL)
    refs = (Channel("", "tcp", "+X", "force"), Channel("", "tcp", "+Y", "force"))
    return synthesize(model.with_(inputs=refs), frequency_hz)


def test_model_is_the_issue_case():
    model = read_report(MODEL)
    assert model.frequencies_hz.tolist() == [12.0, 20.0, 20.1, 47.0]
    assert model.damping_ratios.tolist() == [0.015] * 4
    shapes = np.array([m.shape for m in model.modes]).real
    np.testing.assert_array_equal(shapes[1], [0.3, 0, 0])  # 20.0 Hz along +X
    np.testing.assert_array_equal(shapes[2], [0, 0.3, 0])  # 20.1 Hz along +Y


def test_captures_are_hit_along_x_and_y(xy):
    hx, hy = read_capture(xy["hx"]), read_capture(xy["hy"])
    assert hx.force_channel.name == "tcp:+X" and hy.force_channel.name == "tcp:+Y"
    assert hy.force_channel.direction == (0.0, 1.0, 0.0)
    assert [c.name for c in hy.response_channels] == list(TRIAX)


def test_merged_set_has_one_reference_per_direction(xy):
    m = read_frf(xy["merged"])
    assert [c.name for c in m.inputs] == ["tcp:+X", "tcp:+Y"]
    assert [(c.point, c.direction) for c in m.inputs] == [("tcp", (1.0, 0.0, 0.0)),
                                                          ("tcp", (0.0, 1.0, 0.0))]
    assert [c.name for c in m.outputs] == list(TRIAX)
    assert m.H.shape == (3, 2, m.frequency.size)


def test_merged_frfs_match_the_closed_form_near_20_hz(xy):
    m = read_frf(xy["merged"])
    band = (m.frequency >= 18.0) & (m.frequency <= 22.0)
    H, Ht = m.H[:, :, band], closed_form(m.frequency[band])
    # noiseless hits on frames long enough to decay: within 1e-4 of each FRF's peak in the band
    # (measured ~3e-5, the ring-down cut at 1e-4 of its start)
    err = np.abs(H - Ht).max(axis=-1) / np.abs(Ht).max(axis=-1)
    assert err.max() < 1e-4
    # the pair is separated by the references: X at 20.0 Hz only along +X, Y at 20.1 only +Y
    f = m.frequency[band]
    assert f[np.argmax(np.abs(H[0, 0]))] == pytest.approx(20.0, abs=0.15)
    assert f[np.argmax(np.abs(H[1, 1]))] == pytest.approx(20.1, abs=0.15)


def test_cli_simulate_hit(tmp_path):
    out = tmp_path / "hy.h5"
    r = CliRunner().invoke(main, ["simulate", str(MODEL), "--hit", "tcp:+Y", "--hits", "2",
                                  "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "force tcp:+Y" in r.output
    assert read_capture(out).meta["force_direction"] == [0.0, 1.0, 0.0]


@pytest.mark.parametrize("args, what", [
    (["--hit", "tcp"], "`hit` 'tcp': channel name 'tcp' is not point:direction"),
    (["--hit", "p9:+Y"], "mode at 12 Hz: the shape has no value at p9:+Y"),
])
def test_cli_simulate_refuses_a_bad_hit_in_one_line(tmp_path, args, what):
    out = tmp_path / "h.h5"
    r = CliRunner().invoke(main, ["simulate", str(MODEL), *args, "-o", str(out)])
    assert r.exit_code == 2 and not out.exists()
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and what in lines[0] and str(MODEL) in lines[0]


def test_cli_simulate_hit_is_not_for_ringdown(tmp_path):
    r = CliRunner().invoke(main, ["simulate", str(MODEL), "--ringdown", "--hit", "tcp:+Y",
                                  "-o", str(tmp_path / "r.h5")])
    assert r.exit_code == 2 and "--ringdown has no hammer" in r.stderr


def _residue_model(lower=None):
    """Two inputs (tcp +X, +Y), one output, residues only (one mode at 10 Hz)."""
    out = (Channel.from_name("tcp:+X", "acceleration"),)
    ins = (Channel("", "tcp", "+X", "force"), Channel("", "tcp", "+Y", "force"))
    return ModalModel([Mode(10.0, 0.02, residues=[[1e-3j, 2e-3j]])], out, ins,
                      lower_residual=lower)


def test_hit_at_an_input_keeps_its_residues():
    m = _residue_model(lower=[[1.0, 2.0]])
    h = hit_model(m, "tcp:+Y")
    assert [c.name for c in h.inputs] == ["tcp:+Y"]
    np.testing.assert_array_equal(h.modes[0].residues, [[2e-3j]])
    np.testing.assert_array_equal(h.lower_residual, [[2.0]])
    f = np.array([5.0, 10.0, 15.0])
    np.testing.assert_allclose(synthesize(h, f)[:, 0], synthesize(m, f)[:, 1], rtol=1e-15)
    assert hit_model(m, None) is m


def test_hit_at_an_input_of_a_roving_model():
    # roving: shapes over the 2 hammer points, one sensor at p1: R = φ_p1 φ_k / (2j ω_d)
    out = (Channel.from_name("p1:+Z", "acceleration"),)
    ins = (Channel("", "p1", "+Z", "force"), Channel("", "p2", "+Z", "force"))
    m = ModalModel([Mode(10.0, 0.02, shape=[0.2, -0.5])], out, ins)
    h = hit_model(m, "p2:+Z")
    wd = m.modes[0].omega_d
    np.testing.assert_allclose(h.modes[0].residues, [[0.2 * -0.5 / (2j * wd)]], rtol=1e-15)
    with pytest.raises(InputError, match="cannot hit p3:\\+Z: the model is known only for its "
                                         "inputs \\(p1:\\+Z, p2:\\+Z\\)"):
        hit_model(m, "p3:+Z")


def test_hit_elsewhere_needs_shapes():
    with pytest.raises(InputError) as exc:
        simulate(_residue_model(), hit="tcp:+Z")
    assert exc.value.what == "cannot hit tcp:+Z: the model is known only for its inputs " \
                             "(tcp:+X, tcp:+Y)"
    assert "give mode shapes" in exc.value.hint


def test_oblique_hit_projects_the_shape():
    # one mode with shape (0.3, 0.4, 0) hit along (0.6, 0.8, 0): φ_in = 0.18 + 0.32 = 0.5
    out = tuple(Channel.from_name(n, "acceleration") for n in TRIAX)
    m = ModalModel([Mode(10.0, 0.02, shape=[0.3, 0.4, 0.0])], out,
                   (Channel("", "tcp", "+X", "force"),))
    h = hit_model(m, "tcp:[0.6, 0.8, 0]")
    wd = m.modes[0].omega_d
    np.testing.assert_allclose(h.residue_matrix()[0, :, 0],
                               np.array([0.3, 0.4, 0.0]) * 0.5 / (2j * wd), rtol=1e-14)
    assert h.inputs[0].name == "tcp:[0.6, 0.8, 0]"
