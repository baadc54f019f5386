"""Progress bars (issue 11 item 8): on stderr only when it is a terminal, for the long steps —
reading, FRF, the fit's model orders, the jackknife — also for a single file; nothing at all
when stderr is not a terminal."""
from __future__ import annotations

import io
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from helpers import sdof

import modaltool.progress as progress
from modaltool.errors import InputError
from modaltool.io import read_capture, write_capture
from modaltool.measure.synth import simulate

ROOT = Path(__file__).resolve().parent.parent


class FakeTTY(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def at_once(monkeypatch):
    """Bars shown from the first item and redrawn at every item."""
    monkeypatch.setattr(progress, "DELAY_S", 0.0)
    monkeypatch.setattr(progress, "REDRAW_S", 0.0)


def test_a_bar_on_a_terminal(at_once):
    tty = FakeTTY()
    with progress.enabled(stream=tty):
        assert list(progress.each(range(4), "model orders")) == [0, 1, 2, 3]
    text = tty.getvalue()
    assert "\rmodel orders: [#######" in text and " 1/4 0 s" in text and " 4/4 0 s" in text
    last = "model orders: [" + "#" * progress.WIDTH + "] 4/4 0 s"
    # erased at the end: the line is blanked and the cursor back at its start
    *_, drawn, blank, end = text.split("\r")
    assert drawn.rstrip() == last and blank == " " * len(drawn) and end == ""


def test_the_bar_line_and_the_time_left():
    assert progress._line("FRF", 1, 4, 2.0) == "FRF: [" + "#" * 7 + "." * 21 + "] 1/4 2 s, 6 s left"
    assert progress._line("reading", 3, None, 5.0) == "reading: 3 5 s"


@pytest.mark.parametrize("stream", [io.StringIO(), None])
def test_nothing_when_not_a_terminal_or_not_enabled(at_once, stream, capsys):
    if stream is None:  # never switched on: the library is silent
        list(progress.each(range(3), "x"))
    else:
        with progress.enabled(stream=stream):
            list(progress.each(range(3), "x"))
        assert stream.getvalue() == ""
    assert capsys.readouterr().err == ""


def test_quick_steps_stay_silent(monkeypatch):
    monkeypatch.setattr(progress, "DELAY_S", 3600.0)
    tty = FakeTTY()
    with progress.enabled(stream=tty):
        list(progress.each(range(50), "quick"))
    assert tty.getvalue() == ""


def test_steps_inside_a_step_are_counted_by_the_outer_bar(at_once):
    tty = FakeTTY()
    with progress.enabled(stream=tty):
        for _ in progress.each(range(2), "jackknife"):
            list(progress.each(range(3), "FRF"))
    assert "jackknife" in tty.getvalue() and "FRF" not in tty.getvalue()


def test_off_inside_on_and_back(at_once):
    tty = FakeTTY()
    with progress.enabled(stream=tty):
        with progress.enabled(False):
            list(progress.each(range(2), "hidden"))
        list(progress.each(range(2), "shown"))
    assert "hidden" not in tty.getvalue() and "shown" in tty.getvalue()


def test_an_error_inside_a_step_erases_the_bar(at_once):
    tty = FakeTTY()
    with progress.enabled(stream=tty):
        with pytest.raises(InputError):
            for i in progress.each(range(5), "orders"):
                if i == 2:
                    raise InputError("bad")
        assert progress._S.depth == 0 and progress._S.shown == 0
    assert tty.getvalue().endswith(" \r")


def test_a_terminal_that_goes_away_stops_the_bar(at_once):
    class Gone(FakeTTY):
        def write(self, s):
            raise OSError("gone")

    with progress.enabled(stream=Gone()):
        assert list(progress.each(range(3), "x")) == [0, 1, 2]


def test_the_long_steps_report_their_progress(at_once):
    """A single file's FRF, the fit's model orders and the jackknife, and a streamed record's
    reading and hit QA, each name their step."""
    from modaltool.fitting import fit_capture

    cap = simulate(sdof(20.0, 0.03, 2.0), n_hits=4, fs=256.0, noise_response=1e-3, seed=2,
                   pulse_s=0.01)
    tty = FakeTTY()
    with warnings.catch_warnings(), progress.enabled(stream=tty):
        warnings.simplefilter("ignore")
        fit_capture(cap)
    text = tty.getvalue()
    for label in ("hit QA", "FRF: spectra", "fit: model orders", "fit: jackknife"):
        assert f"\r{label}: [" in text, label


def test_a_streamed_record_reports_its_reading(kr16_model, at_once, tmp_path):
    from modaltool.measure.hits import segment

    p = tmp_path / "c.h5"
    write_capture(simulate(kr16_model, n_hits=3, seed=1), p)
    tty = FakeTTY()
    with progress.enabled(stream=tty):
        segment(read_capture(p, stream=True))
    assert "\rreading: force level: [" in tty.getvalue()
    assert "\rreading: triggers: [" in tty.getvalue()


def test_csv_read_in_pieces_is_the_same(kr16_model, monkeypatch, tmp_path, at_once):
    import modaltool.io.csv_text as mcsv

    cap = simulate(kr16_model, n_hits=2, seed=5)
    p = tmp_path / "c.csv"
    write_capture(cap, p)
    whole = read_capture(p)
    monkeypatch.setattr(mcsv, "CSV_ROWS", 1000)
    tty = FakeTTY()
    with progress.enabled(stream=tty):
        pieces = read_capture(p)
    np.testing.assert_array_equal(pieces.force, whole.force)
    np.testing.assert_array_equal(pieces.response, whole.response)
    assert "\rreading: [" in tty.getvalue()
    # a bad cell in a later piece is still found and named
    lines = p.read_text().splitlines()
    k = len(lines) - 10
    lines[k] = lines[k].rsplit(",", 1)[0]
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=f"line {k + 1} has 4 cells but the header has 5"):
        read_capture(p)


