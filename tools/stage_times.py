"""Run a DVC command and time each stage it runs, from its output.

    python -m tools.stage_times [--json FILE] -- dvc repro
    python -m tools.stage_times -- dvc exp run -S seed=1

DVC prints "Running stage 'NAME':" when a stage starts; a stage ends where the next one starts
or the command ends, so each time includes DVC's own hashing and lock writing for it. Prints a
table (slowest first, grouped by stage family) and the total; `--json` keeps the numbers, and is
rewritten as each stage starts (the finished stages, and the one running), so a run that is
killed keeps its finished stages' times: a study resumed from the DVC cache sums its parts.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from collections import defaultdict

from pipeline.core.io import write_text_atomic

START = re.compile(r"Running stage '([^']+)'")


def run(cmd: list[str], on_stage=None) -> tuple[int, list[tuple[str, float]], float]:
    """Run `cmd`, echoing its output; `on_stage(stages)` is called as each stage starts."""
    t0 = time.perf_counter()
    stages: list[tuple[str, float]] = []
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1) as proc:
        assert proc.stdout is not None
        for line in proc.stdout:
            sys.stdout.write(line)
            m = START.search(line)
            if m:
                stages.append((m.group(1), time.perf_counter() - t0))
                if on_stage:
                    on_stage(stages)
        rc = proc.wait()
    return rc, stages, time.perf_counter() - t0


def progress(path: str, cmd: list[str]):
    """The --json record while the command runs: every finished stage, and the one started."""

    def write(stages: list[tuple[str, float]]) -> None:
        finished = durations(stages[:-1], stages[-1][1])  # each ends where the next one started
        record = {"command": cmd, "exit": None, "running": stages[-1][0], "stages": finished}
        write_text_atomic(path, json.dumps(record, indent=2))

    return write


def durations(stages: list[tuple[str, float]], total: float) -> dict[str, float]:
    ends = [t for _, t in stages[1:]] + [total]
    return {name: round(end - start, 1) for (name, start), end in zip(stages, ends)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write {stage: seconds, ...} and the total here")
    ap.add_argument("cmd", nargs=argparse.REMAINDER, help="the command, after --")
    args = ap.parse_args()
    cmd = args.cmd[1:] if args.cmd[:1] == ["--"] else args.cmd
    if not cmd:
        ap.error("give the command after --, e.g. -- dvc repro")
    rc, stages, total = run(cmd, progress(args.json, cmd) if args.json else None)
    times = durations(stages, total)
    family: dict[str, float] = defaultdict(float)
    for name, sec in times.items():
        family[name.split("@")[0]] += sec
    print(f"\n{'stage family':24s} {'seconds':>8s} {'stages':>6s}")
    for name, sec in sorted(family.items(), key=lambda kv: -kv[1]):
        print(f"{name:24s} {sec:8.1f} {sum(1 for s in times if s.split('@')[0] == name):6d}")
    print(f"{'total':24s} {total:8.1f} {len(times):6d}  (exit {rc})")
    if args.json:
        record = {"command": cmd, "exit": rc, "total_s": round(total, 1), "stages": times}
        write_text_atomic(args.json, json.dumps(record, indent=2))
    sys.exit(rc)


if __name__ == "__main__":
    main()
