//! Leg FK/IK and body IK over (N, 3) arrays.

use nalgebra::Vector3;
use numpy::ndarray::{Array2, Array3, ArrayView2};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

use crate::error::{Error, Result};
use crate::robot::Robot;
use irondog_core::Leg;
use irondog_core::kinematics::{self as kin, BodyPose};

/// A leg by name (`FR`, `FL`, `BR`, `BL`).
pub fn leg_arg(leg: &str) -> Result<Leg> {
    Leg::from_name(leg).ok_or_else(|| Error::Argument {
        arg: "leg".to_string(),
        expected: format!("one of {:?}", irondog_core::LEG_NAMES),
        got: format!("{leg:?}"),
    })
}

/// Check that an array has `cols` columns.
pub fn check_cols(arg: &str, a: &ArrayView2<'_, f64>, cols: usize) -> Result<()> {
    if a.ncols() == cols {
        Ok(())
    } else {
        Err(Error::Argument {
            arg: arg.to_string(),
            expected: format!("shape (N, {cols})"),
            got: format!("{:?}", a.shape()),
        })
    }
}

#[pyfunction]
fn leg_fk<'py>(
    py: Python<'py>,
    robot: &Robot,
    leg: &str,
    q: PyReadonlyArray2<'py, f64>,
) -> Result<Bound<'py, PyArray2<f64>>> {
    let leg = leg_arg(leg)?;
    let q = q.as_array();
    check_cols("q", &q, 3)?;
    let mut out = Array2::<f64>::zeros((q.nrows(), 3));
    for (i, row) in q.rows().into_iter().enumerate() {
        let p = kin::leg_fk(&robot.model, leg, [row[0], row[1], row[2]]);
        out.row_mut(i)
            .assign(&numpy::ndarray::arr1(&[p.x, p.y, p.z]));
    }
    Ok(out.into_pyarray(py))
}

#[pyfunction]
fn leg_ik<'py>(
    py: Python<'py>,
    robot: &Robot,
    leg: &str,
    xyz: PyReadonlyArray2<'py, f64>,
) -> Result<Bound<'py, PyArray2<f64>>> {
    let leg = leg_arg(leg)?;
    let xyz = xyz.as_array();
    check_cols("xyz", &xyz, 3)?;
    let mut out = Array2::<f64>::zeros((xyz.nrows(), 3));
    for (i, row) in xyz.rows().into_iter().enumerate() {
        let q = kin::leg_ik(&robot.model, leg, Vector3::new(row[0], row[1], row[2])).map_err(
            |source| Error::Element {
                arg: "xyz",
                index: i,
                source,
            },
        )?;
        out.row_mut(i).assign(&numpy::ndarray::arr1(&q));
    }
    Ok(out.into_pyarray(py))
}

#[pyfunction]
fn body_ik<'py>(
    py: Python<'py>,
    robot: &Robot,
    pose: PyReadonlyArray2<'py, f64>,
    feet: PyReadonlyArray3<'py, f64>,
) -> Result<Bound<'py, PyArray3<f64>>> {
    let pose = pose.as_array();
    let feet = feet.as_array();
    check_cols("pose", &pose, 6)?;
    if feet.shape()[1..] != [4, 3] || feet.shape()[0] != pose.nrows() {
        return Err(Error::Argument {
            arg: "feet".to_string(),
            expected: format!("shape ({}, 4, 3)", pose.nrows()),
            got: format!("{:?}", feet.shape()),
        });
    }
    let mut out = Array3::<f64>::zeros((pose.nrows(), 4, 3));
    for i in 0..pose.nrows() {
        let p = pose.row(i);
        let bp = BodyPose {
            translation: [p[0], p[1], p[2]],
            rpy: [p[3], p[4], p[5]],
        };
        let f: [Vector3<f64>; 4] = std::array::from_fn(|l| {
            Vector3::new(feet[[i, l, 0]], feet[[i, l, 1]], feet[[i, l, 2]])
        });
        let q = kin::body_ik(&robot.model, &bp, &f).map_err(|source| Error::Element {
            arg: "pose",
            index: i,
            source,
        })?;
        for (l, ql) in q.iter().enumerate() {
            for (j, v) in ql.iter().enumerate() {
                out[[i, l, j]] = *v;
            }
        }
    }
    Ok(out.into_pyarray(py))
}

#[pyfunction]
fn standing_feet<'py>(py: Python<'py>, robot: &Robot) -> Bound<'py, PyArray2<f64>> {
    let feet = kin::standing_feet(&robot.model);
    Array2::from_shape_fn((4, 3), |(l, j)| feet[l][j]).into_pyarray(py)
}

#[pyfunction]
fn hip_positions<'py>(py: Python<'py>, robot: &Robot) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((4, 3), |(l, j)| robot.model.hip(Leg::ALL[l])[j]).into_pyarray(py)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(leg_fk, m)?)?;
    m.add_function(wrap_pyfunction!(leg_ik, m)?)?;
    m.add_function(wrap_pyfunction!(body_ik, m)?)?;
    m.add_function(wrap_pyfunction!(standing_feet, m)?)?;
    m.add_function(wrap_pyfunction!(hip_positions, m)?)?;
    Ok(())
}
