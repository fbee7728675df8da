"""The foundation every stage stands on: errors, the artifact paths, atomic I/O, progress bars,
the torch device, the reset seeds, params loading (`params`) and the params models (`schema`).

May import: `pipeline.sim` (only `task_schema`, for the task table it checks task names and
cameras against). Nothing here imports torch at module level."""
