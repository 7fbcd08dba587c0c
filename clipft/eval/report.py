"""An evaluation's report files: table.md (every table of the run), results.json and results.csv.

results.csv is written with pandas. table.md keeps its own three-line markdown writer
(``section``): pandas' ``to_markdown`` needs tabulate, which clipft does not depend on, and pads
cells, so its tables would not be the ones earlier evaluations wrote.
"""

from __future__ import annotations

import json
from pathlib import Path

from clipft.control.closed_loop import PROBE_DISTANCE_LABELS
from clipft.eval.config import EvalConfig
from clipft.eval.plots import plot_results
from clipft.eval.text_accuracy import GAP_LABELS
from clipft.tasks import TaskSpec

CSV_COLUMNS = (
    "task",
    "scorer",
    "trials",
    "success_any",
    "success_any_ci95_low",
    "success_any_ci95_high",
    "success_final",
    "metaworld_success_any",
    "metaworld_success_final",
    "probe_signal_agreement",
    "gradient_signal_agreement",
    "success_first_quarter",
    "first_success_median",
)
"""Columns of results.csv, one row per (task, column); a figure not measured is empty."""


def section(title: str, header: list[str], rows: list[list[str]]) -> str:
    """A markdown section: ``### title``, then a table of the header's columns and the rows' cells."""
    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def task_table(title: str, tasks: list[str], scorers: list[str], value) -> str:
    """A section of tasks (rows) by scorers (columns), each cell ``value(task, scorer)``."""
    return section(title, ["Task", *scorers], [[task, *(value(task, scorer) for scorer in scorers)] for task in tasks])


def _bin_cells(bins: dict) -> list[str]:
    """Table cells "value (count)" of {label: [value or None, count]} bins."""
    return [f"{value:.2f} ({count})" if value is not None else f"- ({count})" for value, count in bins.values()]


def _rate_with_interval(entry: dict | None, key: str) -> str:
    """ "rate (low-high)" of a success rate and its ``<key>_ci95``, "-" when not measured."""
    if not entry or key not in entry:
        return "-"
    low, high = entry[f"{key}_ci95"]
    return f"{entry[key]:.2f} ({low:.2f}-{high:.2f})"


def _median_step(entry: dict | None) -> str:
    if not entry or entry.get("first_success_median") is None:
        return "-"
    return f"{entry['first_success_median']:.0f}"


def _gap_rows(by_gap: dict) -> dict:
    """{scorer: {task: bins}} from results' {task: {scorer: bins}}."""
    rows: dict = {}
    for task, scorers in by_gap.items():
        for scorer, bins in scorers.items():
            rows.setdefault(scorer, {})[task] = bins
    return rows


def success_sections(tasks: list[TaskSpec], results: dict) -> list[str]:
    """table.md's success tables: any step (Table 4), first quarter, first-success step, last step,
    MetaWorld's rule, per protocol set."""
    success, scorers, names = results["success"], results["scorers"], results["tasks"]

    def cell(key):
        def value(task, scorer):
            entry = success.get(task, {}).get(scorer)
            return f"{entry[key]:.2f}" if entry and entry[key] is not None else "-"

        return value

    parts = [
        "Success rate over the trials (paper rule: handle within the task's tolerance of its target, "
        "measured along the handle's motion). Trials per cell: "
        + ", ".join(sorted({str(entry["trials"]) for row in success.values() for entry in row.values()}))
        + "; in brackets the 95% Wilson interval.\n",
        task_table(
            "Success at any step (as in Table 4)",
            names,
            scorers,
            lambda task, scorer: _rate_with_interval(success.get(task, {}).get(scorer), "success_any"),
        ),
        task_table(
            "Success within the first quarter of the episode (first success at step <= steps / 4)",
            names,
            scorers,
            lambda task, scorer: _rate_with_interval(success.get(task, {}).get(scorer), "success_first_quarter"),
        ),
        task_table(
            "Median control step of the first success (trials that succeeded)",
            names,
            scorers,
            lambda task, scorer: _median_step(success.get(task, {}).get(scorer)),
        ),
        task_table("Success at the last step", names, scorers, cell("success_final")),
    ]
    if any(task.simulator == "metaworld" for task in tasks):
        parts.append(task_table("MetaWorld's info['success'], any step", names, scorers, cell("metaworld_success_any")))
    by_set = {
        (task, scorer): entry["success_any_by_set"]
        for task, row in success.items()
        for scorer, entry in row.items()
        if "success_any_by_set" in entry
    }
    if by_set:
        seeds = sorted({seed for values in by_set.values() for seed in values}, key=int)
        parts.append(
            section(
                "Success at any step per protocol set (the initial positions of one seed)",
                ["Task", "Scorer", *(f"seed {seed}" for seed in seeds)],
                [
                    [task, scorer, *(f"{values[seed]:.2f}" if seed in values else "-" for seed in seeds)]
                    for (task, scorer), values in by_set.items()
                ],
            )
        )
    return parts


