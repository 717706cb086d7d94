"""Compiled RELAX for complex samples: one FFT a frame, every later spectrum in closed form.

The numpy path of :func:`radarloc.spectral.relax` takes a zero-padded FFT of a residual for
every global search. Here the data's padded FFT ``Y`` is taken once (by the caller, batched)
and a residual's spectrum is ``Y`` minus its components' Dirichlet kernels,

    FFT_M(a w(f))[m] = a D(f - m / M),   D(nu) = sum_{n<N} exp(2j pi nu n)
                                                = (1 - z^N W^(mN)) / (1 - z W^m),

with ``z = exp(2j pi f)`` and ``W = exp(-2j pi / M)`` tabulated: a complex multiply and a
division a bin instead of an FFT of the residual (near the kernel's peak, where that ratio
loses digits, ``exp(j pi nu (N - 1)) sin(pi nu N) / sin(pi nu)`` is used); a component
taken out of the spectrum keeps its kernel, so that putting it back for its own global
search is an addition (under half the cost). The rest is the
numpy path's algorithm step for step (candidate peaks, log-parabolic start, bracketed Newton
on the periodogram's derivative, the cyclic schedule, the joint Levenberg-Marquardt polish
for close components, the stopping rules), so both give the same estimates to rounding
(tested, ``tests/test_accel.py``). The tones, DTFTs and the peak refinement are in
:mod:`._relax_tones`.
"""

from __future__ import annotations

import functools

import numpy as np

from .. import _accel
from .._linalg_kernel import solve_small as _solve
from ._relax_tones import (
    _F_TOL,
    _TWO_PI,
    _cfar_hit,
    _power_sums,
    _refine,
    _signal,
)

__all__ = ["relax_frames"]


@_accel.kernel
def cycles_done(cost, new, tol, floor, moved, settled):  # pragma: no cover - numba
    """RELAX's practical convergence (Li 1998), for both paths (scalars or arrays alike).

    A cycle is the last when the cost (Laribi 2017 eq 9) fell by at most ``tol`` of itself, is at
    the noise-free floor, no frequency moved by more than :data:`_F_TOL`, or the joint
    polish settled (a stationary point in all (f, a) jointly: one-component updates keep
    it).
    """
    return (cost - new <= tol * cost) | (new <= floor) | (moved < _F_TOL) | settled


@_accel.kernel(reassoc=True)
def _dirichlet_sub(spec, f, a, tab, n, kern, store):  # pragma: no cover - numba
    """Subtract ``a * D(f - m / M)`` from every bin ``m`` of ``spec``.

    Planar layout (numba vectorises the loop only without interleaved complex loads and
    stores: 2x): ``spec`` (2, M) holds the real and imaginary parts, ``tab`` (4, M) those
    of ``W^m`` and of ``W^(m N mod M)`` (:func:`_tables`). With ``store`` the kernel
    ``D`` itself goes to ``kern`` (2, M), so that :func:`_dirichlet_add` can put the
    component back at under half the cost (no division, no tables).
    """
    kr, ki = kern[0], kern[1]
    sr, si = spec[0], spec[1]
    wr, wi, wnr, wni = tab[0], tab[1], tab[2], tab[3]
    m_len = sr.shape[0]
    fr = f - np.floor(f)
    zr, zi = np.cos(_TWO_PI * fr), np.sin(_TWO_PI * fr)
    ph = _TWO_PI * ((fr * n) - np.floor(fr * n))
    nr0, ni0 = np.cos(ph), np.sin(ph)
    car, cai = a.real, a.imag
    for m in range(m_len):  # branch-free, so that it vectorises; near-peak bins redone below
        dr = 1.0 - (zr * wr[m] - zi * wi[m])
        di = -(zr * wi[m] + zi * wr[m])
        nr = 1.0 - (nr0 * wnr[m] - ni0 * wni[m])
        ni = -(nr0 * wni[m] + ni0 * wnr[m])
        mag = dr * dr + di * di
        inv = 1.0 / mag if mag > 1e-4 else 1.0
        qr = (nr * dr + ni * di) * inv
        qi = (ni * dr - nr * di) * inv
        sr[m] -= car * qr - cai * qi
        si[m] -= car * qi + cai * qr
        if store:  # (a loop-invariant branch)
            kr[m] = qr
            ki[m] = qi
    # bins within 1.6e-3 cycles of f (|1 - z W^m|^2 <= 1e-4): the sine form
    centre = int(np.floor(fr * m_len + 0.5))
    reach = int(np.ceil(2e-3 * m_len)) + 1
    for q in range(centre - reach, centre + reach + 1):
        m = q % m_len
        dr = 1.0 - (zr * wr[m] - zi * wi[m])
        di = -(zr * wi[m] + zi * wr[m])
        mag = dr * dr + di * di
        if mag > 1e-4 or (reach * 2 + 1 > m_len and q != m):
            continue
        nr = 1.0 - (nr0 * wnr[m] - ni0 * wni[m])
        ni = -(nr0 * wni[m] + ni0 * wnr[m])
        wrong = complex(nr * dr + ni * di, ni * dr - nr * di)  # what the loop subtracted
        nu = fr - m / m_len
        nu -= np.floor(nu + 0.5)
        if nu == 0.0:
            d = complex(n, 0.0)
        else:
            ph = np.pi * nu * (n - 1)
            d = complex(np.cos(ph), np.sin(ph)) * (np.sin(np.pi * nu * n) / np.sin(np.pi * nu))
        fix = a * wrong - a * d
        sr[m] += fix.real
        si[m] += fix.imag
        if store:
            kr[m] = d.real
            ki[m] = d.imag


