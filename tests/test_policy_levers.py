"""benchmarks/policy_levers.py: which variants share trained weights, and the weights cache."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import policy_levers as L  # noqa: E402

from pipeline.core.params import validate  # noqa: E402
from pipeline.core.profiles import profile_params  # noqa: E402
from pipeline.core.task_config import PolicyConfig  # noqa: E402

STORE = SimpleNamespace(episode_ends=np.array([150, 310, 470]))


def key(name: str, seed: int = 0, store=STORE) -> str:
    v = L.SETS["pusht"][1][name]
    base = profile_params("pusht", Path(__file__).resolve().parents[1])["policy"]
    cfg = validate(PolicyConfig, L.merged(base, v.policy), "policy")
    return L.training_key("flow", cfg.model_dump(), v.demos, seed, store, v.lr_floor, v.image_size)


def test_execution_and_sampling_variants_share_the_weights():
    assert key("demos200") == key("demos200-action4") == key("demos200-steps10")


def test_training_params_seed_and_store_give_other_weights():
    other = SimpleNamespace(episode_ends=np.array([150, 310, 471]))
    keys = {
        key("demos200"),
        key("demos200-epochs12"),
        key("base"),
        key("demos200", seed=1),
        key("demos200", store=other),
    }
    assert len(keys) == 5
    assert key("demos200-lrfloor0.1") != key("demos200")  # the floor changes the weights, not the params
    assert key("demos200-img48") != key("demos200")  # other pixels, other weights


def test_sized_demos_collects_the_draw_again_at_that_size_once(tmp_path, monkeypatch):
    raw = profile_params("pusht", Path(__file__).resolve().parents[1])
    raw["demos"]["workers"] = 1
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(raw))
    store = L.sized_demos("pusht", 32, 2, params, tmp_path / "keep", tmp_path / "tmp")
    assert store.n_episodes == 2 and store.attrs["image_size"] == 32
    assert store.read("top_image", 0, 1).shape[1:3] == (32, 32)  # the frames at the asked size
    calls = []
    monkeypatch.setattr(L.collect_demos, "run", lambda *a: calls.append(a))
    again = L.sized_demos("pusht", 32, 2, params, tmp_path / "keep", tmp_path / "tmp")
    assert calls == [] and again.n_episodes == 2  # kept: not collected again
    one = L.sized_demos("pusht", 32, 1, params, tmp_path / "keep", tmp_path / "tmp")
    assert calls == [] and one.n_episodes == 1  # the first demo of the kept two, not a new collection
    assert (one.read("top_image", 0, 1) == store.read("top_image", 0, 1)).all()


def test_variants_state_their_epochs_whatever_the_profile_sets():
    assert json.loads(key("base"))["policy"]["train"]["epochs"] == 16
    assert json.loads(key("demos200-epochs12"))["policy"]["train"]["epochs"] == 12


class FakePolicy:
    def save(self, d: Path) -> None:
        d.mkdir(parents=True)
        (d / "model.pt").write_bytes(b"w")


def test_weights_are_trained_once_and_keep_their_measurements(tmp_path):
    calls = []

    def train():
        calls.append(1)
        return FakePolicy(), 12.5, 0.25

    first = L.trained_weights(tmp_path, key("demos200"), train)
    again = L.trained_weights(tmp_path, key("demos200-action4"), train)
    assert first == again and first[1:] == (12.5, 0.25) and len(calls) == 1
    assert (first[0] / "model.pt").read_bytes() == b"w"
    L.trained_weights(tmp_path, key("base"), train)
    assert len(calls) == 2


def test_merged_overrides_nested_keys_only():
    assert L.merged({"a": {"b": 1, "c": 2}, "d": 3}, {"a": {"b": 5}}) == {"a": {"b": 5, "c": 2}, "d": 3}
