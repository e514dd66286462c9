"""Perception stages: ego-motion, detection, tracking, classification, evaluation."""