@_accel.kernel(reassoc=True)
def _dirichlet_add(spec, kern, a):  # pragma: no cover - numba
    """Put a component back: ``spec += a * kern`` (a kernel kept by :func:`_dirichlet_sub`).

    The sum is the same product the subtraction took away (to rounding). (The periodogram
    is written in another loop: in this one it would stop the loop vectorising.)
    """
    kr, ki = kern[0], kern[1]
    sr, si = spec[0], spec[1]
    car, cai = a.real, a.imag
    for m in range(sr.shape[0]):
        sr[m] += car * kr[m] - cai * ki[m]
        si[m] += car * ki[m] + cai * kr[m]


#: Lanes of :func:`_signal` and :func:`_dtft3`: independent phasor chains and partial
#: sums the compiler vectorises (fewer lanes leave vector units idle).


@_accel.kernel(reassoc=True)
def _search(spec, y, n_fft, n_cand, topv, topi, pw, peak):  # pragma: no cover - numba
    """Best single tone of ``y`` (planar spectrum ``spec``, (2, M)): the numpy path's _tone.

    The periodogram first (into ``pw``, (M,)), then each bin's value if it is a local
    maximum (circular), else -inf (into ``peak``): two branch-free loops that vectorise.
    Then one pass keeps the ``n_cand`` highest, comparing each bin with the current last of
    them only (rare once the list is full: a predictable branch). Testing a bin's
    neighbours only when it beats the list would put a branch in the loop and keep it
    scalar.
    """
    sr, si = spec[0], spec[1]
    m_len = sr.shape[0]
    c = min(n_cand, m_len)
    for q in range(c):
        topv[q] = -np.inf
        topi[q] = -1
    for m in range(m_len):
        pw[m] = sr[m] * sr[m] + si[m] * si[m]
    for m in range(1, m_len - 1):
        cur = pw[m]
        peak[m] = cur if (cur > pw[m - 1]) & (cur >= pw[m + 1]) else -np.inf
    for m in (0, m_len - 1):  # the ends, against the other end
        cur = pw[m]
        prev = pw[m - 1] if m > 0 else pw[m_len - 1]
        nxt = pw[m + 1] if m + 1 < m_len else pw[0]
        peak[m] = cur if cur > prev and cur >= nxt else -np.inf
    thr = -np.inf
    for m in range(m_len):
        cur = peak[m]
        if cur > thr:  # (-inf, not a local maximum, never is)
            q = c - 1
            while q > 0 and topv[q - 1] < cur:
                topv[q] = topv[q - 1]
                topi[q] = topi[q - 1]
                q -= 1
            topv[q] = cur
            topi[q] = m
            thr = topv[c - 1]
    tiny = np.finfo(np.float64).tiny
    best_pw = -np.inf
    best_f = 0.0
    best_i = -1
    for q in range(c):
        if topi[q] < 0:
            continue
        i = topi[q]
        im, ip = (i - 1) % m_len, (i + 1) % m_len
        ym = np.log(max(sr[im] ** 2 + si[im] ** 2, tiny))
        y0 = np.log(max(topv[q], tiny))
        yp = np.log(max(sr[ip] ** 2 + si[ip] ** 2, tiny))
        den = ym - 2.0 * y0 + yp
        delta = 0.5 * (ym - yp) / den if den < 0 else 0.0
        delta = min(max(delta, -0.5), 0.5)
        est = y0 - 0.25 * (ym - yp) * delta
        if est > best_pw:
            best_pw = est
            best_f = (i + delta) / n_fft
            best_i = i
    if best_i < 0:  # no local maximum (a flat spectrum): the largest bin (the first)
        pmax = -1.0
        imax = 0
        for m in range(m_len):
            if pw[m] > pmax:
                pmax = pw[m]
                imax = m
        i = imax
        im, ip = (i - 1) % m_len, (i + 1) % m_len
        ym = np.log(max(sr[im] ** 2 + si[im] ** 2, tiny))
        y0 = np.log(max(pmax, tiny))
        yp = np.log(max(sr[ip] ** 2 + si[ip] ** 2, tiny))
        den = ym - 2.0 * y0 + yp
        delta = 0.5 * (ym - yp) / den if den < 0 else 0.0
        best_f = (i + min(max(delta, -0.5), 0.5)) / n_fft
        best_i = i
    return _refine(y, best_f, (best_i - 1.0) / n_fft, (best_i + 1.0) / n_fft)


