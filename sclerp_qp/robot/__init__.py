"""Robots: the Robot (a MuJoCo model and an end-effector site), the Kinematic protocol, bundled
arms, DH tables and obstacle primitives."""
