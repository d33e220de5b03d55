"""Drawings of the paper's figures: trajectories projected on the camera image, attention bars."""