@_accel.kernel(reassoc=True)
def _residual_cost(y, f, a, kk, sig, r):  # pragma: no cover - numba
    """``r = y - sum_k a_k w(f_k)`` over the first ``kk`` components; returns ``|r|^2``."""
    n = y.shape[0]
    for t in range(n):
        r[t] = y[t]
    for k in range(kk):
        _signal(f[k], a[k], n, sig)
        for t in range(n):
            r[t] -= sig[t]
    c = 0.0
    for t in range(n):
        c += r[t].real ** 2 + r[t].imag ** 2
    return c


@_accel.kernel(reassoc=True)
def _unit_residual(y, amp, e, kk, r):  # pragma: no cover - numba
    """``r = y - sum_k amp_k e_k`` over unit tones ``e`` (first ``kk``); returns ``|r|^2``."""
    # one pass over the samples per tone (the loops vectorise; each sample's tones are
    # subtracted in the same order as sample by sample)
    n = y.shape[0]
    for t in range(n):
        r[t] = y[t]
    for k in range(kk):
        ar, ai = amp[k].real, amp[k].imag
        ek = e[k]
        for t in range(n):
            er, ei = ek[t].real, ek[t].imag
            r[t] = complex(r[t].real - (ar * er - ai * ei), r[t].imag - (ar * ei + ai * er))
    c = 0.0
    for t in range(n):
        c += r[t].real * r[t].real + r[t].imag * r[t].imag
    return c


