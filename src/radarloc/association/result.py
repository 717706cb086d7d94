"""The frozen result of every association method."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import frozen

__all__ = ["AssociationResult", "make_result", "LABELS"]

#: Labels of associated points.
LABELS: tuple[str, ...] = ("real", "ghost", "ambiguous")


@dataclass(frozen=True, eq=False)
class AssociationResult:
    """Points an association method produced from multi-channel detections.

    Attributes
    ----------
    positions : ndarray, shape (P, 2)
        Metres.
    covariance : ndarray, shape (P, 2, 2)
        Position covariance, m^2 (NaN where the method gives none).
    label : ndarray of str, shape (P,)
        ``'real'``, ``'ghost'`` or ``'ambiguous'``.
    score : ndarray, shape (P,)
        The method's own score (higher is better; triangle methods: minus the triangle
        perimeter; global: the log-likelihood-ratio score).
    used : ndarray of int, shape (P, M)
        Index of the detection each channel contributed (-1: none).
    method : str
    """

    positions: np.ndarray
    covariance: np.ndarray
    label: np.ndarray
    score: np.ndarray
    used: np.ndarray
    method: str

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def plot(self, sensors=None, *, ax=None, **options):
        """:func:`radarloc.plotting.plot_association` of these points (matplotlib needed).

        ``sensors`` (S, 2): the antennas, drawn as triangles (none without them).
        """
        from ..plotting import plot_association

        return plot_association(self, sensors, ax=ax, **options)

    @property
    def real(self) -> np.ndarray:
        """Positions labelled real, shape (R, 2)."""
        return self.positions[self.label == "real"]

    @property
    def ghosts(self) -> np.ndarray:
        """Positions labelled ghost, shape (G, 2)."""
        return self.positions[self.label == "ghost"]

    def reported(self, *, include_ambiguous: bool = True) -> np.ndarray:
        """Positions reported as targets: real (and ambiguous), shape (K, 2)."""
        keep = self.label == "real"
        if include_ambiguous:
            keep |= self.label == "ambiguous"
        return self.positions[keep]


def make_result(pos, cov, label, score, used, method: str) -> AssociationResult:
    """Freeze arrays into an :class:`AssociationResult`."""
    return AssociationResult(
        positions=frozen(np.asarray(pos, float).reshape(-1, 2)),
        covariance=frozen(np.asarray(cov, float).reshape(-1, 2, 2)),
        label=frozen(np.asarray(label, "<U9")),
        score=frozen(np.asarray(score, float)),
        used=frozen(np.asarray(used, np.int64)),
        method=method,
    )
