"""Visuomotor generative policies: the image encoder, the 1-D UNet, the flow-matching and
diffusion heads, the demo windows they train on, and training.

May import: `pipeline.core`, `pipeline.stores`."""

TRAINED = ("flow", "diffusion")  # the policy heads we train; importing this module loads no torch
KINDS = (*TRAINED, "external")  # external: a policy we did not train, its calls logged (pipeline/sources/external.py)
