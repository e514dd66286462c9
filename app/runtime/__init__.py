"""The runtime of ``eyeinsky run``: the per-frame pipeline, the loop around it, and its statistics."""
