"""Command-line tools that need no running graph: ``simulate`` and ``analyze``."""
