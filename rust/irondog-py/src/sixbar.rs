//! The six-bar's position analysis over arrays of (femur, servo) or (femur, knee) angles.

use numpy::ndarray::{Array1, Array2, ArrayView1};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::{Error, Result};
use crate::robot::Robot;

fn same_len(a: &ArrayView1<'_, f64>, b: &ArrayView1<'_, f64>, b_name: &str) -> Result<()> {
    if a.len() == b.len() {
        Ok(())
    } else {
        Err(Error::Argument {
            arg: b_name.to_string(),
            expected: format!("{} values (as many as femur)", a.len()),
            got: b.len().to_string(),
        })
    }
}

/// Apply `f(femur, x)` elementwise.
fn map2<'py>(
    py: Python<'py>,
    femur: PyReadonlyArray1<'py, f64>,
    x: PyReadonlyArray1<'py, f64>,
    x_name: &'static str,
    f: impl Fn(f64, f64) -> irondog_core::Result<f64>,
) -> Result<Bound<'py, PyArray1<f64>>> {
    let (femur, x) = (femur.as_array(), x.as_array());
    same_len(&femur, &x, x_name)?;
    let mut out = Array1::<f64>::zeros(x.len());
    for i in 0..x.len() {
        out[i] = f(femur[i], x[i]).map_err(|source| Error::Element {
            arg: x_name,
            index: i,
            source,
        })?;
    }
    Ok(out.into_pyarray(py))
}

/// A vectorized `(femur, x) -> f64` six-bar function named after its `SixBar` method.
macro_rules! pair_fn {
    ($name:ident, $arg:ident) => {
        #[pyfunction]
        fn $name<'py>(
            py: Python<'py>,
            robot: &Robot,
            femur: PyReadonlyArray1<'py, f64>,
            $arg: PyReadonlyArray1<'py, f64>,
        ) -> Result<Bound<'py, PyArray1<f64>>> {
            map2(py, femur, $arg, stringify!($arg), |f, x| {
                robot.sixbar.$name(f, x)
            })
        }
    };
}

pair_fn!(knee_from_servo, servo);
pair_fn!(servo_from_knee, knee);
pair_fn!(transmission_ratio, servo);
pair_fn!(knee_femur_partial, servo);

#[pyfunction]
fn transmission_angles<'py>(
    py: Python<'py>,
    robot: &Robot,
    femur: PyReadonlyArray1<'py, f64>,
    servo: PyReadonlyArray1<'py, f64>,
) -> Result<Bound<'py, PyArray2<f64>>> {
    let (femur, servo) = (femur.as_array(), servo.as_array());
    same_len(&femur, &servo, "servo")?;
    let mut out = Array2::<f64>::zeros((servo.len(), 2));
    for i in 0..servo.len() {
        let a = robot
            .sixbar
            .transmission_angles(femur[i], servo[i])
            .map_err(|source| Error::Element {
                arg: "servo",
                index: i,
                source,
            })?;
        out[[i, 0]] = a[0];
        out[[i, 1]] = a[1];
    }
    Ok(out.into_pyarray(py))
}

/// The linkage's pivot points in the leg plane, (x, z) in m, for one (femur, servo) pair.
#[pyfunction]
fn linkage_points<'py>(
    py: Python<'py>,
    robot: &Robot,
    femur: f64,
    servo: f64,
) -> Result<Bound<'py, PyDict>> {
    let p = robot.sixbar.linkage_points(femur, servo)?;
    let d = PyDict::new(py);
    for (name, v) in [
        ("F", p.f),
        ("A", p.a),
        ("B", p.b),
        ("P", p.p),
        ("C", p.c),
        ("D", p.d),
        ("K", p.k),
        ("foot", p.foot),
    ] {
        d.set_item(name, v.to_vec())?;
    }
    Ok(d)
}

/// The knee working range (rad).
#[pyfunction]
fn knee_range(robot: &Robot) -> [f64; 2] {
    robot.sixbar.knee_range()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(knee_from_servo, m)?)?;
    m.add_function(wrap_pyfunction!(servo_from_knee, m)?)?;
    m.add_function(wrap_pyfunction!(transmission_ratio, m)?)?;
    m.add_function(wrap_pyfunction!(knee_femur_partial, m)?)?;
    m.add_function(wrap_pyfunction!(transmission_angles, m)?)?;
    m.add_function(wrap_pyfunction!(linkage_points, m)?)?;
    m.add_function(wrap_pyfunction!(knee_range, m)?)?;
    Ok(())
}
