"""egomotion stage."""
