//! URDF export of the robot model.