@_accel.kernel(reassoc=True)
def _normal_equations(f, a, kk, n, e, r, jtj, jtr, g0, g1, g2, h0, h1):  # pragma: no cover
    """The polish's ``J^T J`` and ``J^T r`` at ``(f, a)`` (unit tones ``e``, residual ``r``)."""
    # J^T J and J^T r from the sums G_p[k, j2] = sum_t t^p conj(e_k) e_l and
    # h_p[k] = sum_t t^p conj(e_k) r (columns 2j pi t a_k e_k, e_k, 1j e_k)
    # conj(e_k) e_l = exp(2j pi (f_l - f_k) t): G_p from the frequency difference alone
    # (the diagonal in closed form: sum_t t^p, exact in float64)
    nf = float(n)
    for k in range(kk):
        g0[k, k] = nf
        g1[k, k] = nf * (nf - 1.0) / 2.0
        g2[k, k] = (nf - 1.0) * nf * (2.0 * nf - 1.0) / 6.0
        for j2 in range(k + 1, kk):
            s0, s1, s2 = _power_sums(f[j2] - f[k], n)
            g0[k, j2], g1[k, j2], g2[k, j2] = s0, s1, s2
            g0[j2, k], g1[j2, k], g2[j2, k] = s0.conjugate(), s1.conjugate(), s2.conjugate()
    for k in range(kk):
        s0 = 0j
        s1 = 0j
        for t in range(n):
            q = e[k, t].conjugate() * r[t]
            s0 += q
            s1 += t * q
        h0[k], h1[k] = s0, s1
    for k in range(kk):
        ak = a[k].conjugate()
        jtr[k] = (-_TWO_PI * 1j * ak * h1[k]).real
        jtr[kk + k] = h0[k].real
        jtr[2 * kk + k] = (-1j * h0[k]).real
        for j2 in range(kk):
            al = a[j2]
            jtj[k, j2] = (4.0 * np.pi**2 * ak * al * g2[k, j2]).real
            jtj[k, kk + j2] = (-_TWO_PI * 1j * ak * g1[k, j2]).real
            jtj[k, 2 * kk + j2] = (_TWO_PI * ak * g1[k, j2]).real
            jtj[kk + k, kk + j2] = g0[k, j2].real
            jtj[kk + k, 2 * kk + j2] = (1j * g0[k, j2]).real
            jtj[2 * kk + k, 2 * kk + j2] = g0[k, j2].real
            jtj[2 * kk + k, kk + j2] = (-1j * g0[k, j2]).real
            jtj[kk + k, j2] = (2j * np.pi * al * g1[j2, k].conjugate()).real
            jtj[2 * kk + k, j2] = (-1j * 2j * np.pi * al * g1[j2, k].conjugate()).real


@_accel.kernel(reassoc=True)
def _polish(y, f, a, kk, r, r2, e, e2):  # pragma: no cover - numba
    """Joint Levenberg-Marquardt on all (f, a) of one frame (the numpy path's _polish).

    Returns the residual energy of the final ``(f, a)`` (``r`` holds that residual) and
    whether it settled (a step below 1e-13 cycles/sample or a trial that changes the cost
    by rounding only, 1e-14 relative; not the damping or iteration cap). The unit tones of
    a trial (``e2``) become the next iteration's ``e`` when it is accepted; after a
    rejected trial only the damping changes, so the normal equations are kept.
    """
    n = y.shape[0]
    p = 3 * kk
    lam = 1e-3
    jtj = np.empty((p, p))
    jtr = np.empty(p)
    fn = np.empty(kk)
    an = np.empty(kk, np.complex128)
    g0 = np.empty((kk, kk), np.complex128)
    g1 = np.empty((kk, kk), np.complex128)
    g2 = np.empty((kk, kk), np.complex128)
    h0 = np.empty(kk, np.complex128)
    h1 = np.empty(kk, np.complex128)
    for k in range(kk):
        _signal(f[k], 1.0 + 0j, n, e[k])
    cost = _unit_residual(y, a, e, kk, r)
    fresh = True  # f, a moved: the normal equations are rebuilt
    settled = False
    for _ in range(30):
        if fresh:
            _normal_equations(f, a, kk, n, e, r, jtj, jtr, g0, g1, g2, h0, h1)
        lhs = jtj.copy()
        for i in range(p):
            lhs[i, i] += lam * max(jtj[i, i], 1e-300)
        step, ok_solve = _solve(lhs, jtr)
        if not ok_solve:
            break
        big = 0.0
        for k in range(kk):
            fn[k] = f[k] + step[k]
            an[k] = a[k] + step[kk + k] + 1j * step[2 * kk + k]
            big = max(big, abs(step[k]))
        for k in range(kk):
            _signal(fn[k], 1.0 + 0j, n, e2[k])
        c_new = _unit_residual(y, an, e2, kk, r2)
        ok = c_new < cost
        gain = cost - c_new
        fresh = ok
        if ok:
            for k in range(kk):
                f[k] = fn[k]
                a[k] = an[k]
            for t in range(n):
                r[t] = r2[t]
            e, e2 = e2, e
            cost = c_new
            lam /= 10.0
        else:
            lam *= 10.0
        # settled: a negligible step, or one that changes the cost by rounding only (either
        # sign: at the minimum a trial is rejected by rounding; waiting for the damping cap
        # took up to 11 more trials)
        if big < _F_TOL or abs(gain) <= 1e-14 * cost:
            settled = True
            break
        if lam > 1e8:
            break
    return cost, settled


