"""Experiments: benchmarks, demos and (later) the papers' protocols."""
