"""Differential IK: the row QP, the multi-start IK inside the limits, the collision rows."""