@_accel.kernel(reassoc=True)
def _residual_detected(yn, f, a, k, tab_n, alpha, guard, train, cells_c, cells,
                       prefix):  # pragma: no cover - numba
    """Whether ``yn`` less components ``0..k-1`` still holds a detection: RELAX's stop.

    The unpadded periodogram of the residual against its CA-CFAR level
    (:func:`~._relax_tones._cfar_hit`); ``cells_c``, ``cells``, ``prefix``: work arrays.
    """
    n = yn.shape[0]
    for m in range(n):  # planar copies: the loops below vectorise
        cells_c[0, m] = yn[m].real
        cells_c[1, m] = yn[m].imag
    for j in range(k):
        _dirichlet_sub(cells_c, f[j], a[j], tab_n, n, cells_c, False)
    for m in range(n):
        cells[m] = cells_c[0, m] ** 2 + cells_c[1, m] ** 2
    return _cfar_hit(cells, alpha, guard, train, prefix)


@_accel.kernel(reassoc=True)
def _closest_gap(f, k, fs, gaps):  # pragma: no cover - numba
    """The smallest circular gap between the ``k`` frequencies ``f[:k]`` (cycles/sample)."""
    for i in range(k):
        fs[i] = f[i] - np.floor(f[i])
    fs[:k].sort()
    for i in range(k - 1):
        gaps[i] = fs[i + 1] - fs[i]
    gaps[k - 1] = fs[0] + 1.0 - fs[k - 1]
    return gaps[:k].min()


