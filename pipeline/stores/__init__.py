"""What the stages write and read back: the episode store (demos, rollouts, monitored
rollouts), the scores and splits table schemas with their checked loaders, and the resumable
chunk checkpoints.

May import: `pipeline.core`."""
