"""Learning algorithms. This package never imports ``biped``."""
