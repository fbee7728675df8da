"""Real generative checks of the two heads on toy problems."""

import numpy as np
import pytest
import torch

from pipeline.policy.heads import DiffusionHead, FlowHead, cosine_alpha_bar
from pipeline.policy.unet import ConditionalUnet1D

H, DA = 8, 2


def _net():
    return ConditionalUnet1D(DA, 4, [16, 32], kernel_size=3, time_emb_dim=16)


def _bimodal(n, gen):
    """Chunks that are all +0.6 or all -0.6 (p = 1/2): a mean-regressor would output 0."""
    sign = torch.randint(0, 2, (n, 1, 1), generator=gen).float() * 2 - 1
    return sign * 0.6 * torch.ones(n, H, DA)


def _fit(head, steps=300):
    gen = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    opt = torch.optim.AdamW(head.parameters(), lr=3e-3)
    losses = []
    for _ in range(steps):
        a = _bimodal(64, gen)
        loss = head.loss(a, torch.zeros(64, 4), gen)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return losses


@pytest.mark.parametrize(
    "make",
    [
        lambda: FlowHead(_net(), sample_steps=10),
        lambda: DiffusionHead(_net(), 50, 10, "ddim"),
        lambda: DiffusionHead(_net(), 50, 10, "ddim", prediction="sample"),
    ],
    ids=["flow", "diffusion-epsilon", "diffusion-sample"],
)
def test_loss_decreases_and_samples_cover_both_modes(make):
    torch.set_num_threads(1)  # (the suite runs two pytest workers on 2 cores)
    # the net's initial weights from a fixed seed, not from wherever an earlier test on this worker
    # left the global RNG (CI failed once so); epsilon prediction at 300 steps misses the modes
    # from some inits (init seed 2 of 0-3: 0.72 of the samples near a mode)
    torch.manual_seed(0)
    head = make()
    losses = _fit(head)
    assert np.mean(losses[-50:]) < 0.6 * np.mean(losses[:20])
    head.eval()
    x = head.sample(torch.zeros(400, 4), (H, DA), torch.Generator().manual_seed(1))
    m = x.mean(dim=(1, 2))
    pos, neg = (m > 0.3).float().mean().item(), (m < -0.3).float().mean().item()
    assert pos > 0.25 and neg > 0.25, (pos, neg)  # both modes, not the mean
    assert pos + neg > 0.85  # few samples between the modes
    near = torch.minimum((x - 0.6).abs(), (x + 0.6).abs()).mean().item()
    assert near < 0.2  # a mean regressor would sit at 0, i.e. 0.6 from both modes


def test_ddpm_sampler_runs_and_schedule_is_monotone():
    ab = cosine_alpha_bar(100)
    assert torch.all(ab[1:] < ab[:-1]) and 0 < ab[-1] < ab[0] < 1
    head = DiffusionHead(_net(), 20, 5, "ddpm")
    x = head.sample(torch.zeros(3, 4), (H, DA), torch.Generator().manual_seed(0))
    assert x.shape == (3, H, DA) and torch.isfinite(x).all()
    assert DiffusionHead(_net(), 100, 4).timesteps(4) == [99, 74, 49, 24]


class _Oracle(torch.nn.Module):
    """A net that returns a fixed output, to pin what each prediction type's target is."""

    def __init__(self, out):
        super().__init__()
        self.out = out

    def forward(self, x, t, cond):
        return self.out.expand_as(x)


def test_prediction_targets_and_clipping():
    """epsilon regresses the noise, sample the clean chunk: a net that outputs the clean chunk
    has zero `sample` loss, and DDIM with it returns that chunk in one step; clipping bounds the
    clean-chunk estimate to [-1, 1] and `clip_sample=False` does not."""
    gen = torch.Generator().manual_seed(0)
    a = torch.full((4, H, DA), 0.5)
    exact = DiffusionHead(_Oracle(a[:1]), 20, 1, "ddim", prediction="sample")
    assert exact.loss(a, torch.zeros(4, 4), gen).item() == 0.0
    x = exact.sample(torch.zeros(4, 4), (H, DA), gen)
    torch.testing.assert_close(x, a)
    assert (
        DiffusionHead(_Oracle(a[:1]), 20, 1, "ddim", prediction="epsilon").loss(a, torch.zeros(4, 4), gen).item() > 0.1
    )
    far = torch.full((1, H, DA), 3.0)
    clipped = DiffusionHead(_Oracle(far), 20, 1, "ddim", prediction="sample").sample(torch.zeros(2, 4), (H, DA), gen)
    free = DiffusionHead(_Oracle(far), 20, 1, "ddim", prediction="sample", clip_sample=False).sample(
        torch.zeros(2, 4), (H, DA), gen
    )
    torch.testing.assert_close(clipped, torch.ones_like(clipped))
    torch.testing.assert_close(free, torch.full_like(free, 3.0))


def test_bad_head_options():
    with pytest.raises(ValueError, match="sampler"):
        DiffusionHead(_net(), 10, 5, "euler")
    with pytest.raises(ValueError, match="sample_steps"):
        DiffusionHead(_net(), 10, 50)
    with pytest.raises(ValueError, match="prediction"):
        DiffusionHead(_net(), 10, 5, prediction="v")
