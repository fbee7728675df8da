"""Visuomotor generative policies: encoder, 1-D UNet, flow-matching and diffusion heads."""

TRAINED = ("flow", "diffusion")  # the policy heads we train; importing this module loads no torch
KINDS = (*TRAINED, "external")  # external: a policy we did not train, its calls logged (pipeline/sources/external.py)
