"""Untrusted text made safe for a terminal."""

from __future__ import annotations

import unicodedata

__all__ = ["safe"]


def safe(text: object) -> str:
    """``text`` with control and format characters escaped (``\\x1b``, ``\\u202e``, ...).

    Labels and names read from files reach the terminal through here, so that an escape
    sequence in a scenario cannot recolour, move the cursor or hide text (terminal
    injection); printable characters of any script pass unchanged.
    """
    out = []
    for ch in str(text):
        if unicodedata.category(ch)[0] == "C":
            out.append(ch.encode("unicode_escape").decode("ascii"))
        else:
            out.append(ch)
    return "".join(out)
