"""Straightforward reference implementations the benchmarks time ours against.

These are deliberately plain (what a careful engineer writes first). They are not part of
the package and not used by it.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.optimize


def relax_reference(x: np.ndarray, k: int, *, n_fft: int | None = None, tol: float = 1e-6):
    """Per-frame RELAX: zero-padded FFT coarse peak, bounded scalar refinement of each
    frequency (``minimize_scalar``, xatol 1e-8), cyclic updates to a 1e-6 relative cost
    change. ``x`` is (B, N); returns frequencies (B, k) in cycles/sample.
    """
    b, n = x.shape
    m = n_fft or 4 * n
    idx = np.arange(n)
    out = np.zeros((b, k))
    for row in range(b):
        y = x[row]
        f = np.zeros(k)
        a = np.zeros(k, complex)

        def fit(res):
            spec = np.abs(np.fft.fft(res, m)) ** 2
            j = int(np.argmax(spec))

            def neg(ff):
                return -(abs(np.exp(-2j * np.pi * ff * idx) @ res) ** 2)

            r = scipy.optimize.minimize_scalar(
                neg,
                bounds=((j - 1) / m, (j + 1) / m),
                method="bounded",
                options={"xatol": 1e-8},
            )
            ff = r.x
            return ff, (np.exp(-2j * np.pi * ff * idx) @ res) / n

        def model(skip=None, f=f, a=a):
            s = np.zeros(n, complex)
            for i in range(k):
                if i != skip and a[i] != 0:
                    s += a[i] * np.exp(2j * np.pi * f[i] * idx)
            return s

        for kk in range(k):
            f[kk], a[kk] = fit(y - model())
            cost = np.inf
            for _ in range(100):
                for i in range(kk + 1):
                    a[i] = 0
                    f[i], a[i] = fit(y - model(skip=i))
                new = float(np.sum(np.abs(y - model()) ** 2))
                if abs(cost - new) <= tol * new:
                    break
                cost = new
        out[row] = np.mod(f, 1.0)
    return out


def matrix_pencil_reference(x: np.ndarray, k: int) -> np.ndarray:
    """Full-SVD matrix pencil (L = N/3), frequencies (B, k)."""
    b, n = x.shape
    lp = n // 3
    out = np.zeros((b, k))
    for row in range(b):
        y = np.lib.stride_tricks.sliding_window_view(x[row], lp + 1)[: n - lp]
        _, _, vh = np.linalg.svd(y, full_matrices=False)
        w = vh[:k].T
        z = np.linalg.eigvals(np.linalg.pinv(w[:-1]) @ w[1:])
        out[row] = np.mod(np.angle(z) / (2 * np.pi), 1.0)
    return out


def esprit_covariance_reference(x: np.ndarray, k: int) -> np.ndarray:
    """Textbook ESPRIT: forward-backward covariance of length-N/2 windows, eigh, LS shift.

    Frequencies (B, k). The plain route of open-source DOA packages: one dense Hermitian
    eigendecomposition of an M x M covariance per frame.
    """
    b, n = x.shape
    m = n // 2
    j = np.eye(m)[::-1]
    out = np.zeros((b, k))
    for row in range(b):
        snaps = np.lib.stride_tricks.sliding_window_view(x[row], m).T  # (M, N - M + 1)
        r = snaps @ snaps.conj().T / snaps.shape[1]
        r = 0.5 * (r + j @ r.conj() @ j)
        _, v = np.linalg.eigh(r)
        es = v[:, -k:]
        z = np.linalg.eigvals(np.linalg.pinv(es[:-1]) @ es[1:])
        out[row] = np.mod(np.angle(z) / (2 * np.pi), 1.0)
    return out


def two_circles_reference(r1: np.ndarray, r2: np.ndarray, d: float):
    """Plain numpy 'two circles' (000 eq 4) with temporaries, sensors at 0 and d."""
    x = (r1**2 - r2**2 + d**2) / (2 * d)
    y = np.sqrt(np.maximum(r1**2 - x**2, 0.0))
    return x, y


def memcpy_floor(src: np.ndarray, dst: np.ndarray) -> None:
    """Copy one buffer as large as the bytes a closed form reads and writes (``memcpy``).

    glibc switches to streaming (non-temporal) stores for copies above a threshold (3/4
    of the last-level cache per thread; ~110 MB on the 300 MB L3 of the benchmark machine,
    where larger copies ran 1.6x faster): they skip the read-for-ownership a plain store to
    memory pays, so this is the stricter floor, one no compiled loop with plain stores reaches.
    """
    np.copyto(dst, src)


def _copy_loop1(a, b, pts, valid):  # pragma: no cover - numba
    for i in range(a.shape[0]):  # one slot (a loop over slots inside kept it scalar)
        p = a[i]
        q = b[i]
        pts[0, 0, i] = p
        pts[0, 1, i] = q
        valid[0, i] = p > q
    return 0


def _copy_loop2(a, b, pts, valid):  # pragma: no cover - numba
    for i in range(a.shape[0]):
        p = a[i]
        q = b[i]
        pts[0, 0, i] = p
        pts[0, 1, i] = q
        pts[1, 0, i] = q
        pts[1, 1, i] = p
        valid[0, i] = p > q
        valid[1, i] = p < q
    return 0


def _copy_rows(a, b, pts, valid):
    for s in range(pts.shape[0]):
        np.copyto(pts[s, 0], a)
        np.copyto(pts[s, 1], b)
        np.greater(a, b, out=valid[s])
    return 0


@functools.lru_cache(maxsize=1)
def copy_loop_setup():
    """The memory-copy loop of a closed form: ``fn(a, b, pts, valid)``, and its kind.

    It reads the two input arrays once and writes every element of the same planar output
    arrays once (``pts`` (K, 2, N) float64, ``valid`` (K, N) bool), with no arithmetic: the
    issue's "memory-copy loop of the same bytes", same arrays and streams as the kernel.
    Compiled where numba is installed (plain stores, vectorised), else one numpy copy a row.
    """
    from radarloc import _accel

    if not _accel.available():
        return _copy_rows, "numpy row copies"
    import numba

    def jit(f):  # the kernels' options (radarloc._accel.kernel), uncached
        return numba.njit(nogil=True, error_model="numpy")(f)

    loops = {1: jit(_copy_loop1), 2: jit(_copy_loop2)}

    def fn(a, b, pts, valid):
        return loops[pts.shape[0]](a, b, pts, valid)

    return fn, "compiled loop"


def relax_reference_batched(
    x: np.ndarray, k: int, *, n_fft: int | None = None, tol: float = 1e-6, max_iter: int = 100
):
    """Batched straightforward RELAX: all frames at once, one grid peak per search,
    golden-section refinement (vectorised over frames) to 1e-8 cycles/sample, cyclic
    updates to a 1e-6 relative cost change; each frame leaves the cycles when its own cost
    has converged (what a careful batched version does: waiting for the slowest frame of
    the batch made the first version of this reference ~20x slower). ``x`` is (B, N);
    frequencies (B, k)."""
    b, n = x.shape
    m = n_fft or 4 * n
    idx = np.arange(n)
    gr = (np.sqrt(5) - 1) / 2

    def power(res, f):
        return np.abs(np.einsum("bn,bn->b", np.exp(-2j * np.pi * f[:, None] * idx), res)) ** 2

    def fit(res):
        j = np.argmax(np.abs(np.fft.fft(res, m, axis=-1)), axis=-1)
        lo, hi = (j - 1) / m, (j + 1) / m
        c, d = hi - gr * (hi - lo), lo + gr * (hi - lo)
        pc, pd = power(res, c), power(res, d)
        while (hi - lo).max() > 1e-8:
            left = pc > pd
            hi = np.where(left, d, hi)
            lo = np.where(left, lo, c)
            c2 = hi - gr * (hi - lo)
            d2 = lo + gr * (hi - lo)
            c, d = c2, d2
            pc, pd = power(res, c), power(res, d)
        f = 0.5 * (lo + hi)
        a = np.einsum("bn,bn->b", np.exp(-2j * np.pi * f[:, None] * idx), res) / n
        return f, a

    f = np.zeros((b, k))
    a = np.zeros((b, k), complex)

    def model(rows, skip=None, upto=k):
        s = np.zeros((rows.size, n), complex)
        for i in range(upto):
            if i != skip:
                s += a[rows, i : i + 1] * np.exp(2j * np.pi * f[rows, i : i + 1] * idx)
        return s

    every = np.arange(b)
    for kk in range(k):
        f[:, kk], a[:, kk] = fit(x - model(every, upto=kk))
        live = every
        cost = np.full(b, np.inf)
        for _ in range(max_iter):
            for i in range(kk + 1):
                f[live, i], a[live, i] = fit(x[live] - model(live, skip=i, upto=kk + 1))
            new = np.sum(np.abs(x[live] - model(live, upto=kk + 1)) ** 2, axis=-1)
            done = np.abs(cost - new) <= tol * new
            cost = new[~done]
            live = live[~done]
            if live.size == 0:
                break
    return np.mod(f, 1.0)


def spectrum_modcovar(x: np.ndarray, k: int, order: int = 32) -> np.ndarray:
    """The 'spectrum' package's modified covariance AR estimate, then the ``k`` roots of the
    prediction polynomial nearest the unit circle (shared/NOTES.md: its best on tones).
    ``x`` (B, N); frequencies (B, k)."""
    import spectrum

    out = np.zeros((x.shape[0], k))
    for row in range(x.shape[0]):
        a, _ = spectrum.modcovar(x[row], order)
        z = np.roots(np.r_[1.0, a])
        z = z[np.argsort(-np.abs(z))[:k]]
        out[row] = np.mod(np.angle(z) / (2 * np.pi), 1.0)
    return out


def spectrum_music(x: np.ndarray, k: int, order: int = 20, nfft: int = 4096) -> np.ndarray:
    """The 'spectrum' package's MUSIC pseudo-spectrum (``pmusic``, its own frequency axis),
    the ``k`` highest peaks refined by a 3-point parabola. ``x`` (B, N); frequencies (B, k).
    (Its axis is about a bin low and it ignores samples after index 100 + order: the
    package's defects, shared/NOTES.md, measured as they are.)"""
    import spectrum

    out = np.zeros((x.shape[0], k))
    for row in range(x.shape[0]):
        p = spectrum.pmusic(x[row], order, NSIG=k, NFFT=nfft)
        p()
        psd = np.log(np.maximum(np.asarray(p.psd, float), 1e-300))
        fr = np.asarray(p.frequencies(), float)
        left, right = np.roll(psd, 1), np.roll(psd, -1)
        peaks = np.nonzero((psd > left) & (psd >= right))[0]
        peaks = peaks[np.argsort(-psd[peaks])[:k]]
        den = left[peaks] - 2 * psd[peaks] + right[peaks]
        safe = np.where(den < 0, den, -1.0)
        delta = np.where(den < 0, 0.5 * (left[peaks] - right[peaks]) / safe, 0.0)
        step = fr[1] - fr[0]
        found = fr[peaks] + np.clip(delta, -0.5, 0.5) * step
        out[row, : found.size] = np.mod(found, 1.0)
        out[row, found.size :] = np.nan
    return out


def mimo_frame_reference(x: np.ndarray, *, guard: int = 2, train: int = 8, pfa: float = 1e-6,
                         n_angle: int = 64):
    """One TDM-MIMO frame as the open-source TI toolchains process it: (P, M, N) -> peaks.

    Hann range FFT, Hann Doppler FFT (centred), non-coherent sum over channels, CA-CFAR
    along range on every Doppler row (np.convolve of the training kernel), 3 x 3 local
    maxima, and a zero-padded angle FFT of each detected cell's channels (no TDM phase
    correction, no interpolation). Returns ``(doppler_bin, range_bin, angle_bin)`` rows.
    """
    p, m, n = x.shape
    rfft = np.fft.fft(x * np.hanning(n + 1)[:-1], axis=-1)
    rd = np.fft.fftshift(np.fft.fft(rfft * np.hanning(m + 1)[:-1, None], axis=1), axes=1)
    power = np.sum(np.abs(rd) ** 2, axis=0)
    kernel = np.r_[np.ones(train), np.zeros(2 * guard + 1), np.ones(train)] / (2 * train)
    alpha = 2 * train * (pfa ** (-1 / (2 * train)) - 1)
    padded = np.pad(power, ((0, 0), (guard + train, guard + train)), mode="reflect")
    noise = np.array([np.convolve(row, kernel, mode="valid") for row in padded])
    det = power > alpha * noise
    big = np.pad(power, 1, mode="wrap")
    top = np.ones_like(det)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy or dx:
                top &= power >= big[1 + dy : 1 + dy + m, 1 + dx : 1 + dx + n]
    out = []
    for d, r in np.argwhere(det & top):
        spec = np.fft.fftshift(np.fft.fft(rd[:, d, r], n_angle))
        out.append((d, r, int(np.argmax(np.abs(spec)))))
    return np.array(out, int).reshape(-1, 3)
