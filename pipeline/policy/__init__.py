"""Visuomotor generative policies: encoder, 1-D UNet, flow-matching and diffusion heads."""
