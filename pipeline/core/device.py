"""Where torch runs: `compute.device` (auto | cpu | cuda) resolved once per stage.

Every random draw in the pipeline uses a seeded CPU `torch.Generator` and moves the result to
the compute device (`randn`/`rand`/`randint` below). On the CPU that move is the identity, so
the CPU path is bit-identical to a pipeline without device support; on CUDA the same seed
gives the same noise, and results differ only by the float kernels (see docs/DESIGN.md,
"Devices").
"""

from __future__ import annotations

import os

import torch

from pipeline.core.errors import PipelineError

DEVICES = ("auto", "cpu", "cuda")


def resolve(name: str) -> torch.device:
    """`auto` is CUDA when torch sees a GPU, else the CPU; `cuda` without a GPU is an error."""
    if name not in DEVICES:
        raise PipelineError(f"compute.device must be one of {', '.join(DEVICES)}, got {name!r}")
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda":
        if not torch.cuda.is_available():
            raise PipelineError(
                f"compute.device is cuda but torch {torch.__version__} sees no GPU "
                f"(a CPU-only wheel, or no driver); set compute.device: cpu or auto"
            )
        deterministic_cuda()
    return torch.device(name)


def deterministic_cuda() -> None:
    """The determinism switches torch offers on CUDA: deterministic cuDNN kernels, no
    autotuning, cuBLAS with a fixed workspace, and a warning (not an error) where an op has
    no deterministic kernel. Atomics-based reductions in such ops can still vary run to run."""
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.backends.cudnn.deterministic = True
    torch.backends.cudnn.benchmark = False
    torch.backends.cuda.matmul.allow_tf32 = False
    torch.backends.cudnn.allow_tf32 = False
    torch.use_deterministic_algorithms(True, warn_only=True)


def randn(shape, generator: torch.Generator | None, device: torch.device) -> torch.Tensor:
    return torch.randn(shape, generator=generator).to(device)


def rand(shape, generator: torch.Generator | None, device: torch.device) -> torch.Tensor:
    return torch.rand(shape, generator=generator).to(device)


def randint(high: int, shape, generator: torch.Generator | None, device: torch.device) -> torch.Tensor:
    return torch.randint(0, high, shape, generator=generator).to(device)


def describe(device: torch.device) -> str:
    """The device in words, for timings and logs."""
    if device.type == "cuda":
        return f"cuda ({torch.cuda.get_device_name(device)})"
    return "cpu"
