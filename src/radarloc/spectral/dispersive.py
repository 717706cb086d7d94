"""One echo of a lossy, dispersive line: a delay that drifts and an amplitude that falls.

A reflection seen through a microstrip or coaxial line is not ``a exp(-2j pi f tau)``: its
effective permittivity rises with frequency (dispersion: the group delay drifts across the
band) and its loss grows (skin effect, dielectric). A sum of exponentials imitates such an
echo with a cluster: the echo and weaker parts a fraction of a resolution cell or more away.
The model here gives the echo those freedoms, a phase and a log-amplitude smooth in
frequency,

.. math::

    S(f) = a \\exp\\bigl(-2 j \\pi f \\tau - j (\\pi \\beta \\Delta^2 + \\gamma \\Delta^3)
           - \\alpha_1 \\Delta - \\alpha_2 \\Delta^2\\bigr), \\qquad \\Delta = f - f_c,

``tau`` the group delay at the band's centre ``f_c``, ``beta`` its drift (s/Hz) and
``gamma`` its curvature, ``alpha_1`` and ``alpha_2`` the loss's slope and curvature (a
skin-effect loss grows as ``sqrt(f)``, a dielectric one as ``f``), and
:func:`fit_dispersive` fits it (the amplitude by linear least squares, the rest by
Levenberg-Marquardt from the exponential model's echo).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DispersiveEcho", "fit_dispersive"]


@dataclass(frozen=True)
class DispersiveEcho:
    """A fitted dispersive echo.

    ``amplitude`` (at the band's centre), ``delay`` (s, the group delay at the centre),
    ``drift`` (s/Hz), ``loss`` (the loss's slope, Np/Hz) and ``residual`` (the
    root-mean-square misfit per point).
    """

    amplitude: complex
    delay: float
    drift: float
    loss: float
    residual: float


def _model(f: np.ndarray, fc: float, p: np.ndarray) -> np.ndarray:
    tau, beta, gamma, alpha, alpha2 = p
    df = f - fc
    phase = 2 * np.pi * f * tau + np.pi * beta * df**2 + gamma * df**3
    return np.exp(-1j * phase - alpha * df - alpha2 * df**2)


def fit_dispersive(s: np.ndarray, f: np.ndarray, delay: float, *, iterations: int = 30):
    """Fit one dispersive echo to ``s`` (complex, at frequencies ``f``) from ``delay`` (s).

    Returns
    -------
    DispersiveEcho
    """
    import scipy.optimize

    s, f = np.asarray(s, complex), np.asarray(f, float)
    fc, span = 0.5 * (f[0] + f[-1]), f[-1] - f[0]

    def params(q):
        # scaled to the band (a cycle of delay, of drift, a neper of loss over it), so that
        # the solver steps them alike
        return np.array([delay + q[0] / span, q[1] / span**2, q[2] / span**3, q[3] / span,
                         q[4] / span**2])

    def misfit(q):
        e = _model(f, fc, params(q))
        a = np.vdot(e, s) / np.vdot(e, e)
        r = s - a * e
        return np.concatenate([r.real, r.imag])

    sol = scipy.optimize.least_squares(misfit, np.zeros(5), method="lm", max_nfev=iterations * 6,
                                       xtol=1e-12, ftol=1e-12)
    p = params(sol.x)
    e = _model(f, fc, p)
    a = complex(np.vdot(e, s) / np.vdot(e, e))
    rms = float(np.sqrt(np.mean(np.abs(s - a * e) ** 2)))
    return DispersiveEcho(a, float(p[0]), float(p[1]), float(p[3]), rms)