def signal_sections(results: dict) -> list[str]:
    """table.md's closed-loop signal tables (random and gradient moves, by distance); none for a run
    whose columns had no signal."""
    success, scorers, names = results["success"], results["scorers"], results["tasks"]
    if not any("probe_signal_agreement" in entry for row in success.values() for entry in row.values()):
        return []

    def agreement(task, scorer):
        entry = success.get(task, {}).get(scorer) or {}
        if "probe_signal_agreement" not in entry:
            return "-"
        return f"{entry['probe_signal_agreement']:.2f} ({entry['probe_moves']})"

    parts = [
        task_table(
            "Closed-loop signal: share of the random moves whose signal had the sign of the true change of "
            "distance (moves in brackets; 0.5 is a coin)",
            names,
            scorers,
            agreement,
        )
    ]
    for kind, title, overall in (
        (
            "probe",
            "Closed-loop signal agreement by the distance to the goal before the move (agreement, moves)",
            False,
        ),
        (
            "gradient",
            "The same for the gradient moves (and their repeats, controller.follow): all distances, then by"
            " distance (agreement, moves; the paper's controller does not read these signals)",
            True,
        ),
    ):
        rows = []
        for task, row in success.items():
            for scorer, entry in row.items():
                if f"{kind}_signal_by_distance" in entry:
                    cells = _bin_cells(entry[f"{kind}_signal_by_distance"])
                    if overall:
                        cells = [f"{entry[f'{kind}_signal_agreement']:.2f} ({entry[f'{kind}_moves']})", *cells]
                    rows.append([task, scorer, *cells])
        labels = ["all", *PROBE_DISTANCE_LABELS] if overall else list(PROBE_DISTANCE_LABELS)
        parts.append(section(title, ["Task", "Scorer", *labels], rows))
    return parts


def text_accuracy_sections(cfg: EvalConfig, results: dict) -> list[str]:
    """table.md's text accuracy A (Table 5) and A of each CLIP column by |y2 - y1|."""
    parts = []
    if results.get("text_accuracy"):
        accuracy = results["text_accuracy"]
        clip_scorers = [scorer.name for scorer in cfg.scorers if scorer.kind == "clip"]
        parts.append(
            task_table(
                f"Text accuracy A on {cfg.text_accuracy_pairs} held-out pairs per task (as in Table 5)"
                + (
                    "; perturbed columns: -, the held-out images are clean"
                    if any(map(cfg.perturbs_images, cfg.scorers))
                    else ""
                ),
                results["tasks"],
                clip_scorers,
                lambda task, scorer: f"{accuracy[task][scorer]:.3f}" if scorer in accuracy.get(task, {}) else "-",
            )
        )
    for scorer, rows in _gap_rows(results.get("text_accuracy_by_gap") or {}).items():
        parts.append(
            section(
                f"Text accuracy A of {scorer} by |y2 - y1| (accuracy, pairs)",
                ["Task", *GAP_LABELS],
                [[task, *_bin_cells(bins)] for task, bins in rows.items()],
            )
        )
    return parts


