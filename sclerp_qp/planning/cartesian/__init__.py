"""Whole Cartesian paths: many waypoints planned as one path over the arm's IK branches
(:func:`~.planner.plan_path`)."""
