"""RELAX's tones and transforms for the compiled path: DTFTs, power sums, the refinement.

The pieces of :mod:`._relax_kernel` that work on one frequency at a time: a tone
``a exp(2j pi f n)`` and the DTFT of a frame at ``f`` (with its first two derivatives), both
in :data:`_LANES` vectorised lanes of repeated products; the periodogram's power sums; the
bracketed Newton refinement of a peak on the periodogram's derivative; the CA-CFAR test of
the stopping rule. Shared constants
and the refinement's stopping step serve the numpy path too (``spectral/relax.py``).
"""

from __future__ import annotations

import numpy as np

from .. import _accel

#: Frequency tolerance of every refinement, cycles/sample (both paths): far below any
#: Cramer-Rao bound reachable in float64.
_F_TOL = 1e-13
_TWO_PI = 2.0 * np.pi


@_accel.kernel
def _quadratic_step(n):  # pragma: no cover - numba (and plain Python)
    """Newton step below which a refinement stops: ``sqrt(1e-17 / N)`` cycles/sample.

    Near a periodogram peak Newton converges quadratically: the next error is about the
    step squared times the ratio of the periodogram's third to twice its second
    derivative, ~N (the peak is 1/N wide). Below this step it is under 1e-17, a tenth of
    the frequencies' rounding, and the step is not repeated: one transform fewer per
    refinement (of two to four), in both paths.
    """
    return np.sqrt(1e-17 / n)


_LANES = 16


@_accel.kernel(reassoc=True)
def _signal(f, a, n, out):  # pragma: no cover - numba
    """``out[k] = a exp(2j pi f k)`` by repeated products in :data:`_LANES` lanes.

    Lane ``j`` holds ``a z^k`` for ``k = j mod L`` and advances by ``z^L``: independent
    products that vectorise (1.7x four interleaved chains); rounding grows like ``k / L``
    ulps, below the numpy path's cumulative product.
    """
    c = np.cos(_TWO_PI * f)
    s = np.sin(_TWO_PI * f)
    zr = np.empty(_LANES)
    zi = np.empty(_LANES)
    zr[0] = a.real
    zi[0] = a.imag
    for j in range(1, _LANES):
        zr[j] = zr[j - 1] * c - zi[j - 1] * s
        zi[j] = zr[j - 1] * s + zi[j - 1] * c
    ur, ui = 1.0, 0.0  # z^L
    for _ in range(_LANES):
        ur, ui = ur * c - ui * s, ur * s + ui * c
    blocks = n // _LANES
    for blk in range(blocks):
        base = blk * _LANES
        for j in range(_LANES):
            out[base + j] = complex(zr[j], zi[j])
            nr = zr[j] * ur - zi[j] * ui
            zi[j] = zr[j] * ui + zi[j] * ur
            zr[j] = nr
    base = blocks * _LANES
    for j in range(n - base):
        out[base + j] = complex(zr[j], zi[j])


@_accel.kernel
def _lane_phasors(c, s):  # pragma: no cover - numba
    """Lane ``j``'s first phasor ``z^j`` (``z = c + 1j s``), its index, and ``z^L``.

    Returns ``(zr, zi, kk, lr, li)``: real and imaginary parts of ``z^j`` and ``j`` as a
    float for ``j < L`` (:data:`_LANES`), and the parts of ``z^L`` that advance every lane.
    """
    zr = np.empty(_LANES)
    zi = np.empty(_LANES)
    kk = np.empty(_LANES)
    zr[0] = 1.0
    zi[0] = 0.0
    kk[0] = 0.0
    for j in range(1, _LANES):
        zr[j] = zr[j - 1] * c - zi[j - 1] * s
        zi[j] = zr[j - 1] * s + zi[j - 1] * c
        kk[j] = float(j)
    lr = zr[_LANES - 1] * c - zi[_LANES - 1] * s
    li = zr[_LANES - 1] * s + zi[_LANES - 1] * c
    return zr, zi, kk, lr, li


