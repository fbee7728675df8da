"""Policy training: AdamW, warm-up + cosine LR, EMA of weights, seeded everything."""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass

import numpy as np
import torch

from pipeline.core.errors import PipelineError
from pipeline.core.progress import progress
from pipeline.core.task_config import PolicyConfig
from pipeline.policy.dataset import DemoWindows
from pipeline.policy.model import Policy
from pipeline.policy.normalizer import MinMaxNormalizer
from pipeline.stores.episodes import EpisodeStore


@dataclass
class TrainResult:
    policy: Policy  # the EMA weights, in eval mode
    curve: list[dict]
    seconds: float


def lr_lambda(warmup: int, total: int, floor: float = 0.0):
    """Linear warm-up, then a cosine from 1 down to `floor` (a fraction of the lr; the stages
    train with 0, and floor + (1 - floor) * c is then c exactly, so the schedule's bytes hold)."""
    if not 0.0 <= floor < 1.0:
        raise ValueError(f"the lr floor must be in [0, 1), got {floor}")

    def f(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress_ = (step - warmup) / max(1, total - warmup)
        return floor + (1 - floor) * (0.5 * (1 + math.cos(math.pi * min(progress_, 1.0))))

    return f


def _cameras(store: EpisodeStore, cfg: PolicyConfig) -> list[str]:
    try:
        task = store.attrs.get("task")
        return cfg.cameras_for(task) if task or isinstance(cfg.cameras, dict) else list(cfg.cameras)
    except ValueError as exc:
        raise PipelineError(str(exc)) from None


def _new_policy(kind: str, cfg: PolicyConfig, cameras: list[str], data: DemoWindows, paths: dict, device) -> tuple:
    """The untrained policy (its normalizers fitted on the demos, `paths` the demo windows' path
    ranges), its EMA copy and the normalized demo actions, on `device`."""
    action_norm = MinMaxNormalizer.fit(data.actions)
    proprio_norm = MinMaxNormalizer.fit(data.proprio.numpy())
    actions_norm = torch.from_numpy(action_norm.normalize(data.actions)).to(device)
    dims = (data.proprio.shape[1], data.actions.shape[1])
    policy = Policy(kind, cfg, cameras, *dims, action_norm, proprio_norm, paths)
    policy.to(device)
    data.to(device)
    ema = copy.deepcopy(policy).eval()
    for p in ema.parameters():
        p.requires_grad_(False)
    return policy, ema, actions_norm


def _ema_update(ema: Policy, policy: Policy, decay: float, step: int) -> None:
    """Warm EMA: early on follow the weights closely (diffusion_policy's power schedule). One
    multi-tensor kernel per operation instead of two per parameter; the same numbers."""
    with torch.no_grad():
        d = min(decay, (1 + step) / (10 + step))
        averaged = list(ema.parameters())
        torch._foreach_mul_(averaged, d)
        torch._foreach_add_(averaged, [p.detach() for p in policy.parameters()], alpha=1 - d)


def _check_finite(loss: float, step: int, epoch: int, lr: float) -> None:
    if not math.isfinite(loss):
        raise PipelineError(
            f"policy training diverged: the loss is {loss} at step {step + 1} (epoch {epoch + 1}, lr {lr}); "
            "lower policy.train.lr"
        )


def train_policy(
    store: EpisodeStore,
    kind: str,
    cfg: PolicyConfig,
    seed: int,
    threads: int,
    label: str = "",
    device: torch.device | str = "cpu",
    cameras: list[str] | None = None,
    *,
    action_paths: dict,
    lr_floor: float = 0.0,
) -> TrainResult:
    """Train on `device`. The demo windows move there once (`DemoWindows.to`), so a GPU gathers
    its batches in its own memory; the random draws stay on a CPU generator (pipeline/core/device.py).
    `cameras`: the cameras the policy observes, as the stage resolved them (default: policy.cameras
    for the store's task). `lr_floor`: where the cosine schedule ends, as a fraction of the lr (0 in
    the stages; benchmarks/policy_levers.py measures a floor before it becomes a policy param)."""
    tc = cfg.train_for(kind)
    device = torch.device(device)
    torch.manual_seed(seed)  # the policy's initial weights
    torch.set_num_threads(threads)
    gen = torch.Generator().manual_seed(seed)  # batches and the head's noise
    cameras = list(cameras) if cameras is not None else _cameras(store, cfg)
    data = DemoWindows(store, cameras, cfg.obs_horizon, cfg.pred_horizon)
    policy, ema, actions_norm = _new_policy(kind, cfg, cameras, data, action_paths, device)
    # foreach: the multi-tensor kernels (torch's default on GPUs only); the same numbers on the CPU
    opt = torch.optim.AdamW(policy.parameters(), lr=tc.lr, weight_decay=tc.weight_decay, foreach=True)
    steps_per_epoch = max(1, len(data) // tc.batch_size)
    total = min(tc.epochs * steps_per_epoch, tc.max_steps) if tc.max_steps else tc.epochs * steps_per_epoch
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_lambda(min(tc.warmup_steps, total // 2), total, lr_floor))
    curve: list[dict] = []
    t0 = time.perf_counter()
    step = 0
    with progress() as bar:
        job = bar.add_task(f"train {label or kind}", total=total, info="")
        for epoch in range(tc.epochs):
            perm = torch.randperm(len(data), generator=gen)
            losses = []
            for b in range(min(steps_per_epoch, total - step)):
                policy.train()
                loss = policy.loss(
                    *data.batch(perm[b * tc.batch_size : (b + 1) * tc.batch_size], actions_norm), generator=gen
                )
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0, foreach=True)
                opt.step()
                sched.step()
                _ema_update(ema, policy, tc.ema_decay, step)
                losses.append(loss.item())
                _check_finite(losses[-1], step, epoch, tc.lr)
                step += 1
                bar.update(job, advance=1, info=f"epoch {epoch + 1} loss {np.mean(losses[-20:]):.4f}")
            if losses:
                lr = float(sched.get_last_lr()[0])
                curve.append({"epoch": epoch + 1, "step": step, "loss": float(np.mean(losses)), "lr": lr})
            if step >= total:
                break
    return TrainResult(ema, curve, time.perf_counter() - t0)
