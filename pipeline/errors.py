"""One exception type for errors a user can fix (bad params, missing inputs).

The CLI turns these into a one-line message and a non-zero exit code instead of a traceback.
"""


class PipelineError(ValueError):
    """A user-actionable error: the message says what is wrong and what to do."""
