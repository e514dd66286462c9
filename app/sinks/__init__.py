"""Output sinks: annotated video, track files, MAVLink, Zenoh, console."""
