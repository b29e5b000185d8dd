"""Reference gaits: footstep planning, walk pattern generation, datasets."""
