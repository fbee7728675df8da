"""The layout keeps its promises: every subpackage says what it owns, the code that consumes
scores dispatches on a method's declared attributes (never on its name), and the registry
finds exactly the method files under pipeline/scores/."""

import ast
import re

import pytest

from pipeline.report.ranking import FAMILIES
from pipeline.scores import METHOD_NAMES, get_method
from tests.conftest import ROOT

PKG = ROOT / "pipeline"
# code that must not know any method by name: it reads `uses`, `threshold`, `streams`, ...
CONSUMERS = sorted(
    [p for d in ("evaluation", "detector", "report", "calibration") for p in (PKG / d).rglob("*.py")]
    + [
        PKG / "stages" / f
        for f in ("evaluate.py", "evaluate_fusion.py", "report.py", "score.py", "split.py", "across_seeds.py")
    ]
)


def test_every_subpackage_has_a_docstring():
    for init in sorted(PKG.rglob("__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc and len(doc.split()) >= 5, f"{init.relative_to(ROOT)} says nothing of what it owns"


def _names_in_code(path) -> set[str]:
    """String constants (docstrings left out) and identifiers of a module."""
    tree = ast.parse(path.read_text())
    docstrings = {
        id(n.body[0].value)
        for n in ast.walk(tree)
        if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
        and n.body
        and isinstance(n.body[0], ast.Expr)
        and isinstance(n.body[0].value, ast.Constant)
    }
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docstrings:
            out |= {n.value} | set(n.value.replace("_", " ").split()) | set(n.value.split())
        elif isinstance(n, ast.Name):
            out.add(n.id)
        elif isinstance(n, ast.Attribute):
            out.add(n.attr)
    return out


@pytest.mark.parametrize("path", CONSUMERS, ids=lambda p: str(p.relative_to(PKG)))
def test_no_method_is_named_outside_its_own_file(path):
    named = sorted(set(METHOD_NAMES) & _names_in_code(path))
    assert not named, f"{path.relative_to(ROOT)} names {named}: dispatch on the method's attributes instead"


def test_the_check_catches_a_name(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text('"""Docstrings may mention STAC."""\nX = "logpZO" if True else None\n')
    assert "logpZO" in _names_in_code(bad) and "STAC" not in _names_in_code(bad)


def test_the_registry_finds_every_method_file_and_only_those():
    files = {p.stem for p in (PKG / "scores").glob("*.py") if not p.stem.startswith("_")}
    helpers = files - set(METHOD_NAMES)
    assert helpers == {"base", "flows", "unets"}, helpers
    for name in METHOD_NAMES:
        cls = get_method(name)
        assert cls.name == name and cls.family in FAMILIES, (name, cls.family)
    assert sum(get_method(m).headline for m in METHOD_NAMES) == 1
    assert sum(get_method(m).control for m in METHOD_NAMES) == 1  # one reference control


def test_a_new_file_is_a_new_method(tmp_path, monkeypatch):
    """Discovery needs no edit of the package: a file with a class naming itself is found."""
    import pipeline.scores as scores

    (tmp_path / "Toy.py").write_text('class Toy:\n    name = "Toy"\n')
    (tmp_path / "helper.py").write_text('class Helper:\n    name = "something_else"\n')
    monkeypatch.setattr(scores, "_HERE", tmp_path)
    scores.registry.cache_clear()
    try:
        assert scores.registry() == {"Toy": "Toy"}
    finally:
        scores.registry.cache_clear()


def _allowed(init) -> set[str] | None:
    """The packages a subpackage's docstring says it may import (None: no rule stated)."""
    doc = ast.get_docstring(ast.parse(init.read_text())) or ""
    if "May import:" not in doc:
        return None
    rule = doc.split("May import:", 1)[1]
    if "every package" in rule:
        return {"*"}
    return {m.split(".")[1] for m in re.findall(r"`(pipeline\.\w+)", rule)}


def _imported_packages(folder) -> dict[str, set[str]]:
    """Top-level project packages each module of `folder` imports (function-level included)."""
    out = {}
    for f in sorted(folder.rglob("*.py")):
        used = set()
        for node in ast.walk(ast.parse(f.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            used |= {n.split(".")[1] for n in names if n.startswith("pipeline.")}
        out[str(f.relative_to(folder.parent))] = used - {folder.name}
    return out


SUBPACKAGES = sorted(p.parent for p in PKG.glob("*/__init__.py"))


@pytest.mark.parametrize("folder", SUBPACKAGES, ids=lambda p: p.name)
def test_each_subpackage_imports_only_what_its_docstring_allows(folder):
    allowed = _allowed(folder / "__init__.py")
    assert allowed is not None, f"{folder.name}/__init__.py states no 'May import:' rule"
    if "*" in allowed:
        bad = {f: used & {"stages"} for f, used in _imported_packages(folder).items() if used & {"stages"}}
    else:
        bad = {f: used - allowed for f, used in _imported_packages(folder).items() if used - allowed}
    assert not bad, f"imports its docstring does not allow: {bad}"


def test_the_import_rule_sees_function_level_imports(tmp_path):
    pkg = tmp_path / "calibration"
    pkg.mkdir()
    (pkg / "x.py").write_text("def f():\n    from pipeline.stages import score\n    import pipeline.calibration.y\n")
    assert _imported_packages(pkg) == {"calibration/x.py": {"stages"}}


def test_functions_fit_on_a_screen():
    """No function in pipeline/ is over 60 lines: a longer one is split into named steps."""
    long = [
        f"{f.relative_to(ROOT)}:{n.lineno} {n.name} ({n.end_lineno - n.lineno + 1} lines)"
        for f in sorted(PKG.rglob("*.py"))
        for n in ast.walk(ast.parse(f.read_text()))
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > 60
    ]
    assert not long, long
