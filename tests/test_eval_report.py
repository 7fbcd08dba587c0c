"""clipft.eval.report: table.md sections and results.csv in the format earlier evaluations wrote."""

from clipft.eval.report import CSV_COLUMNS, move_signal_sections, section, task_table, write_csv

ENTRY = {
    "trials": 2,
    "success_any": 0.5,
    "success_any_ci95": [0.09453, 0.90547],
    "success_final": None,  # stopped at success: not measured
    "metaworld_success_any": 1.0,
    "metaworld_success_final": None,
    "success_first_quarter": 0.0,
    "first_success_median": None,
}


def test_a_section_is_a_title_and_a_markdown_table():
    assert section("Success", ["Task", "Goal"], [["box", "1.00"], ["chair", "-"]]) == (
        "### Success\n\n| Task | Goal |\n|---|---|\n| box | 1.00 |\n| chair | - |\n"
    )
    assert section("Empty", ["Task", "Scorer"], []) == "### Empty\n\n| Task | Scorer |\n|---|---|\n"
    table = task_table("A", ["box", "chair"], ["Goal", "tiny"], lambda task, scorer: f"{task[0]}{scorer[0]}")
    assert table.splitlines()[2:] == [
        "| Task | Goal | tiny |",
        "|---|---|---|",
        "| box | bG | bt |",
        "| chair | cG | ct |",
    ]


def test_results_csv_has_one_row_per_cell_and_leaves_unmeasured_figures_empty(tmp_path):
    success = {
        "box": {"Goal": ENTRY | {"probe_signal_agreement": 0.75, "first_success_median": 12.0}},
        "chair": {'tiny "a", b': ENTRY | {"trials": 30}},
    }
    write_csv(tmp_path / "results.csv", success)
    assert (tmp_path / "results.csv").read_bytes().decode() == (
        ",".join(CSV_COLUMNS) + "\r\n"
        "box,Goal,2,0.5,0.09453,0.90547,,1.0,,0.75,,0.0,12.0\r\n"
        'chair,"tiny ""a"", b",30,0.5,0.09453,0.90547,,1.0,,,,0.0,\r\n'
    )
    write_csv(tmp_path / "empty.csv", {})
    assert (tmp_path / "empty.csv").read_text() == ",".join(CSV_COLUMNS) + "\n"


def test_move_signal_sections_give_each_metric_and_both_binnings():
    metrics = {
        "agreement": 0.6,
        "agreement_moves": 10,
        "still_abs_median": 0.001,
        "still_abs_p90": None,
        "still_moves": 3,
        "moving_abs_median": 0.02,
        "moving_moves": 7,
        "still_to_moving": None,
        "progress_correlation": 0.4,
        "agreement_by_size": {"< 2 mm": [None, 0], "2-5 mm": [0.5, 2], "5-10 mm": [1.0, 1], ">= 10 mm": [0.0, 1]},
        "agreement_by_distance": {"< 5 cm": [0.5, 2], "5-10 cm": [None, 0], "10-20 cm": [1.0, 1], ">= 20 cm": [0, 1]},
    }
    overall, by_size, by_distance = move_signal_sections({"drawer-open": {"tiny": metrics}})
    assert overall.endswith("| drawer-open | tiny | 0.60 (10) | 0.001 / - (3) | 0.020 (7) | - | 0.40 |\n")
    assert by_size.endswith("| drawer-open | tiny | - (0) | 0.50 (2) | 1.00 (1) | 0.00 (1) |\n")
    assert by_distance.endswith("| drawer-open | tiny | 0.50 (2) | - (0) | 1.00 (1) | 0.00 (1) |\n")
