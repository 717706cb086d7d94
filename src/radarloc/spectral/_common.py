"""Machinery shared by the spectral estimators (private module).

Sample validation, model-order arguments, least-squares amplitudes, the Hankel matrix of the
subspace methods and the packing of per-frame components into a :class:`SpectralResult`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from .._signal import as_samples
from .._validation import check_positive
from ..errors import ValidationError
from ..limits import check_bytes
from ..results import SpectralResult

__all__ = [
    "as_samples",
    "check_order",
    "order_names",
    "CRITERIA",
    "fit_amplitudes",
    "hankel",
    "pack",
    "select_real",
]


@functools.lru_cache(maxsize=64)
def smooth_length(n: int) -> int:
    """The smallest ``2^a 3^b 5^c >= n``: the zero-padded FFT length of a coarse search.

    ``scipy.fft.next_fast_len`` also returns lengths with factors 7 and 11, whose butterflies
    are slower: for a 1601-point sweep padded 4x it gives 6468 = 2^2 3 7^2 11, whose FFT is
    much slower than one of 6480 = 2^4 3^4 5, which has only 0.2 % more bins.
    """
    best = 1 << max(int(n) - 1, 0).bit_length()  # the next power of two
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            p = p35
            while p < n:
                p *= 2
            best = min(best, p)
            p35 *= 3
        p5 *= 5
    return best


#: Information criteria an order may name (:func:`radarloc.spectral.estimate_order`).
CRITERIA: tuple[str, ...] = ("mdl", "aic")


def order_names(method: str) -> tuple[str, ...]:
    """The names an estimator's ``order`` may take: the criteria, and ``'cfar'`` for RELAX."""
    return CRITERIA + (("cfar",) if method == "relax" else ())


def check_order(order: object, *, n_samples: int, max_order: int, method: str) -> int:
    """Check a fixed model order ``K`` against what ``n_samples`` can support."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise ValidationError(
            f"order={order!r} must be a positive integer or one of {order_names(method)}"
        )
    k = int(order)
    if k < 1:
        raise ValidationError(f"order={k} must be >= 1")
    if k > max_order:
        raise ValidationError(
            f"order={k} is more components than {method} can estimate from {n_samples} samples "
            f"(at most {max_order})"
        )
    return k


def check_fs(fs: object) -> float:
    """Validate the sample rate used to express frequencies."""
    return check_positive("fs", fs)


def hankel(x: np.ndarray, rows: int) -> np.ndarray:
    """Hankel data matrices ``H[..., i, j] = x[..., i + j]``, shape (..., rows, N - rows + 1).

    A read-only strided view (no copy).
    """
    n = x.shape[-1]
    cols = n - rows + 1
    view = np.lib.stride_tricks.sliding_window_view(x, cols, axis=-1)
    return view[..., :rows, :]


def fit_amplitudes(x: np.ndarray, z: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, ...]:
    """Least-squares complex amplitudes of poles ``z`` and the residual energy.

    Parameters
    ----------
    x : ndarray, shape (B, N)
    z : ndarray of complex, shape (B, K)
    valid : ndarray of bool, shape (B, K)

    Returns
    -------
    a : ndarray of complex, shape (B, K) (0 where not valid)
    cost : ndarray, shape (B,)
    """
    n = np.arange(x.shape[-1])
    zz = np.where(valid, z, 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v = np.where(valid[:, None, :], zz[:, None, :] ** n[None, :, None], 0.0)  # (B, N, K)
    v = np.nan_to_num(v, nan=0.0, posinf=0.0, neginf=0.0)
    a = np.einsum("bkn,bn->bk", np.linalg.pinv(v), x.astype(np.complex128))
    a = np.where(valid, a, 0.0)
    r = x - np.einsum("bnk,bk->bn", v, a)
    return a, np.einsum("bn,bn->b", r.conj(), r).real


def select_real(z: np.ndarray, valid: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Keep the ``k`` poles of upper-half-plane angle from ``2k`` fitted to real data.

    Poles with ``angle(z) >= 0`` are kept in order of appearance (callers order them by
    strength); ``z`` of shape (B, 2k) becomes (B, k).
    """
    upper = valid & (np.angle(z) >= -1e-12)
    order = np.argsort(~upper, axis=-1, kind="stable")[:, :k]
    zk = np.take_along_axis(z, order, axis=-1)
    vk = np.take_along_axis(upper, order, axis=-1)
    return zk, vk


