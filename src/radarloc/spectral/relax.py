"""RELAX: cyclic nonlinear least squares for a sum of sinusoids (Laribi 2017 eqs 8-13).

Li & Stoica's relaxation algorithm, batched over frames. Each component's frequency is the
maximiser of the periodogram of its own residual (Laribi 2017 eq 12), found by a zero-padded FFT
and then refined off the grid by a safeguarded Newton iteration; its amplitude is the
normalised DTFT at that frequency (eq 13). Components are added one at a time and the
cyclic updates run until the cost (eq 9) stops falling.
"""

from __future__ import annotations

import warnings
from typing import Literal

import numpy as np
import scipy.fft

from .. import _accel
from .._signal import unit_peak
from .._validation import as_int
from ..errors import ConvergenceWarning, ValidationError
from ..results import SpectralResult
from ._common import (
    as_samples,
    check_fs,
    check_order,
    pack,
    smooth_length,
)
from ._relax_kernel import cycles_done, relax_frames
from ._relax_polish import _component, _phasors, _polish
from ._relax_tones import _F_TOL, _quadratic_step
from .order import resolve_orders
from .peaks import cfar, cfar_factor

__all__ = ["relax"]


def _dtft(y: np.ndarray, f: np.ndarray, deriv: int) -> tuple[np.ndarray, ...]:
    """DTFT of rows ``y`` (B, N) at ``f`` (B, c) and its first ``deriv`` f-derivatives."""
    n = np.arange(y.shape[-1])
    e = _phasors(f, y.shape[-1], -1.0) * y[:, None, :]
    out = [e.sum(axis=-1)]
    w = -2j * np.pi * n
    for _ in range(deriv):
        e = e * w
        out.append(e.sum(axis=-1))
    return tuple(out)


def _refine(
    y: np.ndarray, f: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_iter: int = 60
) -> tuple[np.ndarray, np.ndarray]:
    """Maximise ``|Y(f)|^2`` from ``f`` (B, c) inside the bracket ``[lo, hi]``.

    Newton on ``P'(f) = 0`` kept inside a bracket that shrinks by the sign of ``P'``
    (bisection whenever Newton would leave it). Rows stop individually once their step is
    below 1e-13 cycles/sample, or a Newton step below ``sqrt(1e-17 / N)`` (quadratic
    convergence: the next one would be below 1e-17, see ``_relax_tones._quadratic_step``).
    Returns the frequencies and ``|Y(f)|^2``.
    """
    f, lo, hi = f.copy(), lo.copy(), hi.copy()
    quad = _accel.plain(_quadratic_step)(y.shape[-1])
    live = np.arange(f.shape[0])
    for _ in range(max_iter):
        fl = f[live]
        x0, x1, x2 = _dtft(y[live], fl, 2)
        g = 2.0 * (x0.conj() * x1).real
        h = 2.0 * ((x1.conj() * x1).real + (x0.conj() * x2).real)
        lo[live] = np.where(g > 0, fl, lo[live])
        hi[live] = np.where(g > 0, hi[live], fl)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = fl - g / h
        ok = (h < 0) & (newton >= lo[live]) & (newton <= hi[live])
        new = np.where(ok, newton, 0.5 * (lo[live] + hi[live]))
        f[live] = new
        # converged: a Newton step below tolerance, or a bracket narrower than it
        step = np.abs(new - fl)
        moving = np.where(ok, (step >= _F_TOL) & (step >= quad), hi[live] - lo[live] >= _F_TOL)
        moving = moving.any(axis=-1)
        live = live[moving]
        if live.size == 0:
            break
    (x0,) = _dtft(y, f, 0)
    return f, np.abs(x0) ** 2


