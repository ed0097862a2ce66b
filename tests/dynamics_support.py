"""Shared helpers for the equations-of-motion tests: random physical inputs over the ranges
the models are checked on, and a frame's rows as the closed forms take them."""

from __future__ import annotations

from typing import Any

import numpy as np


def random_inputs(rng: np.random.Generator, n: int, suspended: bool = False) -> dict[str, Any]:
    """``n`` random states, parameters and forces of the rigid model; ``suspended`` adds the
    suspended model's cabin roll, pitch and bounce (roll within 0.3 rad of the arm)."""
    q = rng.uniform(-1.4, 1.4, n)
    out: dict[str, Any] = dict(s_dot=rng.uniform(-60, 60, n), q=q, q_dot=rng.uniform(-5, 5, n))
    if suspended:
        out.update(
            phi=q + rng.uniform(-0.3, 0.3, n),
            phi_dot=rng.uniform(-5, 5, n),
            theta=rng.uniform(-0.8, 0.8, n),
            theta_dot=rng.uniform(-4, 4, n),
            b=rng.uniform(-0.2, 0.2, n),
            b_dot=rng.uniform(-2, 2, n),
        )
    out.update(
        m_B=rng.uniform(300, 3000, n),
        m_C=rng.uniform(50, 800, n),
        l_c=rng.uniform(0.3, 2.5, n),
        g=rng.uniform(9.7, 9.9, n),
        F_P=rng.uniform(-3000, 3000, n),
        T_A=rng.uniform(-2000, 2000, n),
        F_R=rng.uniform(-500, 500, n),
        T_arm=rng.uniform(-300, 300, n),
        wind=rng.uniform(-800, 800, (3, n)),
    )
    return out


def frame_rows(fr: Any) -> tuple[list[list[Any]], list[Any], list[Any]]:
    """The frame's rotation by element, its curvature vector and that vector's rate, as
    lists of per-station arrays."""
    R = fr.R
    return (
        [[R[:, i, j] for j in range(3)] for i in range(3)],
        [fr.k_1pm[:, i] for i in range(3)],
        [fr.dk_ds_1pm2[:, i] for i in range(3)],
    )