@_accel.kernel(reassoc=True)
def _dtft3(y, f):  # pragma: no cover - numba
    """DTFT of ``y`` at ``f`` and its first two f-derivatives (the numpy path's _dtft).

    ``sum_k y_k z^k``, ``sum_k k y_k z^k``, ``sum_k k^2 y_k z^k`` with ``z = exp(-2j pi f)``,
    in :data:`_LANES` lanes: lane ``j`` takes samples ``k = j mod L`` with its own phasor
    ``z^k``, advanced by ``z^L`` (``n / L`` products: rounding grows like ``n / L`` ulps)
    and its own partial sums, added at the end: the lanes vectorise, with the accuracy of
    a single recurrence (~1e-14 relative at N = 1601, against the exact exponentials).
    """
    n = y.shape[0]
    zr, zi, kk, lr, li = _lane_phasors(np.cos(_TWO_PI * f), -np.sin(_TWO_PI * f))
    acc = np.zeros((6, _LANES))
    blocks = n // _LANES
    for blk in range(blocks):
        base = blk * _LANES
        for j in range(_LANES):
            yr, yim = y[base + j].real, y[base + j].imag
            tr = yr * zr[j] - yim * zi[j]
            ti = yr * zi[j] + yim * zr[j]
            k1 = kk[j]
            acc[0, j] += tr
            acc[1, j] += ti
            acc[2, j] += k1 * tr
            acc[3, j] += k1 * ti
            acc[4, j] += k1 * k1 * tr
            acc[5, j] += k1 * k1 * ti
            nr = zr[j] * lr - zi[j] * li
            zi[j] = zr[j] * li + zi[j] * lr
            zr[j] = nr
            kk[j] = k1 + _LANES
    tot = np.zeros(6)
    base = blocks * _LANES
    for j in range(n - base):  # the last samples: lane j's next phasor is z^(base + j)
        yr, yim = y[base + j].real, y[base + j].imag
        tr = yr * zr[j] - yim * zi[j]
        ti = yr * zi[j] + yim * zr[j]
        k1 = kk[j]
        tot[0] += tr
        tot[1] += ti
        tot[2] += k1 * tr
        tot[3] += k1 * ti
        tot[4] += k1 * k1 * tr
        tot[5] += k1 * k1 * ti
    for q in range(6):
        for j in range(_LANES):
            tot[q] += acc[q, j]
    s0 = complex(tot[0], tot[1])
    s1 = complex(tot[2], tot[3])
    s2_ = complex(tot[4], tot[5])
    return s0, -_TWO_PI * 1j * s1, -(_TWO_PI**2) * s2_


@_accel.kernel(reassoc=True)
def _dtft0(y, f):  # pragma: no cover - numba
    return _dtft3(y, f)[0]


@_accel.kernel
def _power_sums(d, n):  # pragma: no cover - numba
    """``sum_t t^p exp(2j pi d t)`` over ``t < n`` for ``p = 0, 1, 2``.

    The polish's Gram sums of two unit tones depend on their frequency difference ``d``
    only. For ``|d|`` of a resolution cell or more (``n |d mod 1| >= 1``: every pair but a
    close one) the geometric series' closed forms, with ``q = 1 - z``, ``z = exp(2j pi d)``:

        S0 = (1 - z^n) / q,    S1 = u / q^2,    S2 = z (u' q + 2 u) / q^3,
        u = z - n z^n + (n - 1) z^(n + 1),    u' = 1 - n^2 z^(n - 1) + (n^2 - 1) z^n

    (``S1 = z dS0/dz``, ``S2 = z dS1/dz``); their cancellation grows like ``1 / (n |q|)``,
    2e-14 of ``n^(p + 1) / (p + 1)`` at one cell (against float128 sums), so closer pairs
    take the lane sums of :func:`_power_sums_lanes`. A few operations against ``n``.
    """
    w = d - np.floor(d + 0.5)  # d mod 1, in [-1/2, 1/2)
    if abs(w) * n < 1.0:
        return _power_sums_lanes(d, n)
    th = _TWO_PI * w
    sh = np.sin(0.5 * th)
    z = complex(np.cos(th), np.sin(th))
    q = complex(2.0 * sh * sh, -np.sin(th))  # 1 - z without cancellation
    ph = _TWO_PI * (w * n - np.floor(w * n))
    zn = complex(np.cos(ph), np.sin(ph))
    nf = float(n)
    u = z - nf * zn + (nf - 1.0) * zn * z
    du = 1.0 - nf * nf * zn * z.conjugate() + (nf - 1.0) * (nf + 1.0) * zn
    return (1.0 - zn) / q, u / (q * q), z * (du * q + 2.0 * u) / (q * q * q)


