"""Antenna layouts in TOML: a board radarloc's table does not list.

.. code-block:: toml

    schema = 1
    name = "my radar"
    device = "xwr18xx"          # optional: the DCA1000 lane layout
    units = "half-wavelengths"  # or "wavelengths", or "m"
    tx = [[0, 0], [-2, 1], [-4, 0]]             # (x, z) in the board's plane, TX1 first
    rx = [[0, 0], [-1, 0], [-2, 0], [-3, 0]]    # RX1 first
    rx_sign = [1, 1, 1, 1]      # optional: -1 for a receiver whose feed is turned 180 deg

``x`` runs along the board, ``z`` up; the boresight ``y`` is 0 for every antenna. Positions in
(half-)wavelengths take the capture's wavelength; in metres they are used as they are.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._validation import frozen
from ..array import Board
from ..errors import ValidationError
from .scenario import read_toml

__all__ = ["load_layout"]

_UNITS = ("half-wavelengths", "wavelengths", "m")
_KEYS = {"schema", "name", "device", "units", "tx", "rx", "rx_sign"}


def _table(doc: dict, key: str, where: str, pairs: bool) -> np.ndarray:
    v = doc.get(key)
    if not isinstance(v, list) or not v or len(v) > 64:
        raise ValidationError(f"{where}: {key} must be a list of 1 to 64 entries, got {v!r:.80}")
    out = []
    for i, e in enumerate(v):
        ok = isinstance(e, list) and len(e) == 2 if pairs else True
        vals = e if pairs else [e]
        if ok:
            ok = all(isinstance(c, (int, float)) and not isinstance(c, bool)
                     and math.isfinite(c) and abs(c) <= 1e4 for c in vals)
        if not ok:
            want = "[x, z], finite numbers within 1e4" if pairs else "+1 or -1"
            raise ValidationError(f"{where}: {key}[{i}] = {e!r:.80}; expected {want}")
        out.append(vals)
    return np.asarray(out, float)


def load_layout(path: str | Path) -> Board:
    """Read an antenna layout TOML file (see the module docstring) into a `Board`.

    Raises
    ------
    ValidationError
        Unreadable or non-TOML file, an unknown key, a missing or malformed ``tx`` / ``rx``,
        unknown ``units``, a ``rx_sign`` of another length or with values other than +-1.
    """
    from .dca1000 import DCA1000_DEVICES

    p = Path(path)
    doc = read_toml(p, "layout")
    where = str(p)
    extra = sorted(set(doc) - _KEYS)
    if extra:
        raise ValidationError(f"{where}: unknown keys {extra}; a layout has {sorted(_KEYS)}")
    if doc.get("schema", 1) != 1:
        raise ValidationError(f"{where}: schema = {doc['schema']!r}; expected 1")
    units = doc.get("units", "half-wavelengths")
    if not isinstance(units, str) or units not in _UNITS:
        raise ValidationError(f"{where}: units = {units!r}; expected one of {sorted(_UNITS)}")
    device = doc.get("device", "xwr18xx")
    if not isinstance(device, str) or device not in DCA1000_DEVICES:
        raise ValidationError(
            f"{where}: device = {device!r}; expected one of {sorted(DCA1000_DEVICES)}"
        )
    name = doc.get("name", p.stem)
    if not isinstance(name, str):
        raise ValidationError(f"{where}: name = {name!r} must be a string")
    tx, rx = _table(doc, "tx", where, True), _table(doc, "rx", where, True)
    sign = np.ones(len(rx))
    if "rx_sign" in doc:
        sign = _table(doc, "rx_sign", where, False).ravel()
        if sign.size != len(rx) or not np.isin(sign, (-1.0, 1.0)).all():
            raise ValidationError(
                f"{where}: rx_sign must hold +1 or -1 for each of the {len(rx)} receivers"
            )
    unit = 1.0 if units == "m" else None  # None: half-wavelengths, as the tables
    if units == "wavelengths":
        tx, rx = 2 * tx, 2 * rx
    return Board(name, device, frozen(tx), frozen(rx), frozen(sign), f"layout file {p}", unit)
