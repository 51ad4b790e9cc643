//! The Bezier curve and the gait's foot targets over arrays of times.

use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::{Error, Result};
use crate::robot::Robot;
use irondog_core::gait::{self, Command, Pattern};

fn elem(arg: &'static str) -> impl Fn((usize, irondog_core::Error)) -> Error {
    move |(index, source)| Error::Element { arg, index, source }
}

#[pyfunction]
fn bezier<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    t: PyReadonlyArray1<'py, f64>,
) -> Result<Bound<'py, PyArray2<f64>>> {
    let points = points.as_array();
    let t = t.as_array();
    let dim = points.ncols();
    let mut out = Array2::<f64>::zeros((t.len(), dim));
    macro_rules! run {
        ($d:literal) => {{
            let pts: Vec<[f64; $d]> = points
                .rows()
                .into_iter()
                .map(|r| std::array::from_fn(|j| r[j]))
                .collect();
            for (i, ti) in t.iter().enumerate() {
                let p = gait::bezier_nd(&pts, *ti).map_err(|e| elem("t")((i, e)))?;
                for j in 0..$d {
                    out[[i, j]] = p[j];
                }
            }
        }};
    }
    match dim {
        1 => run!(1),
        2 => run!(2),
        3 => run!(3),
        _ => {
            return Err(Error::Argument {
                arg: "points".to_string(),
                expected: "shape (M, D) with D in 1..=3".to_string(),
                got: format!("{:?}", points.shape()),
            });
        }
    }
    Ok(out.into_pyarray(py))
}

#[pyfunction]
#[pyo3(signature = (robot, t, pattern, preset, vx, vy, yaw_rate))]
#[allow(clippy::too_many_arguments)]
fn foot_targets<'py>(
    py: Python<'py>,
    robot: &Robot,
    t: PyReadonlyArray1<'py, f64>,
    pattern: &str,
    preset: &str,
    vx: f64,
    vy: f64,
    yaw_rate: f64,
) -> Result<Bound<'py, PyArray3<f64>>> {
    let pattern = Pattern::from_name(pattern)?;
    let gait = robot.gait(preset)?;
    let cmd = Command::new(vx, vy, yaw_rate);
    gait.check_command(pattern, &cmd)?;
    let t = t.as_array();
    let mut out = Array3::<f64>::zeros((t.len(), 4, 3));
    for (i, ti) in t.iter().enumerate() {
        let feet = gait
            .foot_targets(*ti, pattern, &cmd)
            .map_err(|e| elem("t")((i, e)))?;
        for (l, p) in feet.iter().enumerate() {
            for j in 0..3 {
                out[[i, l, j]] = p[j];
            }
        }
    }
    Ok(out.into_pyarray(py))
}

#[pyfunction]
fn gait_phase<'py>(
    py: Python<'py>,
    robot: &Robot,
    t: PyReadonlyArray1<'py, f64>,
    pattern: &str,
) -> Result<Bound<'py, PyArray2<f64>>> {
    let pattern = Pattern::from_name(pattern)?;
    let gait = robot.gait("default")?;
    let t = t.as_array();
    let mut out = Array2::<f64>::zeros((t.len(), 4));
    for (i, ti) in t.iter().enumerate() {
        let ph = gait.phase(*ti, pattern).map_err(|e| elem("t")((i, e)))?;
        for (l, v) in ph.iter().enumerate() {
            out[[i, l]] = *v;
        }
    }
    Ok(out.into_pyarray(py))
}

/// A pattern's settings: period, duty, offsets, swing and stance durations, limits and
/// default command.
#[pyfunction]
fn gait_pattern_info<'py>(
    py: Python<'py>,
    robot: &Robot,
    pattern: &str,
) -> Result<Bound<'py, PyDict>> {
    let pattern = Pattern::from_name(pattern)?;
    let gait = robot.gait("default")?;
    let lim = gait.limits(pattern);
    let d = PyDict::new(py);
    d.set_item("period", gait.period(pattern))?;
    d.set_item("duty", pattern.duty())?;
    d.set_item("offsets", pattern.offsets().to_vec())?;
    d.set_item("swing_duration", gait.swing_duration(pattern))?;
    d.set_item("stance_duration", gait.stance_duration(pattern))?;
    d.set_item("max_vx", lim.max_vx)?;
    d.set_item("max_vy", lim.max_vy)?;
    d.set_item("max_yaw_rate", lim.max_yaw_rate)?;
    d.set_item("default_vx", lim.default_vx)?;
    d.set_item("default_vy", lim.default_vy)?;
    d.set_item("default_yaw_rate", lim.default_yaw_rate)?;
    d.set_item("max_step", gait.max_step())?;
    Ok(d)
}

/// The swing shape's step-normalized control points (u, w) of a preset, shape (14, 2).
#[pyfunction]
fn gait_shape<'py>(
    py: Python<'py>,
    robot: &Robot,
    preset: &str,
) -> Result<Bound<'py, PyArray2<f64>>> {
    let gait = robot.gait(preset)?;
    let s = gait.shape();
    Ok(Array2::from_shape_fn((s.len(), 2), |(i, j)| s[i][j]).into_pyarray(py))
}

/// Table 3's control points in metres, shape (14, 2), columns (a, d).
#[pyfunction]
fn paper_points<'py>(py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
    let p = gait::PAPER_POINTS;
    Array2::from_shape_fn((p.len(), 2), |(i, j)| p[i][j]).into_pyarray(py)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GAIT_PATTERNS", Pattern::NAMES.to_vec())?;
    m.add("GAIT_PRESETS", gait::Preset::NAMES.to_vec())?;
    m.add_function(wrap_pyfunction!(bezier, m)?)?;
    m.add_function(wrap_pyfunction!(foot_targets, m)?)?;
    m.add_function(wrap_pyfunction!(gait_phase, m)?)?;
    m.add_function(wrap_pyfunction!(gait_pattern_info, m)?)?;
    m.add_function(wrap_pyfunction!(gait_shape, m)?)?;
    m.add_function(wrap_pyfunction!(paper_points, m)?)?;
    Ok(())
}
