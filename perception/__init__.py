"""The per-frame stages (ego-motion, detection, tracking, classification, geometry) and their types."""
