//! The task's action mapping over arrays: actions to joint targets at gait times, exactly as the
//! envs compute them (`irondog_sim::task::joint_targets`), for a controller outside the sim.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::error::{Error, Result};
use crate::kinematics::check_cols;
use crate::robot::Robot;
use irondog_core::gait::{Command, Pattern};
use irondog_sim::task::{self, ActionMode};

/// The joint targets (N, 12) and the clamped legs (N,).
type Targets<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<i32>>);

/// Joint targets (N, 12) (rad, `JOINT_NAMES` order) of actions (N, 12) at gait times `t` (N,)
/// (s) under one command, and per row the legs clamped to the workspace or joint limits, with
/// the `default` gait preset the envs use.
#[pyfunction]
#[pyo3(signature = (robot, actions, t, action_mode, pattern, vx, vy, yaw_rate))]
#[allow(clippy::too_many_arguments)]
fn action_joint_targets<'py>(
    py: Python<'py>,
    robot: &Robot,
    actions: PyReadonlyArray2<'py, f64>,
    t: PyReadonlyArray1<'py, f64>,
    action_mode: &str,
    pattern: &str,
    vx: f64,
    vy: f64,
    yaw_rate: f64,
) -> Result<Targets<'py>> {
    let mode = ActionMode::from_name(action_mode)?;
    let pattern = Pattern::from_name(pattern)?;
    let gait = robot.gait("default")?;
    let cmd = Command::new(vx, vy, yaw_rate);
    gait.check_command(pattern, &cmd)?;
    let actions = actions.as_array();
    check_cols("actions", &actions, 12)?;
    let t = t.as_array();
    if t.len() != actions.nrows() {
        return Err(Error::Argument {
            arg: "t".to_string(),
            expected: format!("one time per action row ({})", actions.nrows()),
            got: format!("{} times", t.len()),
        });
    }
    let cfg = &robot.model.config.task.action;
    let mut q = Array2::<f64>::zeros((actions.nrows(), 12));
    let mut clamped = Vec::with_capacity(actions.nrows());
    for (i, row) in actions.rows().into_iter().enumerate() {
        let a: [f64; 12] = std::array::from_fn(|j| row[j]);
        let (qi, c) = task::joint_targets(&robot.model, gait, pattern, &cmd, t[i], mode, &a, cfg)
            .map_err(|e| Error::Argument {
            arg: format!("actions[{i}]"),
            expected: "finite actions at a finite gait time".to_string(),
            got: e.to_string(),
        })?;
        for (j, v) in qi.iter().enumerate() {
            q[[i, j]] = *v;
        }
        clamped.push(i32::try_from(c).unwrap_or(i32::MAX));
    }
    Ok((q.into_pyarray(py), clamped.into_pyarray(py)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(action_joint_targets, m)?)?;
    Ok(())
}
