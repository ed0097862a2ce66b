"""Scenarios, the runner, results, metrics and the thesis studies."""
