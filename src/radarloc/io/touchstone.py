"""Touchstone (.s1p, .s2p, .snp) VNA measurements through scikit-rf, as `SweepData`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..data import SweepData
from ..errors import ValidationError
from ..waveform import SteppedFrequency

__all__ = ["read_touchstone", "write_touchstone"]


def _skrf():
    try:
        import skrf
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ValidationError(
            "reading Touchstone files needs scikit-rf: pip install 'radarloc[io]'"
        ) from exc
    return skrf


def read_touchstone(path: str | Path, *, positions: object = None) -> SweepData:
    """Read a Touchstone file into `SweepData` (every S_ij as a channel).

    Parameters
    ----------
    path : str or Path
        ``.s1p`` ... ``.snp`` file; the frequency grid must be uniform (a stepped sweep).
    positions : array_like, shape (ports, 3), optional
        Antenna position of each port, metres (default all at the origin: enough for
        delays, not for localization).

    Returns
    -------
    SweepData
        ``s`` of shape (1, ports^2, points); channel ``(tx=j, rx=i)`` is ``S_ij``.

    Raises
    ------
    ValidationError
        Missing or unreadable file, or a non-uniform frequency grid.
    """
    skrf = _skrf()
    p = Path(path)
    if not p.is_file():
        raise ValidationError(f"{p}: no such Touchstone file")
    try:
        net = skrf.Network(str(p))
    except Exception as exc:  # scikit-rf raises many kinds on malformed files
        raise ValidationError(f"{p}: not a readable Touchstone file ({exc})") from None
    f = np.asarray(net.f, float)
    if f.size < 2:
        raise ValidationError(f"{p}: needs at least 2 frequency points, has {f.size}")
    step = np.diff(f)
    if not np.allclose(step, step[0], rtol=1e-6, atol=1e-3):
        raise ValidationError(
            f"{p}: the frequency grid is not uniform (steps {step.min():g}..{step.max():g} Hz);"
            " time of flight needs a stepped sweep"
        )
    ports = net.s.shape[1]
    pos = np.zeros((ports, 3)) if positions is None else np.asarray(positions, float)
    if pos.shape != (ports, 3):
        raise ValidationError(f"positions must have shape ({ports}, 3), got {pos.shape}")
    pairs = np.array([(j, i) for i in range(ports) for j in range(ports)], np.int64)
    s = np.stack([net.s[:, i, j] for j, i in pairs], axis=0)[None]
    sweep = SteppedFrequency(start=float(f[0]), stop=float(f[-1]), points=int(f.size))
    try:
        return SweepData(s.astype(np.complex128), sweep, pairs, pos)
    except ValidationError as exc:
        raise ValidationError(f"{p}: {exc}") from None


def write_touchstone(path: str | Path, data: SweepData) -> Path:
    """Write the first frame of square `SweepData` (all S_ij present) as Touchstone."""
    skrf = _skrf()
    ports = int(round(np.sqrt(data.pairs.shape[0])))
    s = np.zeros((data.sweep.points, ports, ports), np.complex128)
    for p, (tx, rx) in enumerate(data.pairs):
        s[:, rx, tx] = data.s[0, p]
    freq = skrf.Frequency.from_f(data.sweep.frequencies, unit="hz")
    net = skrf.Network(frequency=freq, s=s)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    stem = str(target.with_suffix(""))
    net.write_touchstone(stem)
    return Path(f"{stem}.s{ports}p")
