"""Compiled steps of one MIMO frame: the channels' summed power, Newton steps on peaks.

The kernels of :func:`radarloc.array.angle.periodogram_peak` and of the non-coherent sum
of :func:`radarloc.array.detect_mimo`; their numpy paths are those functions' own (tested
equal, ``tests/test_accel.py``). The frames' echoes are few and small, so numpy's cost is
the calls themselves: here each member's steps run in one loop; the power is one pass
over the map instead of four temporaries of its size.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _accel

__all__: list[str] = []


@_accel.kernel
def _parts(y, w, f, e):  # pragma: no cover
    """``(J, J', J'')`` of ``J(f) = sum_c |sum_n y[c, n] exp(-j w_n f)|^2``; ``e`` scratch (N,)."""
    c_n, n = y.shape
    for i in range(n):
        e[i] = complex(math.cos(w[i] * f), -math.sin(w[i] * f))
    j = g = h = 0.0
    for c in range(c_n):
        x0 = x1 = x2 = 0j
        for i in range(n):
            v = y[c, i] * e[i]
            x0 += v
            x1 += -1j * w[i] * v
            x2 += -(w[i] * w[i]) * v
        j += x0.real * x0.real + x0.imag * x0.imag
        g += 2.0 * (x0.real * x1.real + x0.imag * x1.imag)
        h += 2.0 * (x1.real * x1.real + x1.imag * x1.imag + x0.real * x2.real
                    + x0.imag * x2.imag)
    return j, g, h


@_accel.kernel
def _newton_peaks(y, w, f, step, iters):  # pragma: no cover
    """The numpy path's steps for each member ``k`` of ``y`` (K, C, N), ``f`` (K,) in place."""
    e = np.empty(y.shape[2], np.complex128)
    for k in range(y.shape[0]):
        fk = f[k]
        j, g, h = _parts(y[k], w, fk, e)
        for _ in range(iters):
            if h < 0:
                df = min(max(-g / h, -step), step)
            elif g > 0:
                df = step / 2
            elif g < 0:
                df = -step / 2
            else:  # np.sign(0) (a NaN too: the numpy path's NaN step is rejected)
                df = 0.0
            j1, g1, h1 = _parts(y[k], w, fk + df, e)
            if j1 < j:
                break
            fk, j, g, h = fk + df, j1, g1, h1
            if not abs(df) > 1e-7 * step:
                break
        f[k] = fk


@_accel.kernel(reassoc=True)
def _channel_power(cube):  # pragma: no cover
    """``sum_p |cube[p, d, r]|^2`` (P, D, R) -> (D, R), each term in double precision."""
    p_n, d_n, r_n = cube.shape
    out = np.zeros((d_n, r_n))
    for p in range(p_n):
        for d in range(d_n):
            for r in range(r_n):
                v = cube[p, d, r]
                re, im = np.float64(v.real), np.float64(v.imag)
                out[d, r] += re * re + im * im
    return out
