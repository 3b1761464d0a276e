"""Fig. 1: the restitution law r(v) of Eq. (1), and the paper's claims about it.

The curve and the claims are the engine's own law, evaluated through the binding
(``vibrobox._core.restitution``) for the law the default config gives every collision: what is
checked is what the simulations use, not a copy of it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from vibrobox.reproduction.context import Context, Derived
from vibrobox.reproduction.plotting import pyplot, save

__all__ = ["PAPER_LAW", "R0", "V0", "claims", "draw", "restitution", "tables"]

#: The paper's law, in the engine's form: r0 = r(v0) = 0.95 at v0 = 0.3 m/s.
PAPER_LAW: dict[str, Any] = {"law": "mcnamara-falcon", "r0": 0.95, "v0": 0.3}
R0, V0 = PAPER_LAW["r0"], PAPER_LAW["v0"]


def restitution(speeds: np.ndarray, law: Mapping[str, Any] = PAPER_LAW) -> np.ndarray:
    """The engine's restitution coefficient r(v) of ``law`` at the impact speeds ``speeds``
    [m/s] (Eq. (1) for the McNamara-Falcon law)."""
    from vibrobox import _core

    return np.asarray(_core.restitution(json.dumps(dict(law)),
                                        np.ascontiguousarray(speeds, dtype=np.float64)))


def tables(ctx: Context) -> Derived:
    """``fig1-restitution``: r(v) on 400 speeds from 1 mm/s to 10 m/s."""
    v = np.logspace(-3, 1, 400)
    return {"fig1-restitution": pd.DataFrame({"speed": v, "restitution": restitution(v)})}


def claims(ctx: Context, derived: Derived) -> None:
    """r(1 m/s) ≈ 0.7; r(v) continuous at v0."""
    r1 = float(restitution(np.array([1.0]))[0])
    ctx.claim("r(1 m/s) ≈ 0.7 (Sec. III A)", f"r(1 m/s) = {r1:.3f}",
              "agrees" if abs(r1 - 0.7) < 0.01 else "disagrees", key="fig1.r1")
    below, at, above = restitution(np.array([V0 - 1e-12, V0, V0 + 1e-12]))
    cont = float(max(abs(below - above), abs(at - R0)))
    ctx.claim("r(v) is continuous at v0 with r(v0) = r0 (Fig. 1)",
              f"jump at v0: {cont:.1e}", "agrees" if cont < 1e-9 else "disagrees",
              key="fig1.cont")


def draw(ctx: Context, derived: Derived) -> None:
    """``fig1.png``/``.pdf``: r(v) on a logarithmic speed axis."""
    plt = pyplot()
    curve = derived["fig1-restitution"]
    fig, ax = plt.subplots(figsize=(4.2, 3.0))
    ax.semilogx(curve["speed"], curve["restitution"], "k-", label="Eq. (1)")
    ax.axvline(V0, color="k", ls="--", lw=0.8)
    ax.axhline(R0, color="k", ls="--", lw=0.8)
    ax.set_xlabel("impact velocity $v$ [m/s]")
    ax.set_ylabel("restitution coefficient $r$")
    ax.set_xlim(1e-3, 10)
    ax.set_ylim(0.4, 1.02)
    ax.set_title("Fig. 1: $r(v)$, $v_0 = 0.3$ m/s, $r_0 = 0.95$")
    save(ctx, fig, "fig1")