@_accel.kernel(reassoc=True)
def _frames(
    y, yf, yn, tab_m, tab_n, orders, kmax, use_cfar, alpha, guard, train, n_cand, max_iter, tol,
    floor, freqs, amps, have, n_iter, converged, cost_out,
):  # pragma: no cover - numba
    """RELAX (Li and Stoica; Laribi 2017 eqs 8-13) of every frame, the numpy path's steps in order.

    Inputs: ``y`` (B, N) the frames; ``yf`` (B, M) their zero-padded FFTs and ``yn`` (B, N)
    their unpadded ones (for the CFAR order); ``tab_m``, ``tab_n`` the phasor tables of
    :func:`_tables` for those lengths; ``orders`` (B,) components wanted a frame, ``kmax``
    their maximum; ``use_cfar`` with ``alpha``, ``guard``, ``train``: stop adding components
    once the residual's periodogram holds no CA-CFAR detection; ``n_cand`` grid peaks
    refined a global search; ``max_iter`` and ``tol`` the cyclic updates' cap and relative
    cost tolerance, ``floor`` (B,) the noise-free cost floor (:func:`cycles_done`).

    Outputs, written in place: ``freqs`` (B, kmax) in cycles/sample, ``amps`` (B, kmax),
    ``have`` (B, kmax) which slots hold a component, ``n_iter`` (B,) cycles run,
    ``converged`` (B,) False where a frame hit ``max_iter``, ``cost_out`` (B,) the final
    model's residual energy.

    For each component count ``k``: the residual's spectrum by Dirichlet kernels (no FFT),
    a global search for the new component, then cycles of re-estimating each component
    against the others (the first cycle a global search each, later ones a local
    refinement), with the joint LM polish where components lie closer than two cells.
    """
    b_len, n = y.shape
    m_len = yf.shape[1]
    spec = np.empty((2, m_len))
    pw = np.empty(m_len)
    peak = np.empty(m_len)
    cells_c = np.empty((2, n))
    cells = np.empty(n)
    prefix = np.empty(n + 2 * (guard + train) + 1)
    # per-component signals, grown as components are added (a CFAR run's kmax is N / 2:
    # allocating kmax x N up front would be N^2 / 2 complex numbers)
    cap = min(kmax, 8)
    comp = np.empty((cap, n), np.complex128)
    total = np.empty(n, np.complex128)
    yi = np.empty(n, np.complex128)
    sig = np.empty(n, np.complex128)
    r = np.empty(n, np.complex128)
    r2 = np.empty(n, np.complex128)
    e = np.empty((cap, n), np.complex128)
    e2 = np.empty((cap, n), np.complex128)
    kern = np.empty((cap, 2, m_len))  # each component's Dirichlet kernel, as subtracted
    old = np.empty(kmax)
    topv = np.empty(max(n_cand, 1))
    topi = np.empty(max(n_cand, 1), np.int64)
    fs = np.empty(kmax)
    gaps = np.empty(kmax)
    for b in range(b_len):
        yb = y[b]
        f = freqs[b]
        a = amps[b]
        for k in range(kmax):
            if k >= orders[b]:
                break
            # the stopping rule first: no padded spectrum for a last look
            if use_cfar and not _residual_detected(yn[b], f, a, k, tab_n, alpha, guard, train,
                                                   cells_c, cells, prefix):
                break
            if k + 1 > comp.shape[0]:  # before the kernels below are kept
                cap = min(kmax, 2 * comp.shape[0])
                comp = np.empty((cap, n), np.complex128)
                e = np.empty((cap, n), np.complex128)
                e2 = np.empty((cap, n), np.complex128)
                kern = np.empty((cap, 2, m_len))
            # the residual's padded spectrum: Y minus the k components found so far
            for m in range(m_len):
                spec[0, m] = yf[b, m].real
                spec[1, m] = yf[b, m].imag
            for j in range(k):
                _dirichlet_sub(spec, f[j], a[j], tab_m, n, kern[j], True)
            _residual_cost(yb, f, a, k, sig, yi)
            fk, ak = _search(spec, yi, m_len, n_cand, topv, topi, pw, peak)
            f[k] = fk
            a[k] = ak
            have[b, k] = True
            if k == 0:
                continue
            # the residual of all k + 1: the one just searched minus the new tone (the
            # subtractions _residual_cost would repeat, in its order)
            _signal(fk, ak, n, sig)
            cost = 0.0
            for t in range(n):
                d = yi[t] - sig[t]
                cost += d.real * d.real + d.imag * d.imag
            done_all = False
            polished = True  # comp and total are rebuilt on the first cycle
            for cycle in range(max_iter):
                for i in range(k + 1):
                    old[i] = f[i]
                if polished:  # else comp[i] and total still hold the last cycle's updates
                    for i in range(k + 1):
                        _signal(f[i], a[i], n, comp[i])
                    for t in range(n):
                        s = 0j
                        for i in range(k + 1):
                            s += comp[i, t]
                        total[t] = s
                if cycle == 0:  # spec holds Y minus components 0..k-1 (not k)
                    _dirichlet_sub(spec, f[k], a[k], tab_m, n, kern[k], True)
                for i in range(k + 1):
                    for t in range(n):
                        yi[t] = yb[t] - (total[t] - comp[i, t])
                    if cycle == 0:  # global search (Laribi 2017 eq 12): own component back in
                        # (f[i], a[i]) are still the ones its kernel was kept for
                        _dirichlet_add(spec, kern[i], a[i])
                        fi, ai = _search(spec, yi, m_len, n_cand, topv, topi, pw, peak)
                        if i < k:  # spec is rebuilt before the next global phase
                            _dirichlet_sub(spec, fi, ai, tab_m, n, spec, False)
                    else:
                        fi, ai = _refine(yi, f[i], f[i] - 1.0 / m_len, f[i] + 1.0 / m_len)
                    f[i] = fi
                    a[i] = ai
                    _signal(fi, ai, n, sig)
                    for t in range(n):
                        total[t] = total[t] - comp[i, t] + sig[t]
                        comp[i, t] = sig[t]
                n_iter[b] += 1
                polished = _closest_gap(f, k + 1, fs, gaps) < 2.0 / n
                settled = False
                if polished:  # the polish's own final residual energy
                    new, settled = _polish(yb, f, a, k + 1, r, r2, e, e2)
                else:  # the residual of the cycle's running model sum
                    new = 0.0
                    for t in range(n):
                        d = yb[t] - total[t]
                        new += d.real * d.real + d.imag * d.imag
                moved = 0.0
                for i in range(k + 1):
                    moved = max(moved, abs(f[i] - old[i]))
                if cycles_done(cost, new, tol, floor[b], moved, settled):
                    done_all = True
                    break
                cost = new
            if not done_all:
                converged[b] = False
        kk = 0
        for k in range(kmax):
            kk += have[b, k]
        cost_out[b] = _residual_cost(yb, f, a, kk, sig, r)  # the final model's residual


