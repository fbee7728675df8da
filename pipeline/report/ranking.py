"""Top-k marking and ordering of methods, as in the paper's bar plots (top 1/2/3
red/cyan/green), from each method's declared `family` and `control` attributes: no method is
named here. A name outside the registry (a fusion) has no family and comes last."""

from __future__ import annotations

import math

from pipeline.scores import REGISTRY, get_method

TOP_COLORS = ("red", "cyan", "green")
CONTROL_COLOR = "dimgrey"
FAMILIES = ("post-hoc", "density", "second-order", "one-class", "control")  # the paper's group order


def family(method: str) -> str | None:
    """A registered method's family; None for a fusion."""
    return get_method(method).family if method in REGISTRY else None


def is_control(method: str) -> bool:
    return method in REGISTRY and get_method(method).control


def control_of(methods: list[str]) -> str | None:
    """The reference control among `methods` (the one every method is read against), if any."""
    return next((m for m in methods if is_control(m)), None)


def headline(methods: list[str]) -> str | None:
    """The method the report's single-method figures show: the one that declares itself the
    headline (the paper's recommended score), else the first method given."""
    marked = [m for m in methods if m in REGISTRY and get_method(m).headline]
    return marked[0] if marked else (methods[0] if methods else None)


def claimed(methods: list[str], claim: str) -> list[str]:
    """The methods of which the paper makes `claim` (their `paper_claim` attribute)."""
    return [m for m in methods if m in REGISTRY and get_method(m).paper_claim == claim]


def rank_methods(values: dict[str, float], higher_is_better: bool = True) -> dict[str, int]:
    """Dense rank (1 = best) of the methods with a finite value; ties share a rank."""
    finite = {m: v for m, v in values.items() if v is not None and math.isfinite(v)}
    distinct = sorted(set(finite.values()), reverse=higher_is_better)
    return {m: distinct.index(v) + 1 for m, v in finite.items()}


def top_colors(values: dict[str, float], higher_is_better: bool = True) -> dict[str, str]:
    """Method -> bar colour: top 1/2/3 red/cyan/green, others light grey; the length-only control
    is dark grey and takes no rank."""
    ranks = rank_methods({m: v for m, v in values.items() if not is_control(m)}, higher_is_better)
    return {
        m: CONTROL_COLOR if is_control(m) else (TOP_COLORS[ranks[m] - 1] if ranks.get(m, 99) <= 3 else "lightgrey")
        for m in values
    }


def _key(method: str) -> tuple[int, str]:
    fam = family(method)
    return (FAMILIES.index(fam) if fam in FAMILIES else len(FAMILIES), method)


def ordered_methods(methods: list[str]) -> list[str]:
    """Methods by family in the paper's group order, by name within a family; other names
    (fusions) last, by name, so the order never depends on the order they were given in."""
    return sorted(methods, key=_key)


def family_sizes(methods: list[str]) -> list[int]:
    """How many of `methods` fall in each family, in FAMILIES order (for group separators)."""
    return [sum(family(m) == f for m in methods) for f in FAMILIES]
