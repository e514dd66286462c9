"""Procedural scenario simulator (RGB, thermal, pseudo-IR, telemetry) and a fake autopilot."""
