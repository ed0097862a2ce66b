"""Shared helpers for the tests that build and drag guideways: a wavy ring of PIs."""

from __future__ import annotations

import math
from typing import Any


def ring_pis(n: int, closed: bool, kinds: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """``n`` PIs round a 600 m circle (all of it closed, three quarters open), hilly;
    ``kinds``: the spirals' kinds in turn (the file's default where empty)."""
    span = 2 * math.pi if closed else 1.5 * math.pi
    pts: list[dict[str, Any]] = []
    for i in range(n):
        pi: dict[str, Any] = {
            "position_m": [
                600 * math.cos(span * i / n),
                600 * math.sin(span * i / n),
                8 + 4 * math.sin(3 * span * i / n),
            ],
            "radius_m": 200.0,
            "spiral_m": 30.0,
            "vertical_curve_m": 40.0,
        }
        if kinds:
            pi["spiral_kind"] = kinds[i % len(kinds)]
        pts.append(pi)
    return pts
