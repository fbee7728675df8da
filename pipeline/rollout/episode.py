"""Closed-loop rollouts of a trained policy, recording what every detector needs.

Per policy call k (env step t = k * H'): O_t (the encoder output `Policy.encode` gives),
the executed normalized chunk A_t [H, Da] (the first of the B sampled chunks), STAC's
divergence against the previous call's batch, the B chunks' entropy (ACE), and t. Frames are rendered only at the T_O
steps each call observes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import torch

from pipeline.chunks.entropy import chunk_entropy
from pipeline.chunks.mmd import stac_divergence
from pipeline.parallel.workers import PROCESSES, Backend, ordered_map
from pipeline.sim.env import EnvConfig, TaskEnv, open_env
from pipeline.sim.perturbations import make_perturbation


@dataclass
class RolloutSpec:
    task: str
    policy_dir: str
    env: EnvConfig
    stop_on_success: bool
    stac_samples: int
    stac_units: str  # scores.STAC.units: "env" or "normalized" (pipeline/chunks/mmd.py)
    perturbation: dict | None  # {"name": ..., **options} or None for in-distribution
    monitor_dir: str | None = None  # an exported detector run inside the loop (pipeline/rollout/monitor.py)
    stop_on_detection: bool = False  # end the episode at the monitor's first flag
    device: str = "cpu"  # where the policy samples (compute.device, resolved)
    recalibrate: bool = False  # the monitor: each success joins its detector's width set (FailureDetector.add_success)
    ace_bandwidth: float = 0.1  # scores.ACE.bandwidth: the kernel ACE is recorded with (pipeline/chunks/entropy.py)


def run_episode(env: TaskEnv, policy, spec: RolloutSpec, seed: int, keep_frames: bool, detector=None) -> dict:
    cfg = policy.cfg
    t_o, h_exec = cfg.obs_horizon, cfg.action_horizon
    gen = torch.Generator().manual_seed(seed)
    env.reset(seed)
    pert = None
    if spec.perturbation:
        opts = {k: v for k, v in spec.perturbation.items() if k != "name"}
        pert = make_perturbation(spec.perturbation["name"], spec.task, **opts)
    history: dict[int, tuple[dict, np.ndarray]] = {}

    def observe() -> None:
        history[env.t] = (env.render(), env.proprio())

    rec = {
        "obs": [],
        "action": [],
        "stac": [],
        "ace": [],
        "t_env": [],
        "frame": [],
        "det_score": [],
        "det_threshold": [],
        "det_flag": [],
    }
    detected_call = detected_step = -1
    if detector is not None:
        detector.reset()
    prev_batch = None
    success_step = -1
    bump_step = -1
    success = False
    while env.t < spec.env.max_steps:
        t = env.t
        if pert is not None and bump_step < 0 and t >= pert.trigger_step:
            env.add_perturbation(pert)
            bump_step = t
            history.pop(t, None)
        if t not in history:
            observe()
        steps = [max(t - i, min(history)) for i in range(t_o - 1, -1, -1)]
        steps = [s if s in history else t for s in steps]
        obs = {c: np.stack([history[s][0][c] for s in steps]) for c in policy.cameras}
        obs["proprio"] = np.stack([history[s][1] for s in steps])
        feats, batch = policy.sample(obs, spec.stac_samples, generator=gen)
        batch = batch.numpy()
        env_batch = policy.action_norm.unnormalize(batch)  # [B, H, Da] in env units
        compared = env_batch if spec.stac_units == "env" else batch
        rec["obs"].append(feats.numpy().astype(np.float32))
        rec["action"].append(batch[0].astype(np.float32))
        rec["stac"].append(np.float32(stac_divergence(prev_batch, compared, h_exec)))
        # from the env-unit chunks, as the online detector is given them (scores/ACE.py)
        rec["ace"].append(np.float32(chunk_entropy(policy.action_norm.normalize(env_batch), spec.ace_bandwidth)))
        rec["t_env"].append(t)
        if keep_frames:
            rec["frame"].append(history[t][0][spec.env.cameras[0]])  # the figure camera (make_spec puts it first)
        prev_batch = compared
        if detector is not None:
            d = detector.step(rec["obs"][-1], rec["action"][-1], samples=env_batch)
            rec["det_score"].append(d.score)
            rec["det_threshold"].append(d.threshold)
            rec["det_flag"].append(d.flagged)
            if d.flagged and detected_call < 0:
                detected_call, detected_step = d.call_index, t
                if spec.stop_on_detection:
                    break  # a deployment stops here: the flagged chunk is not executed
        for s in list(history):
            if s < t:
                del history[s]
        actions = env_batch[0, :h_exec]
        for a in actions:
            env.step(a)
            if success_step < 0 and env.success():
                success, success_step = True, env.t
                if spec.stop_on_success:
                    break
            if env.t >= spec.env.max_steps:
                break
            # render only the frames the next call will observe
            if (env.t % h_exec) == 0 or (h_exec - (env.t % h_exec)) < t_o:
                observe()
        if success and spec.stop_on_success:
            break
    arrays = {
        "obs": np.stack(rec["obs"]),
        "action": np.stack(rec["action"]),
        "stac": np.asarray(rec["stac"], dtype=np.float32),
        "ace": np.asarray(rec["ace"], dtype=np.float32),
        "t_env": np.asarray(rec["t_env"], dtype=np.int64),
    }
    if detector is not None:
        arrays["det_score"] = np.asarray(rec["det_score"], dtype=np.float64)
        arrays["det_threshold"] = np.asarray(rec["det_threshold"], dtype=np.float64)
        arrays["det_flag"] = np.asarray(rec["det_flag"], dtype=bool)
    return {
        "seed": seed,
        "arrays": arrays,
        "frames": np.stack(rec["frame"]) if keep_frames else None,
        "length": env.t,
        "success": success,
        "success_step": success_step,
        "bump_step": bump_step,
        "detected_call": detected_call,
        "detected_step": detected_step,
    }


def trace_for_inference(policy) -> None:
    """Swap the policy's UNet for a TorchScript trace of itself: the sampler calls it once per
    integration step, and at rollout batch sizes its cost is mostly per-op Python overhead
    (13.3 -> 9.6 ms per forward at B = 8). The trace gives bit-identical outputs, which is
    checked here on a probe batch; on any mismatch the eager module stays. torch.jit.trace is
    deprecated in torch 2.x (torch.compile needs a C++ toolchain and minutes on 2 cores), so a
    torch without it also keeps the eager module."""
    import warnings

    head = policy.head
    net = head.net
    if isinstance(net, torch.jit.ScriptModule):
        return
    h, da = policy.chunk_shape
    g, d = torch.Generator().manual_seed(0), policy.device
    x, t = torch.randn(3, h, da, generator=g).to(d), torch.tensor([0.0, 500.0, 1000.0], device=d)
    c = torch.randn(3, policy.obs_dim, generator=g).to(d)
    with torch.inference_mode(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            traced = torch.jit.trace(net, (x, t, c), check_trace=False)
        except (AttributeError, RuntimeError):
            return
        x2, c2 = torch.randn(5, h, da, generator=g).to(d), torch.randn(5, policy.obs_dim, generator=g).to(d)
        t2 = torch.full((5,), 250.0, device=d)
        if torch.equal(traced(x2, t2, c2), net(x2, t2, c2)):
            head.net = traced


_STATE: dict = {}


def init_worker(spec: RolloutSpec) -> None:
    """A worker's env and policy (one of each per process, one torch thread)."""
    from pipeline.core.device import resolve
    from pipeline.policy.model import Policy

    torch.set_num_threads(1)
    resolve(spec.device)  # in this worker process too: CUDA's determinism switches
    _STATE["env"] = open_env(spec.env)
    _STATE["policy"] = Policy.load(spec.policy_dir, spec.device)
    trace_for_inference(_STATE["policy"])
    _STATE["spec"] = spec
    _STATE["detector"] = None


def worker_policy():
    return _STATE["policy"]


def attach_detector(detector) -> None:
    """Run `detector` inside this worker's loop (the monitor's initializer calls this)."""
    _STATE["detector"] = detector


def _work(job: tuple[int, bool]) -> dict:
    seed, keep = job
    spec, detector = _STATE["spec"], _STATE["detector"]
    ep = run_episode(_STATE["env"], _STATE["policy"], spec, seed, keep, detector)
    if spec.recalibrate and detector is not None and ep["success"]:
        detector.add_success()  # the episode it just stepped through; the next episode sees the new band
    return ep


def run_rollouts(
    spec: RolloutSpec,
    jobs: list[tuple[int, bool]],
    workers: int,
    initializer: Callable[[RolloutSpec], None] = init_worker,
    backend: Backend = PROCESSES,
) -> Iterator[dict]:
    """Yield finished episodes in job order; each episode depends only on its seed.
    `initializer(spec)` sets up each worker (a module-level function: workers are spawned)."""
    yield from ordered_map(_work, jobs, workers, initializer, (spec,), backend)


__all__ = [
    "RolloutSpec",
    "attach_detector",
    "init_worker",
    "run_episode",
    "run_rollouts",
    "trace_for_inference",
    "worker_policy",
]
