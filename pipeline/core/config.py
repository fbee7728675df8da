"""Pydantic models of the params sections that know nothing of the tasks, validated at the
stage boundary (the sections that do, sim, demos, policy and rollouts, are in
pipeline/core/task_config.py, so that an edit of the task table re-runs only the stages that
read it).

No field that a profile sets has a default here: params.yaml (or the profile in use) is the
one place a value comes from, and a missing key is an error that names it. Unknown keys are
errors too (`extra="forbid"`). The score methods' own sections are validated by each
method's `Config` (pipeline/scores)."""

from __future__ import annotations

from typing import Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PositiveInt,
    field_validator,
    model_validator,
)


def known_keys(kind: str, value: dict, allowed) -> dict:
    bad = [k for k in value if k not in allowed]
    if bad:
        raise ValueError(f"unknown {kind} {bad[0]!r} (allowed: {', '.join(allowed)})")
    return value


def distinct(name: str, value: list) -> list:
    if len(set(value)) != len(value):
        raise ValueError(f"{name} must be distinct, got {value}")
    return value


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ComputeConfig(Strict):
    threads: int = Field(
        ge=1,
        le=256,
        description="torch intra-op threads of a stage's main process " "(rollout and demo workers use one each)",
    )
    device: Literal["auto", "cpu", "cuda"] = Field(
        description="where torch runs: policy training and sampling, embed-demos, train-score, score "
        "(auto: cuda when torch sees a GPU)"
    )

    def apply(self):
        """Set this process's torch threads and return the resolved torch.device."""
        import torch

        from pipeline.core.device import resolve

        torch.set_num_threads(self.threads)
        return resolve(self.device)


class RayConfig(Strict):
    address: str = Field(
        description='"" starts a private local Ray instance; "auto" or "ray://head:10001" ' "joins an existing cluster"
    )
    num_gpus_per_worker: float = Field(
        ge=0,
        le=8,
        description="GPUs each rollout worker holds (0.125: 8 " "workers share a GPU); > 0 needs compute.device cuda",
    )


class CalibrationConfig(Strict):
    split_seeds: list[int] = Field(min_length=1)
    n_pool: int = Field(ge=2, description="ID rollouts per calibration pool")
    mean_fraction: float = Field(gt=0, lt=1)
    ood_pool_fraction: float = Field(
        gt=0, lt=1, description="share of shifted rollouts used to calibrate setting-dependent bands"
    )
    pool_failures: Literal["test", "unused"] = Field(
        description="a calibration pool's failures: test rollouts, or unused"
    )
    small_width_set: Literal["error", "undefined"] = Field(
        description="an ID width set too small for a finite band at conformal.alpha: stop the split stage "
        "(error), or go on with that split seed's decision metrics undefined (undefined)"
    )

    @field_validator("split_seeds")
    @classmethod
    def _seeds(cls, v: list[int]) -> list[int]:
        return distinct("split_seeds", v)


class ConformalConfig(Strict):
    alpha: float = Field(gt=0, lt=1)
    alphas: list[float] = Field(min_length=1)
    modulations: list[str] = Field(min_length=1)
    min_active: int = Field(ge=1)
    quantile: str = Field(pattern="^(rank|linear)$")
    legacy_sign: bool
    transform: Literal["none", "symlog"] = Field(description="map applied to score curves before a band")
    smooth: int = Field(ge=1, description="running mean over this many calls before a band (1: none)")
    robust_quantile: float = Field(gt=0, le=1, description="the `robust` modulation's quantile of |D - mu|")

    @field_validator("alphas")
    @classmethod
    def _alphas(cls, v: list[float]) -> list[float]:
        for a in v:
            if not 0 < a < 1:
                raise ValueError(f"alpha must be in (0, 1), got {a}")
        return v

    @field_validator("modulations")
    @classmethod
    def _mods(cls, v: list[str]) -> list[str]:
        for m in v:
            if m not in ("tfunc", "const", "robust"):
                raise ValueError(f"modulation must be 'tfunc', 'const' or 'robust', got {m!r}")
        return distinct("modulations", v)

    def all_alphas(self) -> list[float]:
        return sorted(set(self.alphas) | {self.alpha})


