"""Omnidirectional biped walking: robot spec, kinematics, gait, simulation, analysis."""
