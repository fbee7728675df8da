"""Params loading that only hands a stage the keys it declares.

DESIGN.md: a stage declares, at key level, exactly the params it reads. Every stage module
lists its keys (dotted, with `{task}`-style placeholders) and dvc.yaml declares the same
list (tests/test_dvc_yaml.py checks that). `load_params` returns a dict holding *only* those
keys, so a stage cannot silently depend on a param DVC does not track.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from pipeline.errors import PipelineError

M = TypeVar("M", bound=BaseModel)


def read_yaml(path: Path | str) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise PipelineError(f"params file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise PipelineError(f"{path} is not valid YAML: {first}") from None
    if not isinstance(data, dict):
        raise PipelineError(f"{path} must hold a mapping of params at the top level")
    return data


def _get(data: dict, dotted: str, path: Path) -> Any:
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise PipelineError(f"{path}: missing param {dotted!r}")
        node = node[part]
    return node


def _put(out: dict, dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    node = out
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value


def load_params(path: Path | str, keys: list[str]) -> dict[str, Any]:
    """The subset of the params file named by `keys` (dotted paths), nested as in the file."""
    path = Path(path)
    data = read_yaml(path)
    out: dict[str, Any] = {}
    for key in keys:
        _put(out, key, _get(data, key, path))
    return out


def validate(model: type[M], data: Any, where: str) -> M:
    """Build a pydantic config, turning validation errors into one actionable line."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(x) for x in (where, *err["loc"]))
        raise PipelineError(f"params {loc}: {err['msg']} (got {err.get('input')!r})") from None


def check_choice(kind: str, value: str, allowed: list[str] | tuple[str, ...]) -> str:
    if value not in allowed:
        raise PipelineError(f"unknown {kind} {value!r}; choose one of {', '.join(allowed) or '(none)'}")
    return value
