"""Performance and accuracy benchmarks (commands that print tables)."""
