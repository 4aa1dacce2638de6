"""The paper's experiments as commands: benchmarks, ablations, reports."""