def real_amplitudes(x: np.ndarray, z: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, ...]:
    """Amplitudes of conjugate-pair components ``a z^n + conj(a z^n)`` for real ``x``."""
    k = z.shape[-1]
    zz = np.concatenate([z, z.conj()], axis=-1)
    vv = np.concatenate([valid, valid], axis=-1)
    a, cost = fit_amplitudes(x, zz, vv)
    return a[:, :k], cost


def pack(
    method: str,
    batch_shape: tuple[int, ...],
    freqs: np.ndarray,
    amps: np.ndarray,
    damping: np.ndarray,
    valid: np.ndarray,
    cost: np.ndarray,
    *,
    fs: float,
    real: bool,
    n_iter: np.ndarray | None = None,
    converged: np.ndarray | None = None,
) -> SpectralResult:
    """Sort components strongest first, NaN the invalid slots and freeze the result.

    ``freqs`` and ``damping`` are per sample (cycles/sample, nepers/sample), shape (B, K).
    A component of exactly zero amplitude is not reported: it explains nothing and its
    frequency is arbitrary (an all-zero frame, a dead channel, gave RELAX's fixed-order
    search K such tones and the periodogram of real samples one at DC).
    """
    valid = valid & (amps != 0)
    b, k = freqs.shape
    if real:
        freqs = np.abs((freqs + 0.5) % 1.0 - 0.5)
    else:
        freqs = freqs % 1.0
    key = np.where(valid, -np.abs(amps), np.inf)
    order = np.argsort(key, axis=-1, kind="stable")

    rows = np.arange(b)[:, None]

    def take(a: np.ndarray) -> np.ndarray:  # take_along_axis, without its generic overhead
        return a[rows, order]

    freqs, amps, damping, valid = take(freqs), take(amps), take(damping), take(valid)
    nan = np.where(valid, 1.0, np.nan)
    shape = (*batch_shape, k)

    def out(a: np.ndarray, dtype: object = None) -> np.ndarray:
        arr = np.array(a.reshape(shape), dtype=dtype, copy=True)
        arr.setflags(write=False)
        return arr

    def per_frame(a: np.ndarray, dtype: object) -> np.ndarray:
        arr = np.array(np.reshape(a, batch_shape), dtype=dtype, copy=True)
        arr.setflags(write=False)
        return arr

    return SpectralResult(
        frequencies=out(freqs * fs * nan),
        amplitudes=out(np.where(valid, amps, np.nan + 0j), np.complex128),
        damping=out(damping * fs * nan),
        valid=out(valid, bool),
        cost=per_frame(cost, np.float64),
        n_iter=per_frame(np.ones(b, int) if n_iter is None else n_iter, np.int64),
        converged=per_frame(np.ones(b, bool) if converged is None else converged, bool),
        method=method,
        fs=fs,
        real=real,
    )


