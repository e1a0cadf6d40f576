"""Compiled (numba) kernels: the finger angle bins that one point blocks, as bit sets.

Geometry, in a contact's axis plane (through the tip centre, parallel to the tangent plane):
a point at in-plane offset ``(x, y)`` from the tip centre (``rho = |(x, y)|``, azimuth
``alpha``) is within ``R'`` (``rp2 = R'^2 = R^2 - height^2``) of the axis segment from the
tip centre along ``phi`` of length ``l`` iff ``|phi - alpha| < delta``
(:func:`blocked_half_width`). Bin ``k`` is the angle ``k * res`` (``res = 2 pi / K``); the
bins strictly within ``delta`` of ``alpha`` are one circular run (:func:`arc`).

A contact's free bins are a bit set: ``words`` (W,) uint64, bin ``k`` is bit ``k % 64`` of
word ``k // 64``, so clearing or testing a run costs O(1 + run / 64), not O(run).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

_jit = numba.njit(cache=True, nogil=True)

_ONE = np.uint64(1)
_ALL = np.uint64(0xFFFFFFFFFFFFFFFF)


@_jit
def blocked_half_width(rho2: float, rp2: float, length: float) -> float:
    """Half-width (radians) of the azimuths a point blocks, or -1 when it blocks none.

    With ``rho^2 = rho2`` and ``R'^2 = rp2`` (the distance grows with ``|phi - alpha|``):

    - ``rho < R'``: every angle (``delta = pi``, returned as ``2*pi``);
    - ``rho^2 <= l^2 + R'^2``: the nearest point is on the side, ``rho sin(delta) = R'``;
    - ``rho < l + R'``: the nearest point is the end cap,
      ``cos(delta) = (rho^2 + l^2 - R'^2) / (2 rho l)``;
    - otherwise nothing.
    """
    if rho2 < rp2:
        return 2.0 * math.pi
    rho = max(math.sqrt(rho2), 1e-300)
    if rho2 <= length * length + rp2:
        cosd = math.sqrt(max(rho2 - rp2, 0.0)) / rho
    else:
        cosd = (rho2 + length * length - rp2) / (2.0 * length * rho)
    if cosd < 1.0:
        return math.acos(max(cosd, -1.0))
    return -1.0


@_jit
def arc(alpha: float, half: float, res: float, k_bins: int) -> tuple[int, int]:
    """``(first, span)``: the bins strictly within ``half`` of ``alpha``.

    They are ``first, ..., first + span - 1`` (mod ``k_bins``, ``first`` in
    ``0..k_bins-1``); ``span <= 0`` when there is none and ``span == k_bins`` for all.
    """
    lo = math.floor((alpha - half) / res) + 1
    hi = math.ceil((alpha + half) / res) - 1
    return lo % k_bins, min(hi - lo + 1, k_bins)


@_jit
def _word_mask(lo: int, hi: int) -> np.uint64:
    """Bits ``lo .. hi-1`` of a word (``0 <= lo < hi <= 64``)."""
    if hi - lo >= 64:
        return _ALL
    return ((_ONE << np.uint64(hi - lo)) - _ONE) << np.uint64(lo)


@_jit
def _linear(words: npt.NDArray[np.uint64], a: int, b: int, clear: bool) -> bool:
    """Clear (``clear``) or test for a set bit the bins ``a .. b-1`` (``a < b``)."""
    for w in range(a >> 6, ((b - 1) >> 6) + 1):
        m = _word_mask(max(a - 64 * w, 0), min(b - 64 * w, 64))
        if clear:
            words[w] &= ~m
        elif words[w] & m:
            return True
    return False


@_jit
def clear_arc(words: npt.NDArray[np.uint64], first: int, span: int, k_bins: int) -> None:
    """Clear the bins ``first .. first + span - 1`` (mod ``k_bins``, ``0 < span <= K``)."""
    end = first + span
    _linear(words, first, min(end, k_bins), True)
    if end > k_bins:
        _linear(words, 0, end - k_bins, True)


@_jit
def any_in_arc(words: npt.NDArray[np.uint64], first: int, span: int, k_bins: int) -> bool:
    """Whether a bin ``first .. first + span - 1`` (mod ``k_bins``) is set."""
    end = first + span
    if _linear(words, first, min(end, k_bins), False):
        return True
    return end > k_bins and _linear(words, 0, end - k_bins, False)


@_jit
def any_set(words: npt.NDArray[np.uint64]) -> bool:
    """Whether some bin is still free."""
    return bool(words.any())


@_jit
def mark_point(
    words: npt.NDArray[np.uint64],
    x: float,
    y: float,
    wn: float,
    big_r2: float,
    length: float,
    res: float,
    k_bins: int,
    alpha: float,
) -> bool:
    """Clear the bins that a surface point blocks; whether some bin is still free.

    The point is at ``(x, y)`` in the axis plane and ``wn`` above it; ``big_r2 = R^2``;
    ``alpha`` its azimuth ``atan2(y, x)`` when known, else NaN. Points that block nothing
    are left early, without the trigonometry.
    """
    rp2 = big_r2 - wn * wn
    if rp2 <= 0.0:
        return True
    rho2 = x * x + y * y
    if rho2 < rp2:
        words[:] = 0
        return False
    lim = length + math.sqrt(rp2)
    if rho2 > lim * lim * (1.0 + 1e-9):
        return True
    if alpha != alpha:  # NaN: not given
        alpha = math.atan2(y, x)
    first, span = arc(alpha, blocked_half_width(rho2, rp2, length), res, k_bins)
    if span > 0:
        clear_arc(words, first, span, k_bins)
        return any_set(words)
    return True


@_jit
def may_block_free(
    words: npt.NDArray[np.uint64],
    x: float,
    y: float,
    rp2: float,
    length: float,
    res: float,
    k_bins: int,
    alpha: float,
) -> bool:
    """Whether a point ``(x, y)`` for ``R'^2 = rp2`` blocks a bin that is still free.

    ``alpha`` is its azimuth when known, else NaN.

    Used with a conservative ``R'`` (a bound for a whole set of points about ``(x, y)``):
    False means no point of the set can block a free bin.
    """
    if rp2 <= 0.0:
        return False
    rho2 = x * x + y * y
    if rho2 < rp2:
        return any_set(words)
    lim = length + math.sqrt(rp2)
    if rho2 > lim * lim * (1.0 + 1e-9):
        return False
    if alpha != alpha:  # NaN: not given
        alpha = math.atan2(y, x)
    first, span = arc(alpha, blocked_half_width(rho2, rp2, length), res, k_bins)
    return span > 0 and any_in_arc(words, first, span, k_bins)


@_jit
def subtree_radius(rho: float, target: float) -> float:
    """Radius about a sub-triangle's centroid holding every point refined below it.

    A sub-triangle of cover ``rho`` (centroid-to-vertex) is cut into 4 halves while its
    cover exceeds ``target``, ``L`` times; all the centroids made below it lie in the
    triangle scaled by ``1 - 2^-L`` about its centroid, so within ``rho (1 - 2^-L)`` of it
    (0 when ``rho <= target``: it is not refined).
    """
    shrink = 1.0
    level_rho = rho
    while level_rho > target:
        level_rho *= 0.5
        shrink *= 0.5
    return rho * (1.0 - shrink)


@_jit
def subtree_radii(cover: npt.NDArray[np.float64], target: float) -> npt.NDArray[np.float64]:
    """:func:`subtree_radius` of every sample (N,), metres."""
    out = np.empty_like(cover)
    for i in range(len(cover)):
        out[i] = subtree_radius(cover[i], target)
    return out