class FusionConfig(Strict):
    """One entry of `fusions`: calibrated score methods combined into one detector
    (pipeline/calibration/fusion.py, pipeline/calibration/combination.py), evaluated, exported
    and reported like a method."""

    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", description="the fusion's name in tables, files and figures")
    of: list[str] | None = Field(
        default=None,
        min_length=2,
        description="the score methods it combines (omitted: every method of `methods` that is not a control)",
    )
    rule: Literal["and", "or", "max", "mean"] = Field(
        description="fiper, flags: and (all fire) or or (any fires, each at alpha / M: Bonferroni's min-p); "
        "combined: the max or the mean of the standardized scores"
    )
    window: int = Field(
        ge=1, description="calls k-window+1..k: summed (fiper) or searched for a band exceedance (flags); combined: 1"
    )
    style: Literal["fiper", "flags", "combined"] = Field(
        description="fiper: each score summed over the window, thresholded, divided by its threshold, then min (and) "
        "or max (or), an alarm above 1 (FIPER's code); flags: each method's own band, fired within the window; "
        "combined: one statistic of the mean-set-standardized scores, calibrated as one score by the band"
    )
    threshold: Literal["peak", "step", "functional"] | None = Field(
        default=None,
        description="style fiper: a constant threshold on the calibration successes' peak windowed scores (peak), "
        "their conformal quantile at each call (step), or FAIL-Detect's band over the windowed curves (functional)",
    )
    standardize: Literal["tfunc", "robust"] | None = Field(
        default=None,
        description="style combined: each component's (D - mu) / s with s the mean set's tfunc modulation at "
        "conformal.alpha, or its robust one (conformal.robust_quantile of |D - mu|)",
    )

    @field_validator("of")
    @classmethod
    def _of(cls, v: list[str] | None) -> list[str] | None:
        return None if v is None else distinct("of", v)

    @model_validator(mode="after")
    def _style(self) -> FusionConfig:
        if self.style == "fiper" and self.threshold is None:
            raise ValueError("style fiper needs threshold: peak, step or functional")
        if self.style != "fiper" and self.threshold is not None:
            raise ValueError(f"style {self.style} has no threshold of its own: leave threshold out")
        if self.style == "fiper" and (self.of is None or len(self.of) != 2):
            raise ValueError("style fiper combines exactly two methods: name them in of")
        if (self.style == "combined") != (self.rule in ("max", "mean")):
            raise ValueError(
                f"rule {self.rule} does not go with style {self.style}: "
                "fiper and flags take and/or, combined takes max/mean"
            )
        if (self.style == "combined") != (self.standardize is not None):
            raise ValueError("style combined needs standardize: tfunc or robust (and no other style takes it)")
        if self.style == "combined" and self.window != 1:
            raise ValueError(f"style combined calibrates every call as it is: window must be 1, got {self.window}")
        return self


class ReportConfig(Strict):
    main_modulation: str = Field(pattern="^(tfunc|const|robust)$")
    physical_examples: int = Field(ge=0)
    bar_metrics: list[str]
    calibration_sizes: list[PositiveInt | Literal["all"]] = Field(
        min_length=1, description="numbers of calibration successes the calibration-size sweep tries (all: every one)"
    )
    calibration_draws: int = Field(
        ge=1, description="random draws of the calibration successes per size and split seed"
    )
    recalibration_max_width: PositiveInt | None = Field(
        description="online recalibration replay: keep the most recent this many width-set scores (null: all)"
    )
    recalibration_bin: PositiveInt = Field(
        description="online recalibration replay: bin width of the added-successes axis"
    )

    @field_validator("calibration_sizes")
    @classmethod
    def _sizes(cls, v: list) -> list:
        return distinct("calibration_sizes", v)

    def sweep_sizes(self) -> list[int]:
        """The sizes, "all" as 0 (pipeline/evaluation/calibration_size.py's ALL)."""
        return [0 if x == "all" else int(x) for x in self.calibration_sizes]


class ClaimsConfig(Strict):
    """How the across-seeds stage decides the claims: fixed before a study, never after seeing it."""

    fpr_margin: float = Field(
        gt=0,
        lt=1,
        description="non-inferiority margin of 'FPR <= alpha': supported when every detector's one-sided "
        "95 % upper bound of E[FPR] is at most alpha + fpr_margin",
    )
    difference: float = Field(gt=0, le=1, description="the balanced-accuracy difference the power statement plans for")
    max_seeds: int = Field(ge=2, le=1000, description="the power statement's limit: more seeds count as not resolvable")
