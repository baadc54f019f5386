"""Is a force pulse one impact? The two checks of a hit's force that a band-limited pulse (one
an analyser's anti-alias filter has shaped) would otherwise fail: a second pulse after it that
is the filter's ringing, and a pulse of one sample.

An analyser's anti-alias filter is linear-phase: a force pulse shorter than a few samples comes
out as the filter's impulse response, which rings, alternating in sign and decaying within a few
samples, alike before and after the peak. A second impact (a double hit) comes after the force
has returned to its baseline, and nothing like it comes before the pulse. A pulse of one sample
is an impact sampled coarsely when it rings as a band-limited pulse does and the structure
answers it (the responses rise clearly above what they did just before it); a one-sample spike
with no ringing around it (a digital glitch), or that no response answers, is not an impact.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["SecondPulse", "second_pulse", "rings", "responses_answer", "undersampled_note",
           "RING_SAMPLES", "RING_RATIO", "RING_AROUND", "RING_MIN", "ANSWER_SAMPLES",
           "ANSWER_FACTOR", "ANSWER_NOISE", "ANTI_ALIAS_FRACTION"]

#: samples after the pulse within which a band-limited pulse's ringing may stand above the
#: double-hit level (an anti-alias filter rings for a few samples each side of a pulse)
RING_SAMPLES = 8
#: a sample within :data:`RING_SAMPLES` after the pulse that is at most this many times the
#: largest force at the mirrored lag before the pulse (± 1 sample) is the filter's ringing
RING_RATIO = 2.0
#: samples each side of a one-sample pulse where a band-limited pulse rings
RING_AROUND = 3
#: the ringing of a one-sample pulse must exceed this fraction of its peak and
#: :data:`ANSWER_NOISE` noise levels
RING_MIN = 0.005
#: samples before and after a one-sample pulse over which the responses must answer it
ANSWER_SAMPLES = 8
#: a response answers a pulse when its largest excursion after the pulse exceeds this many
#: times the larger of its largest excursion before (the sample just before left out: the
#: response's own filter rings there) and :data:`ANSWER_NOISE` noise levels
ANSWER_FACTOR = 4.0
ANSWER_NOISE = 5.0
#: an anti-alias filter's passband edge as a fraction of the sample rate (analysers: 0.39–0.45)
ANTI_ALIAS_FRACTION = 0.4


class SecondPulse(NamedTuple):
    """The largest sample after a hit's main pulse that its ringing does not explain.

    Attributes
    ----------
    index : int
        Its sample in the hit's frame.
    value : float
        The force there, in the pulses' polarity, N.
    """

    index: int  # type: ignore[assignment]  # a field named like tuple.index (the field wins)
    value: float


def second_pulse(force, i0: int, i1: int, level: float, pol: float = 1.0) -> SecondPulse | None:
    """The second pulse of a hit: the largest sample above ``level`` after the main pulse that
    is not the ringing of a band-limited pulse, or None.

    The search starts half the pulse's width after its last sample ``i1`` (the force is then
    back under 5 % of the peak, its baseline). Within :data:`RING_SAMPLES` of ``i1`` a sample at
    lag ``L = j − i1`` is ringing when it is at most :data:`RING_RATIO` times the largest
    ``|force|`` at ``i0 − L − 1 … i0 − L + 1`` (the mirrored lag before the first sample
    ``i0``; nothing there, as in a frame with no pretrigger, explains nothing).

    Parameters
    ----------
    force : array_like, shape (n,)
        One hit's force, N.
    i0, i1 : int
        First and last sample of the main pulse.
    level : float
        Smallest second pulse that counts, N (in the pulses' polarity).
    pol : float
        +1, or −1 when the pulses are negative.

    Returns
    -------
    SecondPulse or None
    """
    g = pol * np.asarray(force, float)
    n = g.size
    width = max(i1 - i0 + 1, 1)
    a1 = i1 + 1 + width // 2
    if a1 >= n:
        return None
    head_end = min(n, max(a1, i1 + 1 + RING_SAMPLES))
    best = None
    for j in range(a1, head_end):
        if g[j] <= level or (best is not None and g[j] <= best.value):
            continue
        m = i0 - (j - i1)
        lo, hi = max(m - 1, 0), min(m + 2, i0)
        mirror = float(np.max(np.abs(g[lo:hi]))) if hi > lo else 0.0
        if g[j] > RING_RATIO * mirror:
            best = SecondPulse(j, float(g[j]))
    if head_end < n:
        j = head_end + int(np.argmax(g[head_end:]))
        if g[j] > level and (best is None or g[j] > best.value):
            best = SecondPulse(j, float(g[j]))
    return best


def rings(force, ip: int, noise: float) -> bool:
    """True when the force rings around a one-sample pulse at ``ip`` as a band-limited pulse
    does: the largest ``|force|`` of the :data:`RING_AROUND` samples each side exceeds
    :data:`RING_MIN` times the peak and :data:`ANSWER_NOISE` times the noise level ``noise``
    (N). A digital glitch has only noise around it.
    """
    g = np.asarray(force, float)
    around = np.r_[g[max(0, ip - RING_AROUND):ip], g[ip + 1:ip + 1 + RING_AROUND]]
    if around.size == 0:
        return False
    top = float(np.max(np.abs(around)))
    return top > max(RING_MIN * abs(float(g[ip])), ANSWER_NOISE * noise)


def responses_answer(response, i0: int, i1: int, noise) -> bool:
    """True when a response channel answers the pulse at ``i0 … i1``: its largest ``|r|`` over
    the pulse and :data:`ANSWER_SAMPLES` after it exceeds :data:`ANSWER_FACTOR` times the larger
    of its largest ``|r|`` over the :data:`ANSWER_SAMPLES` before ``i0 − 1`` and
    :data:`ANSWER_NOISE` times its noise level. False when there is no sample before the pulse
    to compare with.

    Parameters
    ----------
    response : array_like, shape (n_ch, n)
        The hit's responses (SI).
    i0, i1 : int
        First and last sample of the force pulse.
    noise : array_like, shape (n_ch,)
        Each channel's noise level (SI).
    """
    r = np.asarray(response, float)
    before = r[:, max(0, i0 - 1 - ANSWER_SAMPLES): max(i0 - 1, 0)]
    if before.shape[1] == 0:
        return False
    after = r[:, i0: i1 + 1 + ANSWER_SAMPLES]
    ref = np.maximum(np.abs(before).max(axis=1), ANSWER_NOISE * np.asarray(noise, float))
    return bool(np.any(np.abs(after).max(axis=1) > ANSWER_FACTOR * ref))


def undersampled_note(fs: float) -> str:
    """What a hit whose force pulse spans one sample at ``fs`` (Hz) says: an impact shorter
    than the sampling resolves, whose spectrum the record shows flat to the anti-alias band."""
    return (f"the pulse spans 1 sample ({1e3 / fs:.3g} ms): the force spectrum is flat only to "
            f"about {ANTI_ALIAS_FRACTION * fs:.0f} Hz (the anti-alias filter's band) and the "
            "peak force is not resolved; a higher sample rate would resolve it")