def _planar(z: np.ndarray) -> np.ndarray:
    """Complex (..., M) as float (..., 2, M): real parts, then imaginary parts."""
    return np.ascontiguousarray(np.stack([z.real, z.imag], axis=-2))


@functools.lru_cache(maxsize=16)
def _tables(m: int, n: int) -> np.ndarray:
    """``W^k`` and ``W^(k n mod m)`` for ``W = exp(-2j pi / m)``, ``k < m``, planar (4, m).

    Rows: real and imaginary parts of the first, then of the second (read-only).
    """
    k = np.arange(m)
    out = np.concatenate(
        [_planar(np.exp(-2j * np.pi * k / m)), _planar(np.exp(-2j * np.pi * ((k * n) % m) / m))]
    )
    out.setflags(write=False)
    return out


def relax_frames(
    flat: np.ndarray,
    orders: np.ndarray,
    kmax: int,
    *,
    n_fft: int,
    n_candidates: int,
    max_iter: int,
    tol: float,
    floor: np.ndarray,
    cfar: tuple[float, int, int] | None,
) -> tuple[np.ndarray, ...] | None:
    """Run the compiled RELAX on complex frames (B, N); None where numba is unavailable.

    Returns ``(freqs, amps, have, n_iter, converged, cost)`` as the numpy path builds them
    (``cost``: the residual energy of the final model).
    """
    if not _accel.available():
        return None
    import scipy.fft

    b, n = flat.shape
    flat = np.ascontiguousarray(flat, np.complex128)
    yf = scipy.fft.fft(flat, n=n_fft, axis=-1)
    tab_m = _tables(n_fft, n)
    if cfar is not None:
        yn = scipy.fft.fft(flat, axis=-1)
        tab_n = _tables(n, n)
        alpha, guard, train = cfar
    else:
        yn, tab_n = np.zeros((b, 1), np.complex128), np.zeros((4, 1))
        alpha, guard, train = 0.0, 0, 1
    freqs = np.zeros((b, kmax))
    amps = np.zeros((b, kmax), np.complex128)
    have = np.zeros((b, kmax), bool)
    n_iter = np.zeros(b, np.int64)
    converged = np.ones(b, bool)
    cost = np.empty(b)
    _frames(
        flat, yf, yn, tab_m, tab_n, orders.astype(np.int64), int(kmax), cfar is not None,
        float(alpha), int(guard), int(train), int(n_candidates), int(max_iter), float(tol),
        np.asarray(floor, float), freqs, amps, have, n_iter, converged, cost,
    )
    return freqs, amps, have, n_iter, converged, cost
