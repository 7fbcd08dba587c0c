"""Fault injection: kill -9 clipft collect, train and eval at random moments, resume, compare.

Each command runs once uninterrupted (the reference), then again in a process group of its own
that is killed with SIGKILL at random moments (each restart with ``--resume``) and finally
resumed to the end. The result must equal the reference: the same samples (every column and
image byte), the same final weights, the same trial records; and whatever was finished when a
kill struck (saved episodes, complete checkpoints, recorded trials) must be in the result.

With ``--aim window`` the kills are aimed instead at the moments where a kill can do damage:
for collect while an episode is being saved (its PNGs under ``images/``) or while the newest data
file is not yet sealed (no parquet footer, or no episode-metadata file beside it); for train while
a checkpoint is being written (``checkpoints/.step-N.partial`` exists); for eval right after a
trial record is appended. The harness polls the output folder, freezes the process group with
SIGSTOP the moment the window opens, checks that it is still open (so the kill provably lands
inside it) and then sends SIGKILL.

Run: ``make faults`` (``python scripts/fault_injection.py --kills 3``; ``--only train`` ...).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ENVIRONMENT = {
    **os.environ,
    "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
    "HF_HUB_OFFLINE": "1",
    "PYTHONPATH": str(Path(__file__).resolve().parents[1]),
}
TASK = "drawer-close"
COLLECT = ["--task", TASK, "--samples", "300", "--image-size", "64", "--episode-steps", "300"]
TRAIN = [
    "--model.architecture", "clipft-tiny-p16-112", "--steps", "40", "--pairs-per-step", "8", "--warmup-steps", "2",
    "--checkpoint-every", "5", "--keep-checkpoints", "2", "--eval-every", "20", "--log-every", "1",
    "--data.validation-fraction", "0.34", "--data.validation-pairs", "50", "--cpu", "true", "--threads", "1",
]  # fmt: skip
CHECKPOINT_EVERY = 5
AIM = "random"
"""``random``: kills at random moments; ``window``: aimed at the windows where a kill can do damage."""


def clipft(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "clipft.cli", *arguments]


def run(command: list[str], log: Path) -> tuple[int, float]:
    start = time.perf_counter()
    with log.open("a") as stream:
        stream.write(f"\n$ {' '.join(command)}\n")
        stream.flush()
        code = subprocess.run(command, stdout=stream, stderr=stream, env=ENVIRONMENT).returncode
    return code, time.perf_counter() - start


def _wait_for_group(group: int, timeout: float) -> bool:
    """True once no process of ``group`` is left (a killed parent's workers must exit on their own)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.2)
    return False


def _kill(process: subprocess.Popen, parent_only: bool, frozen: bool) -> int:
    """SIGKILL ``process``'s group, or with ``parent_only`` the parent alone (its workers must then
    exit by themselves; a ``frozen`` group, stopped with SIGSTOP, is first let go on with SIGCONT)
    and wait for it; 1 when workers were still left a minute later (then killed), else 0."""
    if not parent_only:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        _wait_for_group(process.pid, 10)
        return 0
    os.kill(process.pid, signal.SIGKILL)
    if frozen:
        os.killpg(process.pid, signal.SIGCONT)
    process.wait()
    if _wait_for_group(process.pid, 60):
        return 0
    os.killpg(process.pid, signal.SIGKILL)
    return 1


POLL_S = 0.002
"""How often a window is polled for (a checkpoint write or an episode's sealing takes tens of ms)."""


def _key(state: str | None) -> str | None:
    """A window's opening is told by the first word of its description (a file, a size)."""
    return state.split()[0] if state else None


def run_killed_in_windows(
    command, resume, windows, rng, log, after_kill, timeout, left_by_kill, parent_only=False
) -> dict:
    """Start ``command``; for each ``(name, is_open)`` of ``windows`` wait until ``is_open()`` returns a
    description whose first word is new (letting 0-2 openings pass, so the kills fall on different episodes or checkpoints),
    SIGSTOP the process group, check ``is_open()`` again (the kill then lands provably inside the
    window), SIGKILL it (the parent alone with ``parent_only``), note ``left_by_kill()`` (what the kill
    left), call ``after_kill()`` and restart with ``resume``; then let the last resume finish."""
    kills, orphans, snapshots, aimed = 0, 0, [], []
    current = command
    for name, is_open in windows:
        skip = rng.randint(0, 2)
        with log.open("a") as stream:
            stream.write(f"\n$ {' '.join(current)}   (SIGKILL in window {name}, after {skip} openings)\n")
            stream.flush()
            process = subprocess.Popen(current, stdout=stream, stderr=stream, env=ENVIRONMENT, start_new_session=True)
            start, seen, hit = time.monotonic(), 0, None
            last = _key(is_open())  # what the last kill left (an old record, a stale partial) is no opening
            while process.poll() is None and time.monotonic() - start < timeout:
                state = is_open()
                key = _key(state)
                if key is not None and key != last:  # a new opening: another episode, checkpoint or record
                    seen += 1
                    if seen > skip:
                        os.killpg(process.pid, signal.SIGSTOP)
                        hit = {"window": name, "detected": state, "inside_at_kill": is_open() is not None,
                               "after_s": round(time.monotonic() - start, 2)}  # fmt: skip
                        break
                last = key
                time.sleep(POLL_S)
            if hit is None:
                stream.write("(finished, or timed out, before the window opened)\n")
                if process.poll() is None:
                    os.killpg(process.pid, signal.SIGKILL)
                    process.wait()
                current = resume
                continue
            orphans += _kill(process, parent_only, frozen=True)
            hit["damage"] = left_by_kill()
            stream.write(f"(killed: {json.dumps(hit)})\n")
            kills += 1
            aimed.append(hit)
            snapshots.append(after_kill())
        current = resume
    code, _ = run(resume, log)
    return {"kills": kills, "resumes_completed": kills if code == 0 else 0, "orphan_workers": orphans,
            "exit_code": code, "aimed": aimed, "snapshots": snapshots}  # fmt: skip


def collect_windows(root: Path, kills: int) -> list:
    """Alternately: an episode being saved (its PNGs on disk) and the newest data file not sealed."""
    import pyarrow.parquet as parquet

    def saving() -> str | None:
        images = root / "images"
        try:
            count = sum(1 for _ in images.rglob("*.png")) if images.is_dir() else 0
        except OSError:  # the folder is being removed
            return None
        return "PNGs under images/" if count else None

    def unsealed() -> str | None:
        files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
        if not files:
            return None
        newest = files[-1]
        try:  # a file just opened holds only the 4-byte header "PAR1": read the footer itself
            parquet.read_metadata(newest)
            footer = True
        except Exception:
            footer = False
        episodes = root / "meta" / "episodes" / newest.parent.name / newest.name
        if footer and episodes.is_file():
            return None
        return f"{newest.relative_to(root)} {'sealed' if footer else 'without footer'}, metadata {'present' if episodes.is_file() else 'missing'}"

    return [(("episode saved", saving), ("data file unsealed", unsealed))[index % 2] for index in range(kills)]


def damage(root: Path) -> list[str]:
    """What a kill left in a dataset: the problems ``clipft repair --check`` lists."""
    from clipft.collect.integrity import inspect_dataset

    return inspect_dataset(root).problems if (root / "meta").exists() else ["no dataset yet"]


def partials(run_folder: Path) -> list[str]:
    """Checkpoints a kill left half-written."""
    return sorted(path.name for path in (run_folder / "checkpoints").glob(".step-*.partial"))


def torn_lines(output: Path) -> int:
    """Record files a kill left ending in a cut line."""
    paths = [output / "episodes.jsonl", *(output / ".workers").glob("*.jsonl")]
    return sum(1 for path in paths if path.is_file() and path.read_bytes()[-1:] not in (b"", b"\n"))


def checkpoint_window(run_folder: Path):
    def partial() -> str | None:
        found = sorted(path.name for path in (run_folder / "checkpoints").glob(".step-*.partial"))
        return found[-1] if found else None

    return ("checkpoint being written", partial)


def append_window(output: Path):
    def appended() -> str | None:
        sizes = [path.stat().st_size for path in [output / "episodes.jsonl", *(output / ".workers").glob("*.jsonl")]
                 if path.is_file()]  # fmt: skip
        return f"{sum(sizes)} bytes of records" if sum(sizes) else None

    return ("trial record appended", appended)


def run_killed(command, resume, kills_wanted, wall, rng, done, log, after_kill, output, parent_only=False) -> dict:
    """``_run_killed_once``; when fewer kills struck than wanted (a run faster than the reference
    ended before its kill), remove ``output`` and start over with kills sooner (four tries)."""
    for _attempt in range(4):
        outcome = _run_killed_once(command, resume, kills_wanted, wall, rng, done, log, after_kill, parent_only)
        if outcome["kills"] == kills_wanted:
            break
        shutil.rmtree(output, ignore_errors=True)
        wall /= 2
    return outcome


def _run_killed_once(command, resume, kills_wanted, wall, rng, done, log, after_kill, parent_only=False) -> dict:
    """Start ``command``; SIGKILL it (its process group, or with ``parent_only`` the parent alone)
    at a random moment of what is left of it (estimated from the reference's ``wall`` time and the
    fraction ``done()`` already finished), call ``after_kill()`` and restart with ``resume``,
    ``kills_wanted`` times; then let the last resume finish."""
    kills, orphans, snapshots, moments = 0, 0, [], []
    current = command
    for _ in range(kills_wanted):
        moment = rng.uniform(0.2, 0.9) * wall * (1 - done())
        moments.append(moment)
        with log.open("a") as stream:
            stream.write(f"\n$ {' '.join(current)}   (SIGKILL after {moment:.1f} s)\n")
            stream.flush()
            process = subprocess.Popen(current, stdout=stream, stderr=stream, env=ENVIRONMENT, start_new_session=True)
            try:
                process.wait(timeout=moment)
                stream.write("(finished before the kill)\n")
            except subprocess.TimeoutExpired:
                orphans += _kill(process, parent_only, frozen=False)
                kills += 1
                snapshots.append(after_kill())
        current = resume
    code, _ = run(resume, log)
    return {"kills": kills, "resumes_completed": kills if code == 0 else 0, "orphan_workers": orphans,
            "exit_code": code, "kill_after_s": [round(moment, 1) for moment in moments], "snapshots": snapshots}  # fmt: skip


def dataset_rows(root: Path) -> list[tuple]:
    """Every sample of a dataset, in order, as comparable tuples (image bytes included)."""
    import pyarrow.parquet as parquet

    rows = []
    for path in sorted((root / "data").glob("chunk-*/file-*.parquet")):
        for row in parquet.read_table(path).to_pylist():
            image = row.pop("observation.image")["bytes"]
            rows.append((row["rollout_episode"], row["rollout_step"], json.dumps(row, sort_keys=True), image))
    return rows


def saved_rows(root: Path) -> list[tuple]:
    """The rows of the intact episodes of a (possibly killed) dataset."""
    import pyarrow.parquet as parquet

    from clipft.collect.integrity import inspect_dataset

    if not (root / "meta").exists():
        return []
    kept = inspect_dataset(root).kept_episodes
    rows = []
    for path in sorted((root / "data").glob("chunk-*/file-*.parquet")):
        try:
            table = parquet.read_table(path).to_pylist()
        except Exception:
            continue
        for row in table:
            if row["episode_index"] < kept:
                image = row.pop("observation.image")["bytes"]
                rows.append((row["rollout_episode"], row["rollout_step"], json.dumps(row, sort_keys=True), image))
    return rows


def plain_lerobot_frames(root: Path) -> int:
    """Frames plain LeRobot loads from ``root`` (-1 when it cannot load it)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    try:
        return LeRobotDataset(f"clipft/metaworld-{TASK}", root=root, video_backend="pyav").num_frames  # no video
    except Exception:
        return -1


def check_collect(folder: Path, kills: int, rng: random.Random, log: Path) -> dict:
    reference, killed = folder / "collect-reference", folder / "collect-killed"
    code, wall = run(clipft("collect", *COLLECT, "--output", str(reference)), log)
    assert code == 0, f"reference collection failed (see {log})"
    command = clipft("collect", *COLLECT, "--output", str(killed))
    resume = clipft("collect", *COLLECT, "--output", str(killed), "--resume")
    if AIM == "window":
        windows = collect_windows(killed / TASK, kills)
        outcome = run_killed_in_windows(
            command,
            resume,
            windows,
            rng,
            log,
            lambda: saved_rows(killed / TASK),
            10 * wall,
            lambda: damage(killed / TASK),
        )
    else:
        outcome = run_killed(
            command, resume, kills, wall, rng, lambda: len(saved_rows(killed / TASK)) / 300, log,
            lambda: saved_rows(killed / TASK), killed,
        )  # fmt: skip
    expected = dataset_rows(reference / TASK)
    got = dataset_rows(killed / TASK) if plain_lerobot_frames(killed / TASK) >= 0 else []
    final = set(got)
    saved = [len(snapshot) for snapshot in outcome["snapshots"]]
    lost = sum(len(set(snapshot) - final) for snapshot in outcome.pop("snapshots"))
    return {
        **outcome,
        "saved_samples_at_each_kill": saved,
        "samples": len(got),
        "reference_samples": len(expected),
        "saved_samples_lost": lost,
        "plain_lerobot_frames": plain_lerobot_frames(killed / TASK),
        "equal": got == expected,
    }


def check_collect_workers(folder: Path, kills: int, rng: random.Random, log: Path) -> dict:
    """``collect --workers 2``, its parent alone killed: the workers must finish their saves and exit by
    themselves, and every sample saved in a shard must reach the merged dataset. (Which rollouts
    a resumed parallel run collects depends on the split, so this compares no reference.)"""
    killed = folder / "collect-workers-killed"
    arguments = ["collect", *COLLECT, "--workers", "2", "--output", str(killed)]

    def saved() -> set[tuple]:
        roots = [killed / TASK, *sorted((killed / ".shards" / TASK).glob("worker-*"))]
        return {(row[0], row[1], row[3]) for root in roots for row in saved_rows(root)}

    code, wall = run(clipft(*arguments[:-2], "--output", str(folder / "collect-workers-reference")), log)
    assert code == 0, f"reference collection failed (see {log})"
    outcome = run_killed(
        clipft(*arguments), clipft(*arguments, "--resume"), kills, wall, rng, lambda: len(saved()) / 300, log, saved,
        killed, parent_only=True,
    )  # fmt: skip
    final = {(row[0], row[1], row[3]) for row in saved_rows(killed / TASK)}
    snapshots = outcome.pop("snapshots")
    frames = plain_lerobot_frames(killed / TASK)
    return {
        **outcome,
        "kill": "parent only (workers must exit by themselves)",
        "saved_samples_at_each_kill": [len(snapshot) for snapshot in snapshots],
        "saved_samples_lost": sum(len(snapshot - final) for snapshot in snapshots),
        "samples": len(final),
        "plain_lerobot_frames": frames,
        "equal": len(final) == frames == 300,
    }


def _checkpoint_steps(run_folder: Path) -> list[int]:
    from clipft.train.run_folder import checkpoints

    return [int(path.name.split("-")[1]) for path in checkpoints(run_folder)]


def _logged_steps(run_folder: Path) -> int:
    path = run_folder / "metrics.jsonl"
    steps = [0]
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                steps.append(json.loads(line).get("step", 0))
            except ValueError:
                pass
    return max(steps)


def check_train(folder: Path, kills: int, rng: random.Random, log: Path) -> dict:
    from safetensors.torch import load_file

    data = folder / "collect-reference" / TASK
    if not data.exists():
        run(clipft("collect", *COLLECT, "--output", str(folder / "collect-reference")), log)
    arguments = ["train", *TRAIN, "--data.datasets", f"[{data}]"]
    reference, killed = folder / "train-reference", folder / "train-killed"
    code, wall = run(clipft(*arguments, "--output", str(reference)), log)
    assert code == 0, f"reference training failed (see {log})"
    command = clipft(*arguments, "--output", str(killed))
    resume = clipft(*arguments, "--output", str(killed), "--resume")
    state = lambda: {"checkpoints": _checkpoint_steps(killed), "logged_step": _logged_steps(killed)}  # noqa: E731
    if AIM == "window":
        windows = [checkpoint_window(killed)] * kills
        outcome = run_killed_in_windows(command, resume, windows, rng, log, state, 10 * wall, lambda: partials(killed))
    else:
        outcome = run_killed(
            command, resume, kills, wall, rng, lambda: max(_checkpoint_steps(killed), default=0) / 40, log, state,
            killed,
        )  # fmt: skip
    snapshots = outcome.pop("snapshots")
    # a checkpoint is lost when the newest complete one is older than the one a kill may cut short
    lost = sum(
        1
        for snapshot in snapshots
        if (
            max(snapshot["checkpoints"], default=0)
            < (snapshot["logged_step"] // CHECKPOINT_EVERY - 1) * CHECKPOINT_EVERY
        )
    )
    expected = load_file(reference / "export" / "open_clip_model.safetensors")
    actual = load_file(killed / "export" / "open_clip_model.safetensors")
    equal = expected.keys() == actual.keys() and all(bool((expected[k] == actual[k]).all()) for k in expected)
    metrics = [
        json.loads(line)["step"] for line in (killed / "metrics.jsonl").read_text().splitlines() if '"loss"' in line
    ]
    return {
        **outcome,
        "at_each_kill": snapshots,
        "steps_redone": [s["logged_step"] - max(s["checkpoints"], default=0) for s in snapshots],
        "checkpoints_lost": lost,
        "metrics_rows_once_per_step": metrics == list(range(1, 41)),
        "equal": equal and metrics == list(range(1, 41)),
    }


EVAL_SUITE = """tasks: drawer-open
trials: 8
steps: 40
lockstep: 2
image_size: 64
substeps: 2
threads: 1
scorers:
- name: Goal
  kind: goal
- name: tiny
  kind: clip
  model:
    architecture: clipft-tiny-p16-112
    pretrained: local-dir:{export}
"""


def _records(output: Path) -> list[str]:
    lines = []
    for path in [output / "episodes.jsonl", *sorted((output / ".workers").glob("worker-*.jsonl"))]:
        if path.is_file():
            lines += [line for line in path.read_text().split("\n")[:-1] if line.strip()]
    return lines


def _canonical(lines) -> list[str]:
    records = [json.loads(line) for line in lines]
    unique = {(r["task"], r["scorer"], r["trial"]): json.dumps(r, sort_keys=True) for r in records}
    return [unique[key] for key in sorted(unique)]


def check_eval(folder: Path, kills: int, rng: random.Random, log: Path, workers: int = 1) -> dict:
    export = folder / "train-reference" / "export"
    if not export.exists():
        check_train(folder, 0, rng, log)
    suite = folder / "suite.yaml"
    suite.write_text(EVAL_SUITE.format(export=export))
    name = f"eval-workers{workers}"
    reference, killed = folder / f"{name}-reference", folder / f"{name}-killed"
    arguments = ["eval", str(suite), "--workers", str(workers)]
    code, wall = run(clipft(*arguments, "--output", str(reference)), log)
    assert code == 0, f"reference evaluation failed (see {log})"
    command = clipft(*arguments, "--output", str(killed))
    resume = clipft(*arguments, "--output", str(killed), "--resume")
    recorded = lambda: _canonical(_records(killed))  # noqa: E731
    if AIM == "window":
        windows = [append_window(killed)] * kills
        outcome = run_killed_in_windows(
            command, resume, windows, rng, log, recorded, 10 * wall, lambda: torn_lines(killed), parent_only=workers > 1
        )
    else:
        outcome = run_killed(
            command, resume, kills, wall, rng, lambda: len(recorded()) / 16, log, recorded, killed,
            parent_only=workers > 1,
        )  # fmt: skip
    snapshots = outcome.pop("snapshots")
    expected = _canonical(_records(reference))
    got_lines = _records(killed)
    got = _canonical(got_lines)
    final = set(got)
    return {
        **outcome,
        "kill": "parent only (workers must exit by themselves)" if workers > 1 else "process group",
        "trials_recorded_at_each_kill": [len(snapshot) for snapshot in snapshots],
        "trials_lost": sum(len(set(snapshot) - final) for snapshot in snapshots),
        "trials": len(got),
        "duplicate_records": len(got_lines) - len(got),
        "reference_trials": len(expected),
        "equal": got == expected and len(got_lines) == len(got),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=3, help="kills per command (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the kill moments")
    parser.add_argument(
        "--only", choices=["collect", "collect-workers", "train", "eval", "eval-workers"], action="append"
    )
    parser.add_argument("--keep", type=Path, default=None, help="work in this folder and keep it")
    parser.add_argument(
        "--aim", choices=["random", "window"], default="random",
        help="kill at random moments, or aimed at episode saves, checkpoint writes and record appends",
    )  # fmt: skip
    args = parser.parse_args(argv)
    global AIM
    AIM = args.aim
    sys.path.insert(0, ENVIRONMENT["PYTHONPATH"])
    rng = random.Random(args.seed)
    folder = args.keep or Path(tempfile.mkdtemp(prefix="clipft-faults-"))
    folder.mkdir(parents=True, exist_ok=True)
    log = folder / "log.txt"
    checks = {
        "collect": check_collect,
        "collect-workers": check_collect_workers,
        "train": check_train,
        "eval": check_eval,
        "eval-workers": lambda *a: check_eval(*a, workers=2),
    }
    results = {}
    for name in args.only or list(checks):
        start = time.perf_counter()
        results[name] = {**checks[name](folder, args.kills, rng, log), "wall_s": round(time.perf_counter() - start)}
        print(f"{name}: {json.dumps(results[name])}", flush=True)
    (folder / "faults.json").write_text(json.dumps(results, indent=2) + "\n")
    ok = all(
        r["resumes_completed"] == r["kills"] and r["equal"] and not r.get("orphan_workers") for r in results.values()
    ) and not any(
        r.get("saved_samples_lost") or r.get("checkpoints_lost") or r.get("trials_lost") for r in results.values()
    )
    kills = sum(r["kills"] for r in results.values())
    print(f"{kills} kills; {'every kill survived, nothing finished lost' if ok else 'FAILED'}; details in {folder}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
