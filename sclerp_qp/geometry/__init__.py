"""Geometry: unit dual quaternions, screw motions (ScLERP), SO(3) and SE(3) helpers."""
