//! `irondog._native`: the thin pyo3 layer over `irondog-core`. Arrays in, arrays out; all
//! maths lives in the core crates.

mod batch;
mod error;
mod gait;
mod kinematics;
mod robot;
mod sixbar;
mod task;
mod tree;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("JOINT_NAMES", irondog_core::JOINT_NAMES.to_vec())?;
    m.add("LEG_NAMES", irondog_core::LEG_NAMES.to_vec())?;
    m.add(
        "DEFAULT_CONFIG_TOML",
        irondog_core::robot::DEFAULT_CONFIG_TOML,
    )?;
    let layout: Vec<(&str, usize, &str, &str)> = irondog_core::task::OBS_LAYOUT
        .iter()
        .map(|f| (f.name, f.size, f.unit, f.doc))
        .collect();
    m.add("OBS_LAYOUT", layout)?;
    m.add("OBS_SIZE", irondog_core::task::OBS_SIZE)?;
    m.add("REWARD_TERMS", irondog_core::task::REWARD_TERMS.to_vec())?;
    let table: Vec<(&str, &str, &str, bool)> = irondog_core::reward::REWARD_TABLE
        .iter()
        .map(|t| (t.name, t.key, t.doc, t.when_terminated))
        .collect();
    m.add("REWARD_TABLE", table)?;
    m.add(
        "PHYSICS_ENGINES",
        irondog_core::config::EngineKind::NAMES.to_vec(),
    )?;
    robot::register(m)?;
    kinematics::register(m)?;
    gait::register(m)?;
    sixbar::register(m)?;
    batch::register(m)?;
    task::register(m)?;
    tree::register(m)?;
    Ok(())
}
