//! The `tree` dynamics core at one state, for the cross-checks against MuJoCo and Pinocchio:
//! the mass matrix, bias forces, inverse and forward dynamics.
//!
//! `q` (19) is (trunk position, trunk quaternion w x y z, 12 joint angles in `JOINT_NAMES`
//! order); `v`, `a` and `tau` (18) start with the trunk's body-frame linear then angular parts
//! (Pinocchio's free-flyer convention). `armature` (kg·m²) is the servo rotor inertia; 0 leaves
//! it out.

use numpy::ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::prelude::*;

use crate::error::{Error, Result};
use crate::robot::Robot;
use irondog_sim::tree::aba::forward_dynamics;
use irondog_sim::tree::crba::mass_matrix;
use irondog_sim::tree::rnea::inverse_dynamics;
use irondog_sim::tree::{ArmatureTerms, Kinematics, NQ, NV, TreeModel, TreeParams};

type ArrayArg<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// A 1-D array of `N` finite values.
fn vector<const N: usize>(arg: &str, a: &ArrayArg<'_>) -> Result<[f64; N]> {
    let view = a.as_array();
    if view.shape() != [N] {
        return Err(Error::Argument {
            arg: arg.to_string(),
            expected: format!("shape ({N},)"),
            got: format!("shape {:?}", view.shape()),
        });
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(view.iter()) {
        if !x.is_finite() {
            return Err(Error::Argument {
                arg: arg.to_string(),
                expected: "finite values".to_string(),
                got: format!("{x}"),
            });
        }
        *o = *x;
    }
    Ok(out)
}

/// The configuration, with a non-zero quaternion.
fn config(a: &ArrayArg<'_>) -> Result<[f64; NQ]> {
    let q = vector::<NQ>("q", a)?;
    let n = q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
    if n < 1e-9 {
        return Err(Error::Argument {
            arg: "q".to_string(),
            expected: "a non-zero trunk quaternion in q[3:7]".to_string(),
            got: format!("{:?}", &q[3..7]),
        });
    }
    Ok(q)
}

fn tree(robot: &Robot, armature: f64) -> Result<TreeModel> {
    if !(armature.is_finite() && armature >= 0.0) {
        return Err(Error::Argument {
            arg: "armature".to_string(),
            expected: "a finite value >= 0 (kg·m²)".to_string(),
            got: format!("{armature}"),
        });
    }
    let params = TreeParams {
        armature: (armature > 0.0).then_some(armature),
        ..TreeParams::default()
    };
    Ok(TreeModel::new(&robot.model, &params)?)
}

fn out1<'py>(py: Python<'py>, x: &[f64; NV]) -> Bound<'py, PyArray1<f64>> {
    Array1::from(x.to_vec()).into_pyarray(py)
}

/// The joint-space mass matrix M(q), (18, 18).
#[pyfunction]
#[pyo3(signature = (robot, q, armature=0.0))]
fn tree_mass_matrix<'py>(
    py: Python<'py>,
    robot: &Robot,
    q: ArrayArg<'py>,
    armature: f64,
) -> Result<Bound<'py, PyArray2<f64>>> {
    let q = config(&q)?;
    let t = tree(robot, armature)?;
    let v = [0.0; NV];
    let kin = Kinematics::new(&t, &q, &v);
    let arm = ArmatureTerms::new(&t, &q, &v)?;
    let m = mass_matrix(&t, &kin, &arm);
    Ok(Array2::from_shape_fn((NV, NV), |(i, j)| m[i][j]).into_pyarray(py))
}

/// The bias forces C(q, v)·v + g(q), (18,).
#[pyfunction]
#[pyo3(signature = (robot, q, v, armature=0.0))]
fn tree_bias<'py>(
    py: Python<'py>,
    robot: &Robot,
    q: ArrayArg<'py>,
    v: ArrayArg<'py>,
    armature: f64,
) -> Result<Bound<'py, PyArray1<f64>>> {
    let (q, v) = (config(&q)?, vector::<NV>("v", &v)?);
    let t = tree(robot, armature)?;
    let kin = Kinematics::new(&t, &q, &v);
    let arm = ArmatureTerms::new(&t, &q, &v)?;
    Ok(out1(py, &inverse_dynamics(&t, &kin, &arm, &[0.0; NV])))
}

/// Inverse dynamics τ = M(q)·a + C(q, v)·v + g(q) by RNEA, (18,).
#[pyfunction]
#[pyo3(signature = (robot, q, v, a, armature=0.0))]
fn tree_inverse_dynamics<'py>(
    py: Python<'py>,
    robot: &Robot,
    q: ArrayArg<'py>,
    v: ArrayArg<'py>,
    a: ArrayArg<'py>,
    armature: f64,
) -> Result<Bound<'py, PyArray1<f64>>> {
    let (q, v, a) = (config(&q)?, vector::<NV>("v", &v)?, vector::<NV>("a", &a)?);
    let t = tree(robot, armature)?;
    let kin = Kinematics::new(&t, &q, &v);
    let arm = ArmatureTerms::new(&t, &q, &v)?;
    Ok(out1(py, &inverse_dynamics(&t, &kin, &arm, &a)))
}

/// Forward dynamics a = M(q)⁻¹·(τ − C(q, v)·v − g(q)) by ABA, (18,).
#[pyfunction]
#[pyo3(signature = (robot, q, v, tau, armature=0.0))]
fn tree_forward_dynamics<'py>(
    py: Python<'py>,
    robot: &Robot,
    q: ArrayArg<'py>,
    v: ArrayArg<'py>,
    tau: ArrayArg<'py>,
    armature: f64,
) -> Result<Bound<'py, PyArray1<f64>>> {
    let (q, v, tau) = (
        config(&q)?,
        vector::<NV>("v", &v)?,
        vector::<NV>("tau", &tau)?,
    );
    let t = tree(robot, armature)?;
    let kin = Kinematics::new(&t, &q, &v);
    let arm = ArmatureTerms::new(&t, &q, &v)?;
    Ok(out1(py, &forward_dynamics(&t, &kin, &arm, &tau)?))
}

/// Register the functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tree_mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(tree_bias, m)?)?;
    m.add_function(wrap_pyfunction!(tree_inverse_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(tree_forward_dynamics, m)?)?;
    Ok(())
}
