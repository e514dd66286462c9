"""Frame sources for ``eyeinsky run``: simulated scenarios, video files and live cameras/streams."""
