"""Solutions as records: the solution file, the solutions cache, shipped references, gait metrics."""
