"""Robots: the Robot (a MuJoCo model and an end-effector site), the Kinematic protocol, bundled
arms, DH tables, obstacle primitives and the chain's product of exponentials (batched
kinematics)."""
