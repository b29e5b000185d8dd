"""The robot's model files: the MJCF/URDF generator, scene loading and the model checks. Imports only ``biped.core``."""
