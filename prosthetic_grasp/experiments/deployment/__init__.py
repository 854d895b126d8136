"""Deployment: a trained policy written as one standalone file for `prosthetic_grasp.runtime`."""