def _value(value, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def move_signal_sections(table: dict) -> list[str]:
    """table.md's sections for ``move_signal.move_signal_table``'s answer."""
    from clipft.train.moves import DISTANCE_LABELS, SIZE_LABELS

    rows, by_size, by_distance = [], [], []
    for task, columns in table.items():
        for scorer, metrics in columns.items():
            rows.append(
                [
                    task,
                    scorer,
                    f"{_value(metrics['agreement'])} ({metrics['agreement_moves']})",
                    f"{_value(metrics['still_abs_median'], 3)} / {_value(metrics['still_abs_p90'], 3)} "
                    f"({metrics['still_moves']})",
                    f"{_value(metrics['moving_abs_median'], 3)} ({metrics['moving_moves']})",
                    _value(metrics["still_to_moving"]),
                    _value(metrics["progress_correlation"]),
                ]
            )
            for target, key in ((by_size, "agreement_by_size"), (by_distance, "agreement_by_distance")):
                cells = [f"{_value(value)} ({count})" for value, count in metrics[key].values()]
                target.append([task, scorer, *cells])
    return [
        section(
            "Signal on held-out controller moves: sign agreement on moves that changed the distance, "
            "abs(R1 - R2) on moves of the arm alone (median / p90) and on moves of the object (median), "
            "their ratio, and the per-trial correlation of the accumulated signal with -distance",
            ["Task", "Scorer", "agreement", "arm alone", "object moved", "ratio", "correlation"],
            rows,
        ),
        section("Move sign agreement by the move's change of distance", ["Task", "Scorer", *SIZE_LABELS], by_size),
        section(
            "Move sign agreement by the distance to the goal before the move",
            ["Task", "Scorer", *DISTANCE_LABELS],
            by_distance,
        ),
    ]


def write_csv(path: Path, success: dict) -> None:
    """results.csv: one row per (task, column) of the success figures."""
    import pandas as pd

    rows = [
        [
            task,
            scorer,
            entry["trials"],
            entry["success_any"],
            *entry["success_any_ci95"],
            entry["success_final"],
            entry["metaworld_success_any"],
            entry["metaworld_success_final"],
            entry.get("probe_signal_agreement"),
            entry.get("gradient_signal_agreement"),
            entry.get("success_first_quarter"),
            entry.get("first_success_median"),
        ]
        for task, row in success.items()
        for scorer, entry in row.items()
    ]
    # object columns: every value written as Python writes it (an int stays an int), None as empty
    frame = pd.DataFrame(rows, columns=list(CSV_COLUMNS), dtype=object)
    frame.to_csv(path, index=False, na_rep="", lineterminator="\r\n")


def column_perturbations(cfg: EvalConfig) -> dict[str, str]:
    """{column: its perturbation in words} of the columns whose images are perturbed (empty: none is)."""
    return {
        scorer.name: cfg.column_perturbation(scorer).describe()
        for scorer in cfg.scorers
        if cfg.column_perturbation(scorer).active and scorer.kind != "ppo"
    }


def perturbation_sections(cfg: EvalConfig) -> list[str]:
    """table.md's note of the perturbed columns and their render path (every trial's draw is in
    episodes.jsonl), first, so that a model card's copy of the tables says so too."""
    perturbed = column_perturbations(cfg)
    if not perturbed:
        return []
    reference = set(cfg.reference_path_columns())

    def path(scorer) -> str:
        if scorer.kind != "clip":
            return "takes no images"
        return "fast path" if cfg.fast_render and scorer.name not in reference else "reference path"

    rows = [[scorer.name, perturbed[scorer.name], path(scorer)] for scorer in cfg.scorers if scorer.name in perturbed]
    title = "Perturbation of the images (drawn per trial from seed, task and trial)"
    return [section(title, ["Scorer", "perturbation", "render"], rows)]


def write_outputs(output: Path, cfg: EvalConfig, tasks: list[TaskSpec], results: dict, episodes_path: Path) -> None:
    """table.md, results.json, results.csv and the plots of ``results``."""
    if perturbed := column_perturbations(cfg):
        results["perturbation"] = perturbed
    parts = [
        *perturbation_sections(cfg),
        *success_sections(tasks, results),
        *signal_sections(results),
        *text_accuracy_sections(cfg, results),
    ]
    if results.get("move_signal"):
        parts += move_signal_sections(results["move_signal"])
    (output / "table.md").write_text("\n".join(parts))
    (output / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    write_csv(output / "results.csv", results["success"])
    plot_results(output, tasks, results, episodes_path)
