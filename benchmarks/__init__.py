"""ptzcal benchmarks: ``python -m benchmarks`` runs them all (see BENCHMARKS.md)."""