def _cli_on_a_pty(args, tty: bool) -> str:
    """stderr of ``modaltool ARGS`` (bars from the first item) on a pseudo-terminal or a pipe."""
    code = ("import sys, modaltool.progress as p; p.DELAY_S = 0.0; p.REDRAW_S = 0.0; "
            "from modaltool.cli import main; main(sys.argv[1:], prog_name='modaltool')")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if not tty:
        r = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        return r.stderr
    import pty

    master, slave = pty.openpty()
    try:
        p = subprocess.Popen([sys.executable, "-c", code, *args], env=env, stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=slave)
        os.close(slave)
        chunks = []
        while True:
            try:
                b = os.read(master, 65536)
            except OSError:  # the child closed its end
                break
            if not b:
                break
            chunks.append(b)
        assert p.wait(timeout=300) == 0
    finally:
        os.close(master)
    return b"".join(chunks).decode("utf-8", "replace")


def _small(tmp_path) -> Path:
    p = tmp_path / "c.h5"
    write_capture(simulate(sdof(20.0, 0.03, 2.0), n_hits=4, fs=256.0, noise_response=1e-3,
                           seed=2, pulse_s=0.01, double_hit=2), p)
    return p


def test_cli_prints_no_bar_when_stderr_is_no_terminal(tmp_path, at_once):
    from click.testing import CliRunner

    from modaltool.cli import main

    r = CliRunner().invoke(main, ["fit", str(_small(tmp_path))])
    assert r.exit_code == 0, r.output
    assert "Warning:" in r.stderr and "\r" not in r.stderr and "[#" not in r.stderr


@pytest.mark.slow
def test_cli_bars_on_a_terminal_only(tmp_path):
    p = _small(tmp_path)
    on = _cli_on_a_pty(["fit", str(p)], tty=True)
    assert "fit: model orders: [" in on and "fit: jackknife: [" in on
    # the warning starts its own line: the bar was erased before it
    head = on.split("Warning:")[0]
    assert head == "" or head.endswith("\r")
    off = _cli_on_a_pty(["fit", str(p)], tty=False)
    assert "[" not in off and "\r" not in off and "Warning:" in off


# ---- issue 28: every step over ~2 s shows, also when it is no loop ------------------------------
class LockedTTY(FakeTTY):
    """A terminal written by two threads (the loop and the ticker)."""

    def __init__(self):
        super().__init__()
        import threading

        self._lock = threading.Lock()

    def write(self, s):
        with self._lock:
            return super().write(s)


