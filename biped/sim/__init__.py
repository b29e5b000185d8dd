"""Batched MuJoCo stepping (``mujoco.rollout``) and domain randomization. Imports only ``biped.core``."""
