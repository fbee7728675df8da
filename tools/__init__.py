"""Developer tools: not imported by any stage, so editing them re-runs nothing."""
