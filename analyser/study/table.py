"""The sweep's table: one row per design, its parameters and the numbers of its analysis.

Every number comes from an analysis summary through one function, `design_row`, so that
only it changes when the summary does. Counted quantities are split by the number of DKM
solutions k into columns ``domains[k]`` and ``Q_share[k]``; a table's columns are the union
over its rows, sorted by k.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import dataclass

__all__ = ["design_row", "record_row", "SweepTable", "QUANTITIES", "count_columns"]

# (column or per-count prefix, label, per count?) in the order of the table and its figures
QUANTITIES = [
    ("W_volume", "volume of W", False),
    ("aspects", "aspects", False),
    ("joint_space_domains", "joint-space domains", False),
    ("domains", "joint-space domains with k DKM solutions", True),
    ("basic_regions", "basic regions", False),
    ("uniqueness_domains", "uniqueness domains", False),
    ("problems", "contradictions the analysis reported", False),
    ("Q_share", "share of the joint box with k DKM solutions", True),
    ("time_s", "time of the design (s)", False),
]

_COUNT = re.compile(r"^(\w+)\[(\d+)\]$")


def design_row(summary: dict) -> dict:
    """The tabulated numbers of one analysis summary (`Analysis.summary()`).

    W_volume : volume of the workspace.
    aspects, basic_regions, uniqueness_domains : how many.
    joint_space_domains : how many; ``domains[k]`` how many of them the DKM counts k solutions in.
    Q_share[k] : the fraction of the joint box in the domains with k DKM solutions (their
        volume with their share of the band around g(S); specks below the speck size apart).
    problems : how many contradictions the analysis reported about itself (0: consistent).
    """
    js = summary["joint_space"]
    box = js["box_volume"]
    domains = [d for d in summary["joint_space_domains"] if d["solutions"] > 0]
    row = {"W_volume": summary["workspace"]["volume"],
           "aspects": len(summary["aspects"]),
           "joint_space_domains": len(domains),
           "basic_regions": len(summary["basic_regions"]),
           "uniqueness_domains": len(summary["uniqueness_domains"]),
           "problems": len(summary.get("problems", []))}
    shares: dict[int, float] = {}
    for d in domains:
        k = d["solutions"]
        row[f"domains[{k}]"] = row.get(f"domains[{k}]", 0) + 1
        shares[k] = shares.get(k, 0.0) + d["volume"]
    for k, v in shares.items():
        row[f"Q_share[{k}]"] = float(f"{v / box:.6g}") if box > 0 else math.nan
    return row


def record_row(record: dict) -> dict:
    """A table row from a design's record (``result.json``): id, parameters, status, numbers."""
    row = {"design": record["id"], **record["params"], "status": record["status"],
           "reason": record.get("reason") or ""}
    if record.get("summary"):
        row.update(design_row(record["summary"]))
    row["time_s"] = round(record["elapsed_s"], 2) if record.get("elapsed_s") is not None else math.nan
    return row


def count_columns(columns: list[str], prefix: str) -> list[tuple[int, str]]:
    """[(k, column)] of the per-count columns ``prefix[k]``, sorted by k."""
    out = []
    for c in columns:
        m = _COUNT.match(c)
        if m and m.group(1) == prefix:
            out.append((int(m.group(2)), c))
    return sorted(out)


@dataclass(frozen=True)
class SweepTable:
    """The rows of a sweep in the grid's order; ``params`` names the swept parameters.

    A design that failed has status "failed", its reason, and no numbers. Per-count columns
    missing from a row mean zero such domains (domains[k]) or none of the box (Q_share[k]).
    """
    params: list[str]
    rows: list[dict]

    @property
    def columns(self) -> list[str]:
        fixed = ["design", *self.params, "status", "reason"]
        seen = {c for r in self.rows for c in r}
        cols = []
        for name, _, per_count in QUANTITIES:
            if per_count:
                cols += [c for _, c in count_columns(sorted(seen), name)]
            elif name in seen or name == "time_s":
                cols.append(name)
        return fixed + cols

    def value(self, row: dict, column: str):
        """A cell: a per-count column absent from a finished design is 0; a failed design has NaN."""
        if column in row:
            return row[column]
        if row.get("status") == "done" and _COUNT.match(column):
            return 0
        return math.nan

    def records(self) -> list[dict]:
        """The rows with every column filled (what the JSON file holds)."""
        return [{c: self.value(r, c) for c in self.columns} for r in self.rows]

    def without(self, *columns: str) -> "SweepTable":
        """The same table without some columns (e.g. the timings, to compare two runs)."""
        return SweepTable(self.params, [{k: v for k, v in r.items() if k not in columns} for r in self.rows])

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for r in self.records():
            w.writerow(["" if isinstance(v, float) and math.isnan(v) else v for v in r.values()])
        return buf.getvalue()

    def to_json(self) -> dict:
        rows = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
                for r in self.records()]
        return {"params": self.params, "columns": self.columns, "rows": rows}

    @classmethod
    def from_json(cls, data: dict) -> "SweepTable":
        return cls(list(data["params"]), [{k: v for k, v in r.items() if v is not None or k == "reason"}
                                          for r in data["rows"]])

    def __eq__(self, other) -> bool:
        return isinstance(other, SweepTable) and json.dumps(self.to_json()) == json.dumps(other.to_json())

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r["status"] != "done"]

    def __repr__(self) -> str:
        done = len(self.rows) - len(self.failed)
        return (f"SweepTable({len(self.rows)} designs over {', '.join(self.params) or 'no parameter'}: "
                f"{done} done, {len(self.failed)} failed)")
