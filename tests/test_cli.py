import subprocess
import sys

import pytest

from tests.conftest import ROOT, run_env


def cli(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "pipeline", *args], cwd=cwd, capture_output=True, text=True, env=run_env()
    )


def test_help_lists_stages():
    r = cli("--help")
    assert r.returncode == 0
    assert "collect-demos" in r.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["collect-demos", "--task", "stack"], "unknown task 'stack'"),
        (["collect-demos", "--task", "lift", "--params", "missing.yaml"], "params file not found"),
    ],
)
def test_clear_errors(args, message):
    r = cli(*args)
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_bad_yaml_and_bad_values(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim: [unclosed\n")
    r = cli("collect-demos", "--task", "lift", "--params", str(bad))
    assert r.returncode == 2 and "not valid YAML" in r.stderr
    worse = tmp_path / "worse.yaml"
    worse.write_text("sim: {image_size: 84}\ndemos: {n: 0}\n")
    r = cli("collect-demos", "--task", "lift", "--params", str(worse))
    assert r.returncode == 2 and "demos.n" in r.stderr and "Traceback" not in r.stderr
    typo = tmp_path / "typo.yaml"
    typo.write_text("sim: {image_size: 84}\ndemos: {nn: 3}\n")
    r = cli("collect-demos", "--task", "lift", "--params", str(typo))
    assert r.returncode == 2 and "demos.nn" in r.stderr
