"""The foundation every stage stands on: errors, the artifact paths, atomic I/O, progress bars,
the torch device, the reset seeds, params loading (`params`) and the params models (`schema`).

May import: nothing of the project but `pipeline.sim.tasks` (the task table the schema checks
task names against). Nothing here imports torch at module level."""