@pytest.fixture
def ticking(monkeypatch):
    """Steps shown at once, redrawn by the thread every 10 ms."""
    monkeypatch.setattr(progress, "DELAY_S", 0.0)
    monkeypatch.setattr(progress, "TICK_S", 0.01)


def _wait_for(tty, text, timeout=5.0):
    import time

    end = time.monotonic() + timeout
    while text not in tty.getvalue() and time.monotonic() < end:
        time.sleep(0.01)
    return text in tty.getvalue()


def test_a_step_that_is_no_loop_shows_its_seconds_and_is_erased(ticking):
    tty = LockedTTY()
    with progress.enabled(stream=tty):
        with progress.step("drawing frf.png"):
            assert _wait_for(tty, "\rdrawing frf.png: 0 s")
        after = tty.getvalue()
        assert progress._S.shown == 0 and not progress._S.steps
    # erased when it ends: the line blanked, the cursor at its start; the thread is gone
    assert after.endswith("\r" + " " * len("drawing frf.png: 0 s") + "\r")
    assert progress._S.ticker is None


def test_the_innermost_step_is_named_and_a_loop_inside_a_step_shows_its_bar(ticking):
    tty = LockedTTY()
    with progress.enabled(stream=tty):
        with progress.step("plot frf"):
            with progress.step("drawing x.png"):
                assert _wait_for(tty, "\rdrawing x.png: 0 s")
            for _ in progress.each(range(3), "FRF: spectra"):
                pass
    assert "\rFRF: spectra: [" in tty.getvalue()


def test_a_slow_item_has_its_seconds_redrawn_with_its_name(ticking, monkeypatch):
    """The thread redraws the bar while an item runs (no item ends to draw it)."""
    import time

    monkeypatch.setattr(progress, "TICK_S", 0.05)
    tty = LockedTTY()
    with progress.enabled(stream=tty):
        for name in progress.each(["hits", "frf"], "figures", item_label=str):
            if name == "hits":
                time.sleep(1.2)  # the line's seconds go from 0 to 1 while it runs
    text = tty.getvalue()
    assert "\rfigures (hits): [" + "." * progress.WIDTH + "] 0/2 0 s" in text
    assert "\rfigures (hits): [" + "." * progress.WIDTH + "] 0/2 1 s" in text
    # an item done: the count and the time left, no item named until the next one runs
    assert "\rfigures: [" + "#" * 14 + "." * 14 + "] 1/2 1 s, 1 s left" in text


def test_steps_inside_a_loop_are_counted_by_its_bar(ticking):
    tty = LockedTTY()
    with progress.enabled(stream=tty):
        for _ in progress.each(range(2), "figures"):
            with progress.step("drawing x.png"):
                pass
    assert "figures" in tty.getvalue() and "drawing" not in tty.getvalue()


def test_a_short_step_shows_once_the_command_has_run_the_delay(monkeypatch):
    """Under DELAY_S a step is silent at the start of the block; after DELAY_S of the block a
    step of SHOW_S or more shows at once, a shorter one stays silent."""
    import time

    monkeypatch.setattr(progress, "DELAY_S", 0.3)
    monkeypatch.setattr(progress, "SHOW_S", 0.1)
    monkeypatch.setattr(progress, "TICK_S", 0.01)
    tty = LockedTTY()
    with progress.enabled(stream=tty):
        with progress.step("early"):  # 0.15 s, at the start: under DELAY_S
            time.sleep(0.15)
        time.sleep(0.2)
        with progress.step("blink"):  # after DELAY_S, but under SHOW_S
            pass
        with progress.step("late"):
            assert _wait_for(tty, "\rlate: 0 s")
    assert "early" not in tty.getvalue() and "blink" not in tty.getvalue()
    assert progress._due(0.0, 1.0) is True  # DELAY_S = 0.3 s


def test_text_written_while_suspended_is_never_crossed_by_the_bar(ticking):
    import time

    tty = LockedTTY()
    with progress.enabled(stream=tty):
        with progress.step("drawing"):
            assert _wait_for(tty, "drawing: 0 s")
            with progress.suspended():
                tty.write("Warning: x\n")
                time.sleep(0.1)  # ten ticks: none draws while the text is written
                assert tty.getvalue().endswith("\rWarning: x\n")
            assert _wait_for(tty, "Warning: x\n\rdrawing: 0 s")


