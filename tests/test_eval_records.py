"""clipft.eval.records: records appended whole, a cut last line dropped, worker files absorbed once."""

import json

from clipft.eval.records import (
    WORKERS,
    absorb_worker_records,
    append_records,
    done_trials,
    read_records,
    repair_records,
)


def line(task, scorer, trial):
    return json.dumps({"task": task, "scorer": scorer, "trial": trial}) + "\n"


def test_a_cut_last_line_is_dropped_and_new_records_start_on_a_fresh_line(tmp_path):
    path = tmp_path / "episodes.jsonl"
    repair_records(path)  # no file: nothing to do
    assert read_records(path) == [] and done_trials(path) == {}
    append_records(path, line("t", "Goal", 0) + line("t", "Goal", 1))
    path.write_bytes(path.read_bytes() + b'{"task": "t", "sco')  # a kill mid-write
    repair_records(path)
    append_records(path, line("t", "tiny", 0))
    assert [record["trial"] for record in read_records(path)] == [0, 1, 0]
    assert done_trials(path) == {("t", "Goal"): {0, 1}, ("t", "tiny"): {0}}


def test_worker_records_are_absorbed_once_in_worker_order_and_their_folder_removed(tmp_path):
    episodes = tmp_path / "episodes.jsonl"
    absorb_worker_records(tmp_path, episodes)  # no workers' folder: nothing to do
    assert not episodes.exists()
    append_records(episodes, line("t", "Goal", 0))
    folder = tmp_path / WORKERS
    folder.mkdir()
    (folder / "worker-1.jsonl").write_text(line("t", "Goal", 3) + line("t", "Goal", 0))  # 0: already kept
    (folder / "worker-0.jsonl").write_text(line("t", "Goal", 2) + '{"task": "t", "scor')  # cut by a kill
    absorb_worker_records(tmp_path, episodes)
    assert [record["trial"] for record in read_records(episodes)] == [0, 2, 3]
    assert not folder.exists()
