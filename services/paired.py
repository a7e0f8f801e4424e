"""The paired comparison of two designs flown under the same fresh launches α.

The evaluation protocol flies every design under the same K launches, so the loss of two
designs on launch j differs by the designs alone (the launch is shared): the comparison works
on the K paired differences d_j = L_design(α_j) − L_reference(α_j), not on the two means and
spreads side by side, whose spreads also hold the launches' own effect.

The interval is the paired t interval: mean(d) ± t₀.₉₇₅(n − 1) · sd(d) / √n, with the p-value
of the two-sided paired t test. Not a bootstrap over the α: with the protocol's 6–12 launches
a percentile bootstrap's interval is too narrow (it resamples the n differences it saw, and
its quantiles are nearly the normal's, not Student's), so it calls equal designs better far
more often than the 2.5 % its 95 % promises: 6 % at 8 launches. The t interval holds its
level for normal differences at any n, stays under it for heavy-tailed ones, and needs no
random draws of its own. ``tests/paper/test_paired.py`` measures both rates on synthetic
losses.

A design is ``better`` only where the whole interval lies below zero (lower loss is better),
``worse`` where it lies above, ``not distinguishable`` otherwise. A launch on which either
design gave no loss (a diverged or refused flight) is no pair; as the protocol counts such
flights against their design, a design that lost a flight its reference finished is never
called better. Where p(α) is a single launch the simulator makes every re-flight the same
flight, so the one difference is exact: its interval is that difference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

CONFIDENCE = 0.95
"""Two-sided level of the interval."""

METHOD = "paired t interval (95 %, two-sided) and paired t test over the shared α"
"""What the comparison computes, as its reports name it."""

BETTER, WORSE, UNDECIDED = "better", "worse", "not distinguishable"
"""The verdicts."""


def _loss(x: float | None) -> float:
    """A flight's loss, NaN where it gave none."""
    return math.nan if x is None else float(x)


def paired_difference(
    design: Sequence[float | None],
    reference: Sequence[float | None],
    *,
    exact: bool = False,
) -> dict[str, Any]:
    """The paired comparison of ``design`` against ``reference``: their losses per launch
    (K,), in the same launch order, None (or NaN) where a flight gave no loss.

    ``exact``: p(α) is a single launch, so one pair is the exact difference. Returns the
    number of ``pairs``, the flights each side ``lost`` where the other finished, the
    ``mean_difference`` and its ``ci95_difference``, the ``reference_mean`` over the pairs,
    the ``relative_change`` (mean difference over |reference mean|) and its ``ci95``, the
    ``p_value`` and the ``verdict``; the numbers are None where there is no pair (and the
    interval where one pair is not exact).
    """
    if len(design) != len(reference):
        raise ValueError(f"{len(design)} design losses against {len(reference)} reference ones")
    pairs = [(_loss(a), _loss(b)) for a, b in zip(design, reference, strict=True)]
    fin = math.isfinite
    kept = [(a, b) for a, b in pairs if fin(a) and fin(b)]
    lost_design = sum(1 for a, b in pairs if not fin(a) and fin(b))
    lost_reference = sum(1 for a, b in pairs if fin(a) and not fin(b))
    out: dict[str, Any] = {
        "pairs": len(kept),
        "lost": {"design": lost_design, "reference": lost_reference},
        "mean_difference": None,
        "ci95_difference": None,
        "reference_mean": None,
        "relative_change": None,
        "ci95": None,
        "p_value": None,
        "verdict": UNDECIDED,
    }
    if not kept:
        return out
    d = np.array([a - b for a, b in kept])
    ref_mean = float(np.mean([b for _, b in kept]))
    mean = float(d.mean())
    low, high, p = _t_interval(d, exact=exact)
    out.update(mean_difference=mean, reference_mean=ref_mean, p_value=p)
    if low is not None and high is not None:
        out["ci95_difference"] = [low, high]
        if ref_mean != 0:
            scale = abs(ref_mean)
            out["ci95"] = [low / scale, high / scale]
        if high < 0 and lost_design == 0:
            out["verdict"] = BETTER
        elif low > 0:
            out["verdict"] = WORSE
    if ref_mean != 0:
        out["relative_change"] = mean / abs(ref_mean)
    return out


def _t_interval(d: np.ndarray, *, exact: bool) -> tuple[float | None, float | None, float | None]:
    """The 95 % paired t interval of the mean of ``d`` (n,) and the two-sided p-value of
    mean 0; (d, d, None) for one exact pair, no interval for one inexact pair."""
    from scipy.special import stdtr, stdtrit  # Student's t CDF and its inverse

    n = len(d)
    mean = float(d.mean())
    if n == 1:
        return (mean, mean, None) if exact else (None, None, None)
    sd = float(d.std(ddof=1))
    if sd == 0.0:
        # every launch gave the same difference: no launch-to-launch noise to test against
        return mean, mean, (1.0 if mean == 0.0 else 0.0)
    se = sd / math.sqrt(n)
    half = float(stdtrit(n - 1, 0.5 + CONFIDENCE / 2)) * se
    p = float(2.0 * stdtr(n - 1, -abs(mean) / se))
    return mean - half, mean + half, p


def study_comparison(
    table: dict[str, dict[str, Any]],
    best_base: str | None,
    *,
    exact: bool = False,
    design: str = "optimised",
) -> dict[str, Any] | None:
    """The optimised design (the label ``design``) against the best base, and (under
    ``start``) against the start, from an evaluation's ``table``: each design's stats by
    label (``start``, ``base:NAME``, ``optimised``), with ``per_launch`` its losses (K,),
    None where a flight gave none. None until there is that design and a best base."""
    optimised = table.get(design)
    if optimised is None or best_base is None:
        return None
    mine = optimised["per_launch"]
    vs_best = paired_difference(mine, table[f"base:{best_base}"]["per_launch"], exact=exact)
    vs_start = paired_difference(mine, table["start"]["per_launch"], exact=exact)
    return {"method": METHOD, "best_base": best_base, **vs_best, "start": vs_start}
