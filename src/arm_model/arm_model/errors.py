"""The one error type of the model core: everything wrong with a graph or a model request."""


class GraphError(ValueError):
    """A malformed graph or model: the message names the edge and/or line at fault.

    Attributes ``edge`` (edge number or None) and ``line`` (1-based line of the input text or
    None) let callers point at the problem without parsing the message.
    """

    def __init__(self, message, edge=None, line=None, source=None):
        where = []
        if source:
            where.append(str(source))
        if line is not None:
            where.append(f"line {line}")
        if edge is not None:
            where.append(f"edge {edge}")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)
        self.edge = edge
        self.line = line
        self.source = source
        self.reason = message


class ModelError(ValueError):
    """A request a model cannot answer: wrong array sizes, unknown parameter or model."""
