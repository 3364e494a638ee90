"""The graph launcher behind ``movrec launch``, ``demo``, ``replay-eval`` and ``scale-bench``: node specs,
environment, processes."""
