"""merge_inputs: one name per FRF set, else one clear line (the names are zipped with the sets)."""
import numpy as np
import pytest

from modaltool.errors import InputError
from modaltool.measure.frf import merge_inputs
from modaltool.model.capture import Channel
from modaltool.model.frfset import FRFSet


def _set(point):
    f = np.linspace(0.0, 100.0, 11)
    H = np.ones((1, 1, f.size), complex)
    return FRFSet(frequency=f, H=H, coherence=None, outputs=(Channel.from_name("p2:+Z", "acceleration"),),
                  inputs=(Channel("", point, "+Z", "force"),), quantity="accelerance")


@pytest.mark.parametrize("names", [["a"], ["a", "b", "c"]])
def test_merge_refuses_names_not_one_per_set(names):
    with pytest.raises(InputError) as exc:
        merge_inputs([_set("p1"), _set("p3")], names=names)
    assert exc.value.what == f"{len(names)} names for 2 FRF sets"
    assert exc.value.hint == "give one name per set, or none"


def test_merge_takes_one_name_per_set():
    m = merge_inputs([_set("p1"), _set("p3")], names=["a", "b"])
    assert [s["name"] for s in m.meta["sources"]] == ["a", "b"]
    assert [c.name for c in m.inputs] == ["p1:+Z", "p3:+Z"]


# ---- one point hit along several directions: one reference per direction (issue 23) --------

TRIAX = ("tcp:+X", "tcp:+Y", "tcp:+Z")


def _triax_set(direction, name="hammer", point="tcp", value=1.0):
    """One input (a force channel called ``name``, as a DAQ names it in every file) at
    ``point`` along ``direction``, three outputs at the TCP."""
    f = np.linspace(0.0, 100.0, 11)
    H = np.full((3, 1, f.size), value, complex)
    return FRFSet(frequency=f, H=H, coherence=None,
                  outputs=tuple(Channel.from_name(n, "acceleration") for n in TRIAX),
                  inputs=(Channel(name, point, direction, "force"),), quantity="accelerance")


def test_one_point_two_directions_are_named_by_direction():
    from modaltool.model.modal import driving_point_weights

    m = merge_inputs([_triax_set("+X", value=1.0), _triax_set("+Y", value=2.0)],
                     names=["hx.h5", "hy.h5"])
    assert [c.name for c in m.inputs] == ["tcp:+X", "tcp:+Y"]
    assert [c.point for c in m.inputs] == ["tcp", "tcp"]
    assert m.inputs[1].direction == (0.0, 1.0, 0.0) and m.inputs[1].quantity == "force"
    np.testing.assert_array_equal(m.H[:, 1], 2.0)
    # each reference's driving point is the output along it
    np.testing.assert_array_equal(driving_point_weights(m.outputs, m.inputs, 0), [1, 0, 0])
    np.testing.assert_array_equal(driving_point_weights(m.outputs, m.inputs, 1), [0, 1, 0])


def test_oblique_direction_is_named_by_its_vector():
    c = 1 / np.sqrt(2)
    m = merge_inputs([_triax_set("-Z"), _triax_set((c, c, 0.0))], names=["a", "b"])
    assert [c.name for c in m.inputs] == ["tcp:-Z", "tcp:[0.707107, 0.707107, 0]"]


def test_different_points_keep_their_names():
    m = merge_inputs([_triax_set("+X", name="hammer_a", point="p1"),
                      _triax_set("+X", name="hammer_b", point="p2")], names=["a", "b"])
    assert [c.name for c in m.inputs] == ["hammer_a", "hammer_b"]


def test_different_points_with_one_force_name_are_named_by_point():
    m = merge_inputs([_triax_set("+Z", point="p1"), _triax_set("+Z", point="p3")],
                     names=["a", "b"])
    assert [c.name for c in m.inputs] == ["p1:+Z", "p3:+Z"]


@pytest.mark.parametrize("names, what", [(["hx.h5", "hx2.h5"], "hammer point tcp:+X is also in hx.h5"),
                                         (["hx.h5", "hx.h5"], "hammer point tcp:+X is twice")])
def test_same_point_and_direction_twice_is_refused(names, what):
    with pytest.raises(InputError) as exc:
        merge_inputs([_triax_set("+X"), _triax_set("+X", name="other")], names=names)
    assert exc.value.what == what and exc.value.file == names[1]
    assert "each hammer point and direction once" in exc.value.hint


def test_a_name_taken_after_renaming_is_refused():
    # a force channel at p1 called "tcp:+Y", and the TCP hit along +X and +Y
    with pytest.raises(InputError) as exc:
        merge_inputs([_triax_set("+Z", name="tcp:+Y", point="p1"), _triax_set("+X"),
                      _triax_set("+Y")], names=["a", "b", "c"])
    assert exc.value.what == "two hammer points are both named tcp:+Y"
    assert exc.value.file == "c"


def test_cli_refuses_one_point_and_direction_twice_in_one_line(tmp_path):
    from click.testing import CliRunner

    from modaltool.cli import main
    from modaltool.io import write_frf

    a, b, out = tmp_path / "a.frf.h5", tmp_path / "b.frf.h5", tmp_path / "m.frf.h5"
    write_frf(_triax_set("+X"), a)
    write_frf(_triax_set("+X"), b)
    r = CliRunner().invoke(main, ["frf", str(a), str(b), "--merge", "-o", str(out)])
    assert r.exit_code == 2 and not out.exists()
    lines = (r.stderr if r.stderr_bytes is not None else r.output).strip().splitlines()
    assert lines == [f"Error: {b}: hammer point tcp:+X is also in {a} (give each hammer point "
                     "and direction once; repeat hits in one capture to average them)"]