def _real_gain(y: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Energy ``y^T P(f) y`` captured by the best real sinusoid at ``f`` (B,) in rows ``y``."""
    n = np.arange(y.shape[-1])
    ph = 2 * np.pi * f[:, None] * n
    c, s = np.cos(ph), np.sin(ph)
    bc, bs = (c * y).sum(-1), (s * y).sum(-1)
    gcc, gss, gcs = (c * c).sum(-1), (s * s).sum(-1), (c * s).sum(-1)
    det = gcc * gss - gcs**2
    safe = det > 1e-12 * np.maximum(gcc * gss, np.finfo(float).tiny)
    num = gss * bc**2 - 2 * gcs * bc * bs + gcc * bs**2
    return np.where(safe, num / np.where(safe, det, 1.0), bc**2 / np.maximum(gcc, 1e-300))


def _refine_real(y: np.ndarray, f: np.ndarray, half_width: float) -> np.ndarray:
    """Polish ``f`` (B,) to the maximiser of the exact real least-squares gain.

    Newton steps on central differences (step ``1e-4 / N``: truncation error ~1e-8
    relative), each clamped to ``half_width``; stops at 1e-13 cycles/sample.
    """
    h = 1e-4 / y.shape[-1]
    lo, hi = f - half_width, f + half_width
    for _ in range(8):
        jm, j0, jp = _real_gain(y, f - h), _real_gain(y, f), _real_gain(y, f + h)
        g = (jp - jm) / (2 * h)
        c = (jp - 2 * j0 + jm) / h**2
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(c < 0, -g / c, 0.0)
        new = np.clip(f + np.clip(step, -half_width, half_width), lo, hi)
        new = np.where(_real_gain(y, new) >= j0, new, f)
        done = np.abs(new - f).max(initial=0.0) < _F_TOL
        f = new
        if done:
            break
    return np.clip(f, 0.0, 0.5)


def _tone(y: np.ndarray, n_fft: int, n_cand: int, real: bool) -> tuple[np.ndarray, np.ndarray]:
    """Best single sinusoid in each row of ``y``: the highest refined periodogram peak.

    Refining the top ``n_cand`` grid peaks and keeping the best avoids the limit cycles a
    single grid peak can cause (its highest peak need not be the highest once refined).
    """
    p = np.abs(scipy.fft.fft(y, n=n_fft, axis=-1)) ** 2
    if real:
        p = p[:, : n_fft // 2 + 1]
    m = p.shape[-1]
    left, right = np.roll(p, 1, axis=-1), np.roll(p, -1, axis=-1)
    if real:
        left[:, 0] = -np.inf
        right[:, -1] = -np.inf
    key = np.where((p > left) & (p >= right), p, -np.inf)
    c = min(n_cand, m)
    idx = np.argpartition(-key, c - 1, axis=-1)[:, :c] if c < m else np.argsort(-key)[:, :c]
    found = np.isfinite(np.take_along_axis(key, idx, axis=-1))
    idx = np.where(found, idx, np.argmax(p, axis=-1)[:, None])
    # parabolic start on the log periodogram (Shishanov 2019 eq 24), then off-grid refinement
    tiny = np.finfo(float).tiny  # logs of the three samples only, not the whole spectrum
    ym = np.log(np.maximum(np.take_along_axis(p, (idx - 1) % m, axis=-1), tiny))
    y0 = np.log(np.maximum(np.take_along_axis(p, idx, axis=-1), tiny))
    yp = np.log(np.maximum(np.take_along_axis(p, (idx + 1) % m, axis=-1), tiny))
    den = ym - 2 * y0 + yp
    delta = np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, -1.0), 0.0)
    f0 = (idx + np.clip(delta, -0.5, 0.5)) / n_fft
    # a few Newton steps on every candidate pick the best; only that one is refined fully
    grid = idx / n_fft
    lo, hi = grid - 1.0 / n_fft, grid + 1.0 / n_fft
    # screen the candidates by the vertex of the log-parabola (the refined peak height to a
    # fraction of a per cent with 4x padding); only the best is refined
    pw = np.where(found, y0 - 0.25 * (ym - yp) * np.clip(delta, -0.5, 0.5), -np.inf)
    f = f0
    best = np.argmax(pw, axis=-1)[:, None]

    def pick(a: np.ndarray) -> np.ndarray:
        return np.take_along_axis(a, best, axis=-1)

    return _finish_tone(y, pick(f), pick(lo), pick(hi), n_fft, real)


def _tone_local(
    y: np.ndarray, f: np.ndarray, n_fft: int, real: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Re-estimate a component near its previous frequency ``f`` (B,): no FFT search.

    Used after the first cyclic sweep, once every component sits on its own peak; the
    maximiser within one padded bin of ``f`` is the same one the global search would find.
    """
    f = f[:, None]
    return _finish_tone(y, f, f - 1.0 / n_fft, f + 1.0 / n_fft, n_fft, real)


def _finish_tone(
    y: np.ndarray, f: np.ndarray, lo: np.ndarray, hi: np.ndarray, n_fft: int, real: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Refine one frequency per row (B, 1) inside its bracket; return (f, amplitude)."""
    n = y.shape[-1]
    f = _refine(y, f, lo, hi)[0][:, 0]
    if real:
        f = _refine_real(y, np.clip(np.abs((f + 0.5) % 1.0 - 0.5), 0.0, 0.5), 1.0 / n_fft)
    (x0,) = _dtft(y, f[:, None], 0)
    x0 = x0[:, 0]
    if not real:
        return f, x0 / n
    # least squares over exp(+-j w n) for real data: [N c*; c N][a; a*] = [X; X*]
    nn = np.arange(n)
    cc = np.exp(2j * np.pi * 2 * f[:, None] * nn).sum(axis=-1)
    det = n * n - np.abs(cc) ** 2
    safe = det > 1e-9 * n * n
    a = np.where(safe, (n * x0 - cc.conj() * x0.conj()) / np.where(safe, det, 1.0), x0 / (2 * n))
    return f, a


def _signals(f: np.ndarray, a: np.ndarray, n: int, real: bool) -> np.ndarray:
    """Each component's signal, shape (B, k, N)."""
    s = a[..., None] * _phasors(f, n)
    return 2.0 * s.real if real else s


def _numpy_frames(flat, orders, kmax, m, n_candidates, max_iter, tol, floor, use_cfar, pfa, real):
    """The numpy path of :func:`relax` over frames (B, N): (freqs, amps, have, n_iter, conv)."""
    b, n = flat.shape
    freqs = np.zeros((b, kmax))
    amps = np.zeros((b, kmax), np.complex128)
    have = np.zeros((b, kmax), bool)
    n_iter = np.zeros(b, np.int64)
    converged = np.ones(b, bool)
    growing = orders > 0
    for k in range(kmax):
        act = np.nonzero(growing & (orders > k))[0]
        if act.size == 0:
            break
        y = flat[act] - _component(freqs[act, :k], amps[act, :k], n, real)
        if use_cfar:
            cells = np.abs(np.fft.fft(y, axis=-1)) ** 2
            if real:
                cells = cells[:, : n // 2 + 1]
            hit = cfar(
                cells, pfa=pfa, guard=1, train=min(8, (cells.shape[-1] - 3) // 2), circular=not real
            ).detections.any(axis=-1)
            growing[act[~hit]] = False
            act = act[hit]
            y = y[hit]
            if act.size == 0:
                break
        f, a = _tone(y, m, n_candidates, real)
        freqs[act, k], amps[act, k], have[act, k] = f, a, True
        if k == 0:
            continue
        r = flat[act] - _component(freqs[act, : k + 1], amps[act, : k + 1], n, real)
        cost = np.einsum("bn,bn->b", r.conj(), r).real
        live = act
        for cycle in range(max_iter):
            old = freqs[live, : k + 1].copy()
            comp = _signals(freqs[live, : k + 1], amps[live, : k + 1], n, real)
            total = comp.sum(axis=1)
            for i in range(k + 1):
                yi = flat[live] - (total - comp[:, i])
                if cycle == 0:  # global search (Laribi 2017 eq 12) on the first sweep
                    f, a = _tone(yi, m, n_candidates, real)
                else:
                    f, a = _tone_local(yi, freqs[live, i], m, real)
                freqs[live, i], amps[live, i] = f, a
                new_i = _signals(f[:, None], a[:, None], n, real)[:, 0]
                total = total - comp[:, i] + new_i
                comp[:, i] = new_i
            n_iter[live] += 1
            # the joint polish only where components are closer than two resolution cells
            # (coordinate descent crawls there); separated ones converge in a cycle or two
            fk = np.sort(np.mod(freqs[live, : k + 1], 1.0), axis=-1)
            gaps = np.diff(np.concatenate([fk, fk[:, :1] + 1.0], axis=-1), axis=-1)
            is_close = gaps.min(axis=-1) < 2.0 / n
            close = live[is_close]
            settled = np.zeros(live.size, bool)
            if close.size:
                freqs[close, : k + 1], amps[close, : k + 1], settled[is_close] = _polish(
                    flat[close], freqs[close, : k + 1], amps[close, : k + 1], real
                )
            r = flat[live] - _component(freqs[live, : k + 1], amps[live, : k + 1], n, real)
            new = np.einsum("bn,bn->b", r.conj(), r).real
            moved = np.abs(freqs[live, : k + 1] - old).max(axis=-1)
            done = _accel.plain(cycles_done)(cost, new, tol, floor[live], moved, settled)
            cost = new[~done]
            live = live[~done]
            if live.size == 0:
                break
        else:
            converged[live] = False
    return freqs, amps, have, n_iter, converged


def relax(
    x: object,
    order: int | Literal["mdl", "aic", "cfar"] = 1,
    *,
    n_fft: int | None = None,
    max_iter: int = 200,
    tol: float = 1e-10,
    n_candidates: int = 3,
    max_order: int | None = None,
    pfa: float = 1e-6,
    fs: float = 1.0,
) -> SpectralResult:
    """RELAX estimate of ``K`` sinusoids in white noise, off the FFT grid (Laribi 2017 Sect 3.1).

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples; frames on the leading axes are processed together. Real input is modelled
        as real sinusoids (conjugate pairs).
    order : int or {'mdl', 'aic', 'cfar'}
        Number of components ``K``; a criterion of :func:`estimate_order`; or ``'cfar'``:
        add components while the residual's periodogram has a CA-CFAR detection at ``pfa``
        (up to ``max_order``).
    n_fft : int, optional
        Length of the zero-padded FFT for the coarse search; default the smallest
        ``2^a 3^b 5^c >= 4 N`` (:func:`~radarloc.spectral._common.smooth_length`).
    max_iter : int
        Cyclic iterations allowed per added component.
    tol : float
        Practical convergence (Li 1998): stop when the relative fall of the cost (eq 9) in
        one cycle is below ``tol``, when the largest frequency change is below 1e-13
        cycles/sample, when the cost vanishes (noise-free data), or when the cycle's joint
        polish (components closer than two cells) has settled: a stationary point of the
        cost in all frequencies and amplitudes, which further one-component updates keep.
    n_candidates : int
        Highest grid peaks refined in each search; the best is kept.
    max_order : int, optional
        Cap on ``K`` for ``order='cfar'``; default ``N // 4`` (``N // 2`` for complex
        samples). The result has as many slots as the largest order found (at least one).
    pfa : float
        False-alarm probability per cell of the ``'cfar'`` stopping rule.
    fs : float
        Sample rate: frequencies come back in its unit.

    Returns
    -------
    SpectralResult
        ``n_iter`` counts cyclic iterations over all added components. ``converged`` is
        False where the cycles ran into ``max_iter`` and no joint fit from a subspace start
        settled at a lower cost (a :class:`ConvergenceWarning` is issued), and where the
        residual keeps a component within four cells of the fitted ones (the fit is not
        the data's there: a local minimum, or more tones than the order; no warning). The
        subspace restarts and this check run for complex samples with a fixed order or a
        criterion (``'cfar'`` grows the model until its residual has no detection), the
        restarts on frames of up to 1024 samples.

    Notes
    -----
    Model and cost (Laribi 2017 eqs 8-9): ``y[n] = sum_k a_k exp(2j pi f_k n) + e[n]``,
    ``C = || y - sum_k a_k w(f_k) ||^2``. With the other components fixed, the update of
    component ``k`` from ``y_k = y - sum_{i != k} a_i w(f_i)`` (eq 11) is
    ``f_k = argmax_f |w(f)^H y_k|^2`` (eq 12) and ``a_k = w(f_k)^H y_k / N`` (eq 13). The
    maximiser is found on an ``n_fft`` grid (the first sweep after adding a component; later
    sweeps search within one padded bin of the current value, where the global maximiser
    then lies), then by Newton's method on the derivative of the
    periodogram (analytic first and second derivatives) to 1e-13 cycles/sample, so the
    estimate is the least-squares (maximum-likelihood) one and reaches the Cramer-Rao bound at
    moderate SNR. For real data the search uses the periodogram of the real residual and the
    frequency is then polished to the maximiser of the exact real-sinusoid least-squares gain
    (``cos`` and ``sin`` basis); the amplitude is the least-squares fit of the conjugate
    pair.

    References
    ----------
    J. Li and P. Stoica, "Efficient mixed-spectrum estimation with applications to target
    feature extraction", IEEE Trans. SP 44(2), 1996, doi:10.1109/78.485923.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.spectral import relax
    >>> n = np.arange(64)
    >>> x = np.exp(2j * np.pi * 0.200 * n) + 0.5 * np.exp(2j * np.pi * 0.208 * n)
    >>> r = relax(x, 2)
    >>> np.round(r.frequencies, 6).tolist()
    [0.2, 0.208]
    """
    xs = as_samples(x, min_samples=4)
    fs = check_fs(fs)
    real = xs.dtype.kind == "f"
    n = xs.shape[-1]
    batch = xs.shape[:-1]
    flat = xs.reshape(-1, n)
    b = flat.shape[0]
    flat, scale = unit_peak(flat)
    cap = n // 4 if real else n // 2
    as_int("max_iter", max_iter)
    as_int("n_candidates", n_candidates)
    if not (isinstance(tol, (int, float)) and 0 <= tol < 1):
        raise ValidationError(f"tol={tol!r} must be a number in [0, 1)")
    m = smooth_length(4 * n) if n_fft is None else as_int("n_fft", n_fft, n)
    use_cfar = order == "cfar"
    if use_cfar:
        kmax = (
            cap
            if max_order is None
            else check_order(max_order, n_samples=n, max_order=cap, method="relax")
        )
        orders = np.full(b, kmax)
    else:
        orders, kmax = resolve_orders(flat, order, cap=cap, method="relax")

    energy = np.einsum("bn,bn->b", flat.conj(), flat).real
    floor = 1e-26 * np.maximum(energy, np.finfo(float).tiny)
    train = min(8, ((n // 2 + 1 if real else n) - 3) // 2)
    fast = None
    if not real and (not use_cfar or train >= 1):
        fast = relax_frames(
            flat,
            orders,
            kmax,
            n_fft=m,
            n_candidates=n_candidates,
            max_iter=max_iter,
            tol=tol,
            floor=floor,
            cfar=(cfar_factor(pfa, 2 * train), 1, train) if use_cfar else None,
        )
    if fast is None:
        fast = _numpy_frames(
            flat, orders, kmax, m, n_candidates, max_iter, tol, floor, use_cfar, pfa, real
        )
        fast = (*fast, None)
    freqs, amps, have, n_iter, converged, cost = fast
    if use_cfar:  # slots beyond the largest order found stay empty: drop them
        used = max(int(have.sum(axis=-1).max(initial=0)), 1)
        freqs, amps, have = freqs[:, :used], amps[:, :used], have[:, :used]
    if cost is None:  # the numpy path: the final model's residual (the kernel returns it)
        model = _component(np.where(have, freqs, 0.0), np.where(have, amps, 0.0), n, real)
        res = flat - model
        cost = np.einsum("bn,bn->b", res.conj(), res).real
    suspect = np.zeros(b, bool)
    # order='cfar' grew the model until the residual held no detection: its own check
    if not real and kmax >= 2 and not use_cfar:
        from ._relax_restarts import subspace_starts

        freqs, amps, cost, replaced, suspect = subspace_starts(flat, freqs, amps, have, cost)
        converged = converged | replaced  # a settled joint fit from ESPRIT has converged
    if not converged.all():
        warnings.warn(
            f"relax: {int((~converged).sum())} of {b} frames reached max_iter={max_iter} "
            "before practical convergence",
            ConvergenceWarning,
            stacklevel=2,
        )
    # no warning for these: a fixed order below the tones present (a probe of orders, a
    # cluster the bandwidth cannot split) is a common, deliberate use
    converged = converged & ~suspect
    with np.errstate(over="ignore"):  # a residual energy beyond float64 is inf
        cost = cost * scale**2
    amps = amps * scale[:, None]
    return pack(
        "relax",
        batch,
        freqs,
        amps,
        np.zeros_like(freqs),
        have,
        cost,
        fs=fs,
        real=real,
        n_iter=np.maximum(n_iter, 1),
        converged=converged,
    )
