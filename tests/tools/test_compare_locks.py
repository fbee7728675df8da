"""tools/compare_locks.py: which outputs two locks agree on, and the exit code of a proof."""

import yaml

from tools.compare_locks import compare, main


def lock(**outs: str) -> dict:
    return {
        "schema": "2.0",
        "stages": {f"s{i}": {"outs": [{"path": p, "md5": h}]} for i, (p, h) in enumerate(outs.items())},
    }


OLD = lock(**{"data/a.zarr": "1", "reports/timings/t.json": "2", "data/gone": "3"})
NEW = lock(**{"data/a.zarr": "1", "reports/timings/t.json": "9", "data/added": "4"})


def test_sorts_every_output_into_one_bucket():
    c = compare(OLD, NEW)
    assert (c.same, c.differ, c.only_old, c.only_new) == (
        ["data/a.zarr"],
        ["reports/timings/t.json"],
        ["data/gone"],
        ["data/added"],
    )


def test_exit_code_is_1_unless_every_difference_is_allowed(tmp_path, capsys):
    old, new = tmp_path / "old.lock", tmp_path / "new.lock"
    old.write_text(yaml.safe_dump(OLD))
    new.write_text(yaml.safe_dump(NEW))
    assert main([str(old), str(new)]) == 1
    assert "data/gone" in capsys.readouterr().err
    assert main([str(old), str(new), "--allow", "reports/timings/", "data/gone"]) == 0
    assert main([str(old), str(old)]) == 0


def test_stages_narrows_the_comparison_to_matching_stage_names():
    c = compare(OLD, NEW, stages=["s0"])
    assert (c.same, c.differ, c.only_old, c.only_new) == (["data/a.zarr"], [], [], [])


def test_drop_segment_matches_a_lock_from_before_the_seed_folders():
    seeded = lock(**{"data/s0/a.zarr": "1", "reports/timings/s0/t.json": "9", "data/added": "4"})
    c = compare(OLD, seeded, drop="s0")
    assert c.same == ["data/a.zarr"] and c.differ == ["reports/timings/t.json"] and c.only_new == ["data/added"]
