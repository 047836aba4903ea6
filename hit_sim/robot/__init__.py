"""The UR5e + Robotiq Hand-E: model generation and the joint-velocity controller."""