def by_order(
    orders: np.ndarray,
    kmax: int,
    solve: Callable[[np.ndarray, int], tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray]:
    """Run ``solve(index, k) -> (z, valid)`` on groups of frames that share a model order.

    Returns poles and validity padded to ``kmax`` slots, shape (B, kmax).
    """
    b = orders.shape[0]
    z = np.zeros((b, kmax), np.complex128)
    valid = np.zeros((b, kmax), bool)
    for k in np.unique(orders):
        idx = np.nonzero(orders == k)[0]
        if k == 0:
            continue
        zk, vk = solve(idx, int(k))
        z[idx, : zk.shape[-1]] = zk
        valid[idx, : zk.shape[-1]] = vk
    return z, valid


def finish_poles(
    method: str,
    flat: np.ndarray,
    batch: tuple[int, ...],
    orders: np.ndarray,
    kmax: int,
    poles: Callable[[np.ndarray, int], np.ndarray],
    *,
    fs: float,
) -> SpectralResult:
    """Shared tail of the subspace methods: poles per order group -> amplitudes -> result.

    ``poles(frames, p)`` returns ``p`` poles for each of the given frames (B', N), shape
    (B', p). Real data are fitted with ``2 K`` poles; the ``K`` strongest with a
    non-negative angle are kept and refitted as conjugate pairs.
    """
    real = flat.dtype.kind == "f"

    def solve(idx: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        frames = flat[idx]
        z = poles(frames, 2 * k if real else k)
        v = np.isfinite(z) & (z != 0)
        z = np.where(v, z, 0.0)
        if not real:
            return z, v
        a, _ = fit_amplitudes(frames, z, v)
        rank = np.argsort(np.where(v, -np.abs(a), np.inf), axis=-1, kind="stable")
        z, v = np.take_along_axis(z, rank, axis=-1), np.take_along_axis(v, rank, axis=-1)
        return select_real(z, v, k)

    z, valid = by_order(orders, kmax, solve)
    if real:
        amps, cost = real_amplitudes(flat, z, valid)
    else:
        amps, cost = fit_amplitudes(flat, z, valid)
    with np.errstate(divide="ignore"):
        damping = np.where(valid, -np.log(np.where(valid, np.abs(z), 1.0)), 0.0)
    freqs = np.where(valid, np.angle(z) / (2 * np.pi), 0.0)
    return pack(method, batch, freqs, amps, damping, valid, cost, fs=fs, real=real)


def check_svd_size(what: str, b: int, r: int, c: int, p: int, *, n: int | None = None) -> bool:
    """Refuse factorising ``b`` data matrices of ``r x c`` beyond the memory limit.

    Returns whether :func:`principal_right` takes the full SVD (else the truncated one). A
    full SVD copies the whole batch and needs about as much again in workspace; the
    truncated one copies one matrix at a time. ``n``: the samples (default ``r + c - 1``).
    """
    small = min(r, c)
    # make bench's "SVD choice" row: the truncated SVD wins from ~100 columns while the
    # components are at most a third of them
    full = small < 96 or 3 * p >= small
    need = 16.0 * r * c * (3 * b if full else 2)
    check_bytes(
        f"{what} on {r + c - 1 if n is None else n} samples (a {r} x {c} data matrix)", need,
        "use fewer samples (decimate, or a window of the sweep), a smaller prediction order, "
        "rows or pencil, or method='relax' or 'fft' (O(N log N))",
    )
    return full


def principal_right(y: np.ndarray, p: int, *, what: str = "the estimator") -> np.ndarray:
    """The ``p`` principal right singular vectors of each matrix (B, r, c), as (B, c, p).

    Matrices of a hundred columns or more with few components use a truncated Lanczos SVD
    (`scipy.sparse.linalg.svds`): four times faster than LAPACK's full SVD at 256 samples
    and two components, many times at 1601 points. Small ones, or many components, use the
    full SVD, which is faster there (:func:`check_svd_size` decides). ``y`` is usually a strided
    Hankel view: the memory its factorisation needs is checked first (``what`` names the
    caller in the message).
    """
    b, r, c = y.shape
    full = check_svd_size(what, b, r, c, p)
    if full:
        _, _, vh = np.linalg.svd(y, full_matrices=False)
        return np.swapaxes(vh[:, :p, :], -1, -2)
    import scipy.sparse.linalg

    out = np.empty((b, c, p), np.complex128)
    for i in range(b):
        # deterministic start vector, so results do not depend on a global random state
        v0 = np.ones(min(r, c), np.complex128)
        _, sv, vh = scipy.sparse.linalg.svds(np.ascontiguousarray(y[i]), k=p, v0=v0, tol=1e-12)
        order = np.argsort(-sv)
        out[i] = vh[order].T
    return out


def shift_invariant_poles(w: np.ndarray) -> np.ndarray:
    """Poles from a basis ``w`` (B, L, p) of a Vandermonde column space: eig(pinv(W_) W^)."""
    phi = np.linalg.pinv(w[:, :-1, :]) @ w[:, 1:, :]
    return np.linalg.eigvals(phi)
