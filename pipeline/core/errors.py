"""Exceptions for errors a user can act on. The CLI turns them into a one-line message and an
exit code instead of a traceback: 2 for a `PipelineError`, 130 for an `Interrupted` stage."""


class PipelineError(ValueError):
    """A user-actionable error: the message says what is wrong and what to do."""


class Interrupted(Exception):
    """A stage stopped by Ctrl-C; the message says what was kept and how to resume."""
