"""The optimizer's error for a problem that cannot be set up or solved as asked."""


class ProblemError(ValueError):
    """An optimal control problem that cannot be set up (bad bounds, sizes, names)."""
