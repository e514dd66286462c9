"""Eye in the Sky application: CLI, configuration, runtime loop and sinks."""
