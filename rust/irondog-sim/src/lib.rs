//! Physics of Iron Dog Mini. This crate is reserved for the rapier3d worlds, servo actuators,
//! sensors, terrain, tasks and `BatchSim`; it holds no code yet and exports nothing.
#![warn(missing_docs)]
