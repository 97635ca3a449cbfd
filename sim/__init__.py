"""The body and the world: pybullet snake, world files, ground truth, synthetic experiences."""