@_accel.kernel(reassoc=True)
def _power_sums_lanes(d, n):  # pragma: no cover - numba
    """:func:`_power_sums` in lanes: :func:`_dtft3`'s with generated phasors (no data)."""
    zr, zi, kk, lr, li = _lane_phasors(np.cos(_TWO_PI * d), np.sin(_TWO_PI * d))
    acc = np.zeros((6, _LANES))
    blocks = n // _LANES
    for _ in range(blocks):
        for j in range(_LANES):
            k1 = kk[j]
            acc[0, j] += zr[j]
            acc[1, j] += zi[j]
            acc[2, j] += k1 * zr[j]
            acc[3, j] += k1 * zi[j]
            acc[4, j] += k1 * k1 * zr[j]
            acc[5, j] += k1 * k1 * zi[j]
            nr = zr[j] * lr - zi[j] * li
            zi[j] = zr[j] * li + zi[j] * lr
            zr[j] = nr
            kk[j] = k1 + _LANES
    tot = np.zeros(6)
    for j in range(n - blocks * _LANES):
        k1 = kk[j]
        tot[0] += zr[j]
        tot[1] += zi[j]
        tot[2] += k1 * zr[j]
        tot[3] += k1 * zi[j]
        tot[4] += k1 * k1 * zr[j]
        tot[5] += k1 * k1 * zi[j]
    for q in range(6):
        for j in range(_LANES):
            tot[q] += acc[q, j]
    return complex(tot[0], tot[1]), complex(tot[2], tot[3]), complex(tot[4], tot[5])


@_accel.kernel(reassoc=True)
def _refine(y, f, lo, hi):  # pragma: no cover - numba
    """Bracketed Newton on the periodogram's derivative (the numpy path's _refine).

    Stops on the numpy path's rules (a step below 1e-13, or a Newton step below
    :func:`_quadratic_step`). The amplitude at the final ``f`` is the Taylor polynomial
    ``x0 + x1 d + x2 d^2 / 2`` of the last evaluation, which spares the numpy path's extra
    transform: ``N d <= sqrt(1e-17 N)`` (1.3e-7 at N = 1601), so the third-order term
    ``(2 pi N d)^3 / 6`` is ~1e-19 relative; past ``N d = 1e-6`` (the iteration cap, or
    N > 1e5) the DTFT is evaluated anew.
    """
    x0 = 0j
    x1 = 0j
    x2 = 0j
    f_last = f
    n = y.shape[0]
    quad = _quadratic_step(n)
    for _ in range(60):
        x0, x1, x2 = _dtft3(y, f)
        f_last = f
        g = 2.0 * (x0.conjugate() * x1).real
        h = 2.0 * ((x1.conjugate() * x1).real + (x0.conjugate() * x2).real)
        if g > 0:
            lo = f
        else:
            hi = f
        newton = f - g / h if h != 0.0 else np.nan
        ok = (h < 0) and (newton >= lo) and (newton <= hi)
        new = newton if ok else 0.5 * (lo + hi)
        moving = abs(new - f) if ok else hi - lo
        f = new
        if moving < _F_TOL or (ok and moving < quad):
            break
    d = f - f_last
    if abs(d) * n > 1e-6:  # stopped on the iteration cap: evaluate anew
        return f, _dtft0(y, f) / n
    return f, (x0 + d * (x1 + 0.5 * d * x2)) / n


@_accel.kernel(reassoc=True)
def _cfar_hit(cells, alpha, guard, train, prefix):  # pragma: no cover - numba
    """Any cell above ``alpha`` times its circular CA-CFAR training mean (peaks.cfar).

    Window sums from a prefix sum over the circularly extended cells: O(M), not O(M train).
    """
    m_len = cells.shape[0]
    half = guard + train
    prefix[0] = 0.0
    acc = 0.0
    for i in range(m_len + 2 * half):  # the wrap by a compare (half < m_len), no modulo
        j = i - half
        if j < 0:
            j += m_len
        elif j >= m_len:
            j -= m_len
        acc += cells[j]
        prefix[i + 1] = acc
    scale = alpha / (2 * train)
    for m in range(m_len):
        # extended index of cell m is m + half; left window [m, m + train), right window
        # [m + half + guard + 1, m + 2 half + 1)
        s = prefix[m + train] - prefix[m] + prefix[m + 2 * half + 1] - prefix[m + half + guard + 1]
        if cells[m] > scale * s:
            return True
    return False
