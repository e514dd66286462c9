"""The bottom layer every package may import: the strict config model, YAML loading and the errors.

Nothing here imports another package of the project (see tests/test_layers.py).
"""
