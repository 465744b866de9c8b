"""The robot and its world: robot description, kinematics, URDF, materials, testbeds, poses."""
