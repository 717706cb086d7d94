"""Detection metrics against truth: precision, recall, F1 with a gate, and OSPA."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from .._validation import as_float
from ..errors import ValidationError

__all__ = ["DetectionScore", "detection_score", "ospa"]


def _points(name: str, v: object) -> np.ndarray:
    a = as_float(name, v, allow_nan=True)
    a = a.reshape(-1, a.shape[-1]) if a.size else np.zeros((0, 2))
    if a.shape[-1] not in (2, 3):
        raise ValidationError(f"{name} must be points (K, 2) or (K, 3), got shape {a.shape}")
    return a[np.isfinite(a).all(axis=1)]


@dataclass(frozen=True)
class DetectionScore:
    """Counts and rates of a matching between estimates and truth."""

    true_positives: int
    false_positives: int
    false_negatives: int

    @property
    def precision(self) -> float:
        """TP / (TP + FP); 1 when nothing was reported."""
        n = self.true_positives + self.false_positives
        return self.true_positives / n if n else 1.0

    @property
    def recall(self) -> float:
        """TP / (TP + FN); 1 when there was nothing to find."""
        n = self.true_positives + self.false_negatives
        return self.true_positives / n if n else 1.0

    @property
    def f1(self) -> float:
        """Harmonic mean of precision and recall."""
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0


def detection_score(estimates: object, truth: object, *, gate: float) -> DetectionScore:
    """Match estimates to truth one-to-one (optimal assignment), pairs within ``gate`` count.

    Estimates not matched (or matched farther than ``gate`` metres) are false positives;
    unmatched truth points are false negatives.
    """
    e, t = _points("estimates", estimates), _points("truth", truth)
    g = float(as_float("gate", gate, positive=True))
    if e.size == 0 or t.size == 0:
        return DetectionScore(0, e.shape[0], t.shape[0])
    d = np.linalg.norm(e[:, None, :] - t[None, :, :], axis=-1)
    cost = np.where(d <= g, d, 1e6 + d)
    ri, ci = scipy.optimize.linear_sum_assignment(cost)
    tp = int((d[ri, ci] <= g).sum())
    return DetectionScore(tp, e.shape[0] - tp, t.shape[0] - tp)


def ospa(estimates: object, truth: object, *, cutoff: float, order: float = 1.0) -> float:
    """Optimal sub-pattern assignment distance (Schuhmacher et al. 2008), metres.

    ``(1/n (min_assign sum d_c(x, y)^p + c^p |m - n|))^(1/p)``, ``d_c = min(d, c)``,
    ``n = max(m, n)``; 0 when both sets are empty.
    """
    e, t = _points("estimates", estimates), _points("truth", truth)
    c = float(as_float("cutoff", cutoff, positive=True))
    p = float(as_float("order", order, positive=True))
    m, n = e.shape[0], t.shape[0]
    if m == 0 and n == 0:
        return 0.0
    if m == 0 or n == 0:
        return c
    d = np.minimum(np.linalg.norm(e[:, None, :] - t[None, :, :], axis=-1), c) ** p
    ri, ci = scipy.optimize.linear_sum_assignment(d)
    big = max(m, n)
    return float(((d[ri, ci].sum() + c**p * abs(m - n)) / big) ** (1 / p))
