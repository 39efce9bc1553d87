#!/usr/bin/env python3
"""The ablation table of docs/evaluation.md from `riskrl eval --format json` reports.

Each argument is LABEL:MOVES=REPORT.json, one `riskrl eval` run of one proposer over one
folder of cells at one `--polish-moves` (use `eval merge` for shards first). Runs of the
same label are one proposer at several numbers of moves; every run must cover the same
cells. `--baseline LABEL` names the proposer the others are compared with cell by cell
(the one-update policy of issue 30). Prints a Markdown table, one row per run, and the
aims of docs/evaluation.md ("The policy earns its place") per label:

- raw answers (the proposer's own, before polish) accepted at the cell's own resolution,
  and their median cost over the same proposer's result at its most moves, on the cells
  where both are accepted;
- at 100 moves, the share of cells within 5 % of the most moves' cost;
- against the baseline label at the same moves: cheaper, dearer and level on the cells
  both accept (level: within 1e-9, riskrl's COST_EPSILON);
- median wall time per cell.

Standard library only, so that it runs wherever riskrl's tests run.
"""

import argparse
import json
import statistics
import sys

COST_EPSILON = 1e-9


def load(spec):
    label_moves, _, path = spec.partition("=")
    label, _, moves = label_moves.rpartition(":")
    if not path or not label or not moves.isdigit():
        sys.exit(f"ablation.py: {spec!r}: give LABEL:MOVES=REPORT.json")
    with open(path) as f:
        report = json.load(f)
    return label, int(moves), {c["cell"]: c for c in report["cells"]}


def median(values):
    return statistics.median(values) if values else None


def fmt(x, digits=2):
    return "–" if x is None else f"{x:.{digits}f}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="LABEL:MOVES=REPORT.json")
    parser.add_argument("--baseline", help="the label the others are compared with, cell by cell")
    args = parser.parse_args()
    runs = [load(s) for s in args.runs]
    cells = set(runs[0][2])
    for label, moves, by_cell in runs:
        if set(by_cell) != cells:
            sys.exit(f"ablation.py: {label} at {moves} moves covers other cells than the first run")
    most = {}
    for label, moves, by_cell in runs:
        if label not in most or moves > most[label][0]:
            most[label] = (moves, by_cell)
    n = len(cells)
    print(f"{n} cells\n")
    print(
        "| proposer | moves | accepted | raw accepted | raw cost ÷ most moves' | within 5 % of most moves' "
        "| cost ÷ reference | ÷ whole-grid zone | vs baseline: cheaper / dearer / level | median wall (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, moves, by_cell in runs:
        top_moves, top = most[label]
        accepted = [c for c in by_cell.values() if c["accepted"]]
        ablation = {k: c.get("ablation") or {} for k, c in by_cell.items()}
        raw_ok = [k for k, a in ablation.items() if a.get("raw_accepted")]
        raw_ratio = median(
            [
                ablation[k]["raw_cost"] / top[k]["cost"]
                for k in raw_ok
                if top[k]["accepted"] and top[k]["cost"] > 0 and ablation[k].get("raw_cost") is not None
            ]
        )
        both = [k for k in cells if by_cell[k]["accepted"] and top[k]["accepted"]]
        within = (
            f"{sum(1 for k in both if by_cell[k]['cost'] <= 1.05 * top[k]['cost'] + COST_EPSILON)} of {len(both)}"
            if moves != top_moves
            else "–"
        )
        to_ref = median([c["cost_ratio_to_reference"] for c in accepted if c.get("cost_ratio_to_reference")])
        to_whole = median([c["cost_ratio_to_whole_grid"] for c in accepted if c.get("cost_ratio_to_whole_grid")])
        versus = "–"
        if args.baseline and label != args.baseline:
            base = next((b for lab, m, b in runs if lab == args.baseline and m == moves), None)
            if base is not None:
                shared = [k for k in cells if by_cell[k]["accepted"] and base[k]["accepted"]]
                cheaper = sum(1 for k in shared if by_cell[k]["cost"] < base[k]["cost"] - COST_EPSILON)
                dearer = sum(1 for k in shared if by_cell[k]["cost"] > base[k]["cost"] + COST_EPSILON)
                versus = f"{cheaper} / {dearer} / {len(shared) - cheaper - dearer}"
        wall = median([c["wall_s"] for c in by_cell.values()])
        print(
            f"| {label} | {moves} | {len(accepted)} | {len(raw_ok)} | {fmt(raw_ratio)} | {within} "
            f"| {fmt(to_ref)} | {fmt(to_whole, 3)} | {versus} | {fmt(wall)} |"
        )


if __name__ == "__main__":
    main()
