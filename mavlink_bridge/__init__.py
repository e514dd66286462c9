"""MAVLink link to the autopilot: attitude and gimbal in, targets out."""
