//! Leg forward and inverse kinematics and body IK.
