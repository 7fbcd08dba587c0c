"""The survey's table from a ``clipft eval`` of Goal, no signal and noise columns (eval/survey.yaml).

One row a task: any-step success of every column with its 95% interval, success within the first quarter and the
median first-success step of each, and whether the task is a direction task: Goal >= --goal-at-least and the best
column without a direction (no signal and every noise column: those not named Goal...) <= --chance-at-most; with a
``--scalar-goal`` column (the oracle's one numerator for every axis, as a CLIP scorer's R1 - R2), the same verdict
for it, the direction a scalar signal could show::

    python scripts/survey_table.py outputs/eval/survey/results.json > survey.md
"""

from __future__ import annotations

import argparse
import json


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="results.json of the eval")
    parser.add_argument("--goal", default="Goal", help="the oracle's column")
    parser.add_argument("--scalar-goal", default="Goal (scalar)", help="the scalar oracle's column, where present")
    parser.add_argument("--goal-at-least", type=float, default=0.8)
    parser.add_argument("--chance-at-most", type=float, default=0.3)
    args = parser.parse_args()
    results = json.load(open(args.results))
    columns = results["scorers"]
    controls = [column for column in columns if not column.startswith("Goal")]
    oracles = [args.goal] + ([args.scalar_goal] if args.scalar_goal in columns else [])
    if args.goal not in columns or not controls:
        raise SystemExit(
            f"{args.results}: a survey needs the {args.goal!r} column and a column without a direction (no signal "
            f"or noise); its columns are {', '.join(columns)}"
        )
    verdicts = ["direction task"] + (["direction task for a scalar signal"] if len(oracles) > 1 else [])
    print(
        "| task | "
        + " | ".join(columns)
        + " | first quarter | median first-success step | "
        + " | ".join(verdicts)
        + " |"
    )
    print("|---" * (len(columns) + 3 + len(verdicts)) + "|")
    direction: dict[str, list[str]] = {oracle: [] for oracle in oracles}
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
        marks = []
        for oracle in oracles:
            is_direction = cells[oracle]["success_any"] >= args.goal_at_least and best_control <= args.chance_at_most
            direction[oracle] += [task] if is_direction else []
            marks.append("**yes**" if is_direction else "no")
        row = [task, *map(rate, columns), quarter, median, *marks]
        print("| " + " | ".join(row) + " |")
    for oracle, tasks in direction.items():
        print(f"\ndirection tasks by {oracle} ({len(tasks)}): {', '.join(tasks) or 'none'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
