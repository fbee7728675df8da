import json
import sys

from tools.stage_times import durations, run


def test_durations_end_where_the_next_stage_starts():
    assert durations([("a", 0.0), ("b@x", 2.5), ("b@y", 4.0)], 10.0) == {"a": 2.5, "b@x": 1.5, "b@y": 6.0}
    assert durations([], 3.0) == {}


def test_run_times_the_stages_of_a_command(tmp_path):
    script = "import time\nprint(\"Running stage 'one':\")\ntime.sleep(0.3)\nprint(\"Running stage 'two':\")\n"
    rc, stages, total = run([sys.executable, "-c", script])
    assert rc == 0 and [s for s, _ in stages] == ["one", "two"]
    times = durations(stages, total)
    assert times["one"] >= 0.3 and total >= 0.3


def test_cli_writes_json_and_passes_the_exit_code(tmp_path):
    import subprocess

    out = tmp_path / "t.json"
    script = "print(\"Running stage 'x@1':\"); raise SystemExit(3)"
    r = subprocess.run(
        [sys.executable, "-m", "tools.stage_times", "--json", str(out), "--", sys.executable, "-c", script],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 3
    data = json.loads(out.read_text())
    assert data["exit"] == 3 and list(data["stages"]) == ["x@1"]
    assert "x " in r.stdout and "total" in r.stdout


def test_the_json_holds_the_finished_stages_while_the_command_runs(tmp_path):
    from tools.stage_times import progress

    out = tmp_path / "t.json"
    seen = []
    write = progress(str(out), ["dvc", "repro"])

    def record(stages):
        write(stages)
        seen.append(json.loads(out.read_text()))

    script = "import time\nprint(\"Running stage 'a':\")\ntime.sleep(0.2)\nprint(\"Running stage 'b':\")\n"
    run([sys.executable, "-c", script], record)
    assert [s["running"] for s in seen] == ["a", "b"] and seen[0]["stages"] == {}
    assert list(seen[1]["stages"]) == ["a"] and seen[1]["stages"]["a"] >= 0.2  # a killed run keeps a's time
    assert seen[1]["exit"] is None
