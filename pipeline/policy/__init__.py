"""Visuomotor generative policies: encoder, 1-D UNet, flow-matching and diffusion heads."""

KINDS = ("flow", "diffusion")  # the policy heads; importing this module loads no torch
