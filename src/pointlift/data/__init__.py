"""Cameras (the one convention), pair generation, manifest, torch Dataset."""
