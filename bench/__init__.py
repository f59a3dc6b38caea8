"""Benchmark layer: data, methods, the matrix runner, results store, reports and the command line."""
