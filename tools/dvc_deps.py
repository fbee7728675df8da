"""dvc.yaml's code deps, computed from the imports: `python -m tools.dvc_deps` rewrites them,
`--check` exits 1 when they are stale.

A stage's code deps are the project files its process imports (function-level imports
included), starting at its stage module and at `pipeline/__main__.py` (every stage runs
through it, and it pins the CPU level; its CLI import is not followed), plus the score
method's own module for a stage that fans out over methods (the registry imports it by
name) or every method's module for a stage without that axis that reaches the registry. A
subpackage whose files are all needed is named as one folder, so dvc.yaml stays short and a
new file there is tracked without an edit."""

from __future__ import annotations

import argparse
import ast
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
METHOD_DEP = "pipeline/scores/${item.method}.py"


def module_file(name: str) -> Path | None:
    """A dotted module name -> its file, a module or a package's __init__ (None outside the package)."""
    parts = name.split(".")
    if parts[0] != "pipeline":
        return None
    base = ROOT.joinpath(*parts)
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def imports_of(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}  # `from pkg import submodule`
    return out


ENTRY = "pipeline.__main__"


def closure(start: list[str]) -> set[str]:
    """Project-relative files reached from the modules `start`, packages' __init__ included."""
    seen: set[Path] = set()
    todo = list(start)
    while todo:
        parts = todo.pop().split(".")
        for i in range(1, len(parts) + 1):  # importing a.b.c runs a/__init__ and a/b/__init__
            f = module_file(".".join(parts[:i]))
            if f is not None and f not in seen:
                seen.add(f)
                todo += sorted(
                    m for m in imports_of(f) if not (f.name == "__main__.py" and m.startswith("pipeline.cli"))
                )
    return {f.relative_to(ROOT).as_posix() for f in seen}


def method_names() -> list[str]:
    sys.path.insert(0, str(ROOT))
    from pipeline.scores import METHOD_NAMES

    return list(METHOD_NAMES)


def needed(module: str, fans_over_methods: bool) -> dict[str | None, set[str]]:
    """The import closure per method (key None for a stage without the method axis)."""
    # every stage runs through `python -m pipeline`, whose __main__ pins the CPU level and the
    # hash seed (pipeline/core/portable.py): both decide bytes. (The CLI's parsing does not.)
    start = [f"pipeline.stages.{module}", ENTRY]
    if fans_over_methods:
        return {m: closure(start + [f"pipeline.scores.{m}"]) for m in method_names()}
    need = closure(start)
    if "pipeline/scores/__init__.py" in need:  # the registry may import any method
        need |= closure([f"pipeline.scores.{m}" for m in method_names()])
    return {None: need}


def _py_files(folder: Path) -> set[str]:
    return {p.relative_to(ROOT).as_posix() for p in folder.rglob("*.py") if "__pycache__" not in p.parts}


def collapse(files: set[str]) -> list[str]:
    """Files grouped into the largest folders under pipeline/ whose every file is needed."""
    out: set[str] = set(files)
    folders = sorted({Path(f).parent for f in files if Path(f).parent != Path("pipeline")}, key=lambda p: len(p.parts))
    for folder in folders:
        if any(str(folder).startswith(o + "/") or str(folder) == o for o in out if not o.endswith(".py")):
            continue
        inside = _py_files(ROOT / folder)
        if inside and inside <= files:
            out = {f for f in out if not f.startswith(f"{folder.as_posix()}/")} | {folder.as_posix()}
    return sorted(out)


def code_deps(module: str, fans_over_methods: bool) -> list[str]:
    per_method = needed(module, fans_over_methods)
    if not fans_over_methods:
        return collapse(per_method[None])
    union: set[str] = set()
    for m, files in per_method.items():
        union |= files - {f"pipeline/scores/{m}.py"}
    deps = collapse(union)
    return deps if any(d == "pipeline/scores" for d in deps) else sorted(deps + [METHOD_DEP])


_STAGE = re.compile(r"^  ([a-z][a-z-]*):\s*$")
_DEPS = re.compile(r"^(\s+)deps:\s*$")


def rewrite(text: str, deps_for: dict[str, list[str]]) -> str:
    """dvc.yaml with each stage's `pipeline/...` deps replaced (data deps kept first, in order)."""
    lines, out, stage, i = text.splitlines(), [], None, 0
    while i < len(lines):
        line = lines[i]
        if m := _STAGE.match(line):
            stage = m.group(1)
        out.append(line)
        i += 1
        if (m := _DEPS.match(line)) and stage in deps_for:
            indent = m.group(1) + "  "
            items = []
            while i < len(lines) and lines[i].startswith(indent + "- "):
                items.append(lines[i][len(indent) + 2 :])
                i += 1
            data = [x for x in items if not x.startswith("pipeline")]
            out += [f"{indent}- {x}" for x in data + deps_for[stage]]
    return "\n".join(out) + "\n"


def computed() -> dict[str, list[str]]:
    sys.path.insert(0, str(ROOT))
    from pipeline import dag

    return {s.name: code_deps(s.module, "method" in s.axes) for s in dag.STAGES if s.dvc}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if dvc.yaml's code deps are not the computed ones")
    args = ap.parse_args()
    path = ROOT / "dvc.yaml"
    text = path.read_text()
    new = rewrite(text, computed())
    if args.check:
        if new != text:
            print("dvc.yaml's code deps are stale: run `python -m tools.dvc_deps`", file=sys.stderr)
            return 1
        return 0
    path.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