def _long_capture(tmp_path, fs="8192", hits="20") -> Path:
    """A capture made as a user would, by ``modaltool simulate`` of the sample model."""
    p = tmp_path / "long.h5"
    r = subprocess.run([sys.executable, "-m", "modaltool", "simulate",
                        str(ROOT / "sample_data" / "kr16_model.yaml"), "-o", str(p), "--fs", fs,
                        "--hits", hits, "--frame", "5", "--noise-response", "0.01"],
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return p


def _fit_plot_and_files(tmp_path):
    """What fit --plot and a batch do, in this process."""
    from modaltool.jobs.batch import run_many
    from modaltool.jobs.fit import fit_job

    p = _small(tmp_path)
    fit_job(p, plot_dir=tmp_path / "figs")
    assert [o.error for o in run_many(fit_job, [p, p], progress=True)] == [None, None]


def test_the_figures_of_fit_plot_and_the_files_of_a_batch_are_counted(tmp_path, ticking):
    tty = LockedTTY()
    with warnings.catch_warnings(), progress.enabled(stream=tty):
        warnings.simplefilter("ignore")
        _fit_plot_and_files(tmp_path)
    text = tty.getvalue()
    for name in ("hits", "frf", "stabilisation", "fit"):
        assert f"\rfigures ({name}): [" in text, name
    assert "\rfiles: [" + "#" * progress.WIDTH + "] 2/2" in text
    assert "fit: model orders" not in text.split("\rfiles: [")[1]  # the files' bar counts it


@pytest.mark.slow
def test_cli_bars_of_the_figures_of_fit_plot_and_of_a_plot(tmp_path):
    """fit --plot counts its figures, a plot command names its drawing, a batch its files
    (bars from the first item: DELAY_S 0 in the child)."""
    p = _small(tmp_path)
    on = _cli_on_a_pty(["fit", str(p), "--plot", str(tmp_path / "figs")], tty=True)
    for name in ("hits", "frf", "stabilisation", "fit"):
        assert f"\rfigures ({name}): [" in on, name
    on = _cli_on_a_pty(["plot", "frf", str(p), "-o", str(tmp_path / "f.png")], tty=True)
    assert "\rplotting frf: " in on and "\rdrawing f.png: " in on
    q = tmp_path / "d.h5"
    q.write_bytes(p.read_bytes())
    on = _cli_on_a_pty(["fit", str(p), str(q)], tty=True)
    assert "\rfiles: [" + "#" * progress.WIDTH + "] 2/2" in on
    assert "fit: model orders" not in on  # the files' bar counts what is inside
    off = _cli_on_a_pty(["fit", str(p), "--plot", str(tmp_path / "figs2")], tty=False)
    assert "\r" not in off and "[" not in off


@pytest.mark.slow
def test_cli_fit_plot_of_a_long_capture_shows_progress_on_a_terminal_only(tmp_path):
    """The issue's case: ``fit --plot`` of a long capture (40 hits at 8192 Hz, 52 MB) runs
    over DELAY_S (the real one: the child is not patched; about 6 s for 20 hits on a quiet
    2-core machine, so the capture is twice that); on a terminal its steps show, the figures
    among them; on a pipe nothing does."""
    p = _long_capture(tmp_path, hits="40")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    args = [sys.executable, "-m", "modaltool", "fit", str(p), "--plot", str(tmp_path / "figs")]
    import pty
    import time

    master, slave = pty.openpty()
    t0 = time.monotonic()
    try:
        child = subprocess.Popen(args, env=env, stdin=subprocess.DEVNULL,
                                 stdout=subprocess.DEVNULL, stderr=slave)
        os.close(slave)
        chunks = []
        while True:
            try:
                b = os.read(master, 65536)
            except OSError:
                break
            if not b:
                break
            chunks.append(b)
        assert child.wait(timeout=600) == 0
    finally:
        os.close(master)
    took = time.monotonic() - t0
    on = b"".join(chunks).decode("utf-8", "replace")
    # (a run shorter than DELAY_S would show nothing: the message says how long it took)
    assert "\rfigures (" in on, f"no progress shown in a run of {took:.1f} s"
    off = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)
    assert off.returncode == 0, off.stderr
    assert "\r" not in off.stderr and "[" not in off.stderr
