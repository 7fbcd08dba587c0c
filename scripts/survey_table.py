"""The survey's table from a ``clipft eval`` of Goal, no signal and noise columns (eval/survey.yaml).

One row a task: any-step success of every column with its 95% interval, success within the first quarter and the
median first-success step of each, and whether the task is a direction task: Goal >= --goal and the best column
without a direction (no signal and every noise column) <= --chance::

    python scripts/survey_table.py outputs/eval/survey/results.json > survey.md
"""

from __future__ import annotations

import argparse
import json


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="results.json of the eval")
    parser.add_argument("--goal", default="Goal", help="the oracle's column")
    parser.add_argument("--goal-at-least", type=float, default=0.8)
    parser.add_argument("--chance-at-most", type=float, default=0.3)
    args = parser.parse_args()
    results = json.load(open(args.results))
    columns = results["scorers"]
    controls = [column for column in columns if column != args.goal]
    print("| task | " + " | ".join(columns) + " | first quarter | median first-success step | direction task |")
    print("|---" * (len(columns) + 4) + "|")
    direction = []
    for task in results["tasks"]:
        cells = results["success"][task]

        def rate(column: str, cells: dict = cells) -> str:
            low, high = cells[column]["success_any_ci95"]
            return f"{cells[column]['success_any']:.2f} ({low:.2f}-{high:.2f})"

        quarter = " ".join(f"{cells[column]['success_first_quarter']:.2f}" for column in columns)
        median = " ".join(
            "-" if cells[column]["first_success_median"] is None else f"{cells[column]['first_success_median']:.0f}"
            for column in columns
        )
        best_control = max(cells[column]["success_any"] for column in controls)
        is_direction = cells[args.goal]["success_any"] >= args.goal_at_least and best_control <= args.chance_at_most
        direction += [task] if is_direction else []
        row = [task, *map(rate, columns), quarter, median, "**yes**" if is_direction else "no"]
        print("| " + " | ".join(row) + " |")
    print(f"\ndirection tasks ({len(direction)}): {', '.join(direction) or 'none'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
