"""RELAX's second opinion in crowded frames: joint refits from subspace starts.

Used by :func:`radarloc.spectral.relax` (see its ``converged``): frames where RELAX's
one-at-a-time updates may have stopped in a local minimum are refitted jointly from ESPRIT
and matrix-pencil poles, and frames whose residual still keeps a component near the fit are
flagged.
"""

from __future__ import annotations

import numpy as np

from ._relax_polish import _component, _phasors, _polish

__all__ = ["subspace_starts", "MAX_RESTART_SAMPLES"]


#: Longest frames refitted from subspace starts (a subspace fit costs O(N^3) at most; longer
#: frames whose fit is doubtful are flagged only).
MAX_RESTART_SAMPLES = 1024


def _leftover(flat, freqs, amps, have, cost, rows):
    """Rows whose residual keeps a component within four cells of the fitted ones.

    The residual periodogram (N cells) against the level white noise exceeds with
    probability 1e-6 a cell, the noise taken from the median cell (exponential cells: the
    median is ``ln 2`` times the mean). Fits that explain the data to rounding (cost below
    1e-20 of the energy) have nothing left to find.
    """
    b, n = flat.shape
    out = np.zeros(b, bool)
    energy = np.einsum("bn,bn->b", flat.conj(), flat).real
    rows = rows[cost[rows] > 1e-20 * energy[rows]]
    if rows.size == 0:
        return out
    fit = _component(np.where(have[rows], freqs[rows], 0.0),
                     np.where(have[rows], amps[rows], 0.0), n, False)
    cells = np.abs(np.fft.fft(flat[rows] - fit, axis=-1)) ** 2
    noise = np.median(cells, axis=-1) / np.log(2.0)
    f = np.where(have[rows], np.mod(freqs[rows], 1.0), np.nan)
    d = np.abs((np.arange(n)[None, :, None] / n - f[:, None, :] + 0.5) % 1.0 - 0.5)
    near = np.nanmin(d, axis=-1) <= 4.0 / n  # a local minimum's misfit leaks a few cells
    out[rows] = np.max(np.where(near, cells, 0.0), axis=-1) > noise * np.log(n / 1e-6)
    return out


def subspace_starts(flat, freqs, amps, have, cost):
    """Frames of several components fitted again from ESPRIT's poles where RELAX may be stuck.

    RELAX adds components one at a time; in a cluster of tones about a cell apart the
    first one lands between two of them and the cyclic updates can settle in a local
    minimum of eq 9 (in a few to a few tens of per cent of frames). Frames with two
    components on one tone, or whose residual keeps a component near the fit
    (:func:`_leftover`), are fitted again: ESPRIT resolves such a cluster from the signal
    subspace, the joint least-squares polish from its poles finds the neighbouring minimum,
    and the lower of the two costs is kept, so the result is never worse than RELAX's own.
    Returns ``freqs, amps, cost, replaced, suspect`` (row masks; ``suspect``: a component
    still left near the fit).
    """
    b, n = flat.shape
    k_row = have.sum(axis=-1)
    fk = np.sort(np.where(have, np.mod(freqs, 1.0), 2.0), axis=-1)  # 2: an unused slot
    span = fk[np.arange(b), np.maximum(k_row - 1, 0)] - fk[:, 0]
    gaps = np.concatenate([np.diff(fk, axis=-1), (1.0 - span)[:, None]], axis=-1)
    used = np.concatenate([k_row[:, None] > np.arange(1, have.shape[1])[None, :],
                           np.ones((b, 1), bool)], axis=-1)
    gaps = np.where(used, gaps, np.inf)
    several = np.nonzero(k_row >= 2)[0]
    # two components on one tone (a tenth of a cell apart) mark a minimum RELAX's one-at-a-
    # time updates made; a residual that keeps a component near the fit marks any other
    doubt = (k_row >= 2) & (gaps.min(axis=-1) < 0.1 / n)
    doubt |= _leftover(flat, freqs, amps, have, cost, several)
    freqs, amps, cost = freqs.copy(), amps.copy(), cost.copy()
    replaced = np.zeros(b, bool)
    settled_rows = np.zeros(b, bool)
    for k in np.unique(k_row[doubt]):
        idx = np.nonzero(doubt & (k_row == k))[0]
        if 3 * k >= n or n > MAX_RESTART_SAMPLES:
            continue  # flagged below, not refitted
        for f0 in _starts(flat[idx], int(k)):
            e = _phasors(f0, n)  # (B', k, N): least-squares amplitudes for the start
            a0 = np.einsum("bkn,bn->bk", np.linalg.pinv(np.swapaxes(e, -1, -2)), flat[idx])
            f1, a1, settled = _polish(flat[idx], f0, a0, False, iters=200)
            r = flat[idx] - _component(f1, a1, n, False)
            c1 = np.einsum("bn,bn->b", r.conj(), r).real
            better = c1 < cost[idx] * (1 - 1e-9)
            rows = idx[better]
            slots = np.argsort(~have[rows], axis=-1, kind="stable")[:, :k]  # the used slots
            freqs[rows[:, None], slots] = f1[better]
            amps[rows[:, None], slots] = a1[better]
            cost[rows] = c1[better]
            replaced[rows] = True
            settled_rows[rows] = settled[better]
    suspect = _leftover(flat, freqs, amps, have, cost, np.nonzero(doubt)[0])
    suspect |= replaced & ~settled_rows  # a better fit, but the polish did not settle
    return freqs, amps, cost, replaced & settled_rows, suspect


def _starts(frames: np.ndarray, k: int):
    """Starting frequencies (B, k) for the joint fit: subspace estimates of several shapes.

    Each resolves a tight cluster in some frames where another does not (their windows
    trade resolution against noise averaging), so all are tried and the best fit kept.
    """
    from .esprit import esprit
    from .matrix_pencil import matrix_pencil

    n = frames.shape[-1]
    yield np.nan_to_num(esprit(frames, k).frequencies)
    if k < n // 3:
        yield np.nan_to_num(esprit(frames, k, rows=n // 3 + 1).frequencies)
    yield np.nan_to_num(matrix_pencil(frames, k).frequencies)
