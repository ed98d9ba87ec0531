"""Numbers that summarise a sweep table: totals over joints and case-against-case wins.

The *total* of a metric is its sum over the joints (mixing rad and m on the SCARA, as the
paper's comparison does joint by joint; the total is a ranking device, not a physical
quantity).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd


def joint_columns(table: pd.DataFrame, metric: str) -> list[str]:
    """Columns `<metric>_<joint>` of `table`, in table order."""
    prefix = f"{metric}_"
    return [c for c in table.columns if c.startswith(prefix) and c[len(prefix) :].isidentifier()]


def totals(table: pd.DataFrame, metric: str = "steady_state_error") -> pd.Series:
    """Sum of `metric` over the joints per row (NaN when any joint is NaN)."""
    return table[joint_columns(table, metric)].sum(axis=1, skipna=False)


def wide_totals(table: pd.DataFrame, metric: str = "steady_state_error") -> pd.DataFrame:
    """One row per sample, one column per case: the total of `metric`; diverged rows NaN."""
    values = totals(table, metric).where(~table["diverged"].astype(bool))
    frame = table[["sample", "case"]].assign(total=values)
    return frame.pivot(index="sample", columns="case", values="total")


def fraction_better(
    table: pd.DataFrame, case: str, baseline: str, metric: str = "steady_state_error"
) -> tuple[float, int]:
    """(fraction of samples where `case` has the lower total, number of samples compared).

    Only samples where both cases finished with finite metrics are compared; a sample where
    only `baseline` diverged counts for `case`, one where only `case` diverged against it.
    """
    wide = wide_totals(table, metric)
    a, b = wide[case].to_numpy(), wide[baseline].to_numpy()
    fa, fb = np.isfinite(a), np.isfinite(b)
    both = fa & fb
    wins = np.sum(a[both] < b[both]) + np.sum(fa & ~fb)
    compared = int(np.sum(fa | fb))
    return (float(wins) / compared if compared else float("nan")), compared


def summarize(
    table: pd.DataFrame, cases: list[str], metric: str = "steady_state_error"
) -> dict[str, Any]:
    """Per case: median and 90th percentile of the total, diverged and failed counts; and
    for every case after the first, the fraction of samples where it beats the first."""
    per_case: dict[str, Any] = {}
    wide = wide_totals(table, metric)
    for case in cases:
        rows = table[table["case"] == case]
        values = wide[case].dropna().to_numpy()
        per_case[case] = {
            "samples": int(len(rows)),
            "diverged": int(rows["diverged"].sum()),
            "failed": int((rows["error"].notna() & ~rows["diverged"]).sum()),
            f"median_total_{metric}": float(np.median(values)) if values.size else None,
            f"p90_total_{metric}": float(np.percentile(values, 90)) if values.size else None,
        }
    out: dict[str, Any] = {"metric": metric, "cases": per_case, "versus": {}}
    for case in cases[1:]:
        share, compared = fraction_better(table, case, cases[0], metric)
        out["versus"][f"{case}<{cases[0]}"] = {"fraction": share, "samples": compared}
    return out
