"""Errors of running an experiment."""


class ExperimentError(RuntimeError):
    """The run failed; the message names the node and where its log is."""
