//! `Robot`: a validated robot model with its six-bar and gait, built from the shipped config,
//! a partial TOML file and dotted overrides.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::error::{Error, Result};
use irondog_core::gait::{Gait, Preset};
use irondog_core::robot::{RobotConfig, RobotModel, TABLE2};
use irondog_core::sixbar::SixBar;

/// The robot model and everything built from it once.
#[pyclass(frozen, module = "irondog._native")]
pub struct Robot {
    /// The model.
    pub model: RobotModel,
    /// Its six-bar.
    pub sixbar: SixBar,
    /// Its gaits: the `default` and `paper` presets.
    gaits: [Gait; 2],
}

impl Robot {
    /// The gait of a preset by name.
    pub fn gait(&self, preset: &str) -> Result<&Gait> {
        let p = Preset::from_name(preset)?;
        Ok(&self.gaits[usize::from(p == Preset::Paper)])
    }
}

fn to_toml(key: &str, v: &Bound<'_, PyAny>) -> Result<toml::Value> {
    // numpy arrays and scalars: their Python equivalents (`tolist` gives lists of builtins, or
    // a builtin for a scalar or a 0-d array), so that np.array([0.1, 0.2]) is a list and
    // np.int64(5) an integer.
    if v.get_type().module()?.to_cow()?.starts_with("numpy") && v.hasattr("tolist")? {
        return to_toml(key, &v.call_method0("tolist")?);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        return Ok(toml::Value::Array(
            items
                .iter()
                .map(|x| to_toml(key, x))
                .collect::<Result<_>>()?,
        ));
    }
    // other numbers (objects with __float__)
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    Err(Error::Argument {
        arg: format!("config[{key:?}]"),
        expected: "a bool, int, float, str, list or numpy array".to_string(),
        got: v.get_type().name()?.to_string(),
    })
}

#[pymethods]
impl Robot {
    /// Build from an optional partial TOML document and a list of (dotted key, value) overrides.
    #[new]
    #[pyo3(signature = (toml_text=None, overrides=Vec::new()))]
    fn new(toml_text: Option<&str>, overrides: Vec<(String, Bound<'_, PyAny>)>) -> Result<Robot> {
        let overrides = overrides
            .iter()
            .map(|(k, v)| Ok((k.clone(), to_toml(k, v)?)))
            .collect::<Result<Vec<_>>>()?;
        let config = RobotConfig::with_overrides(toml_text, &overrides)?;
        let model = RobotModel::new(config);
        let sixbar = SixBar::new(model.config.sixbar_geometry())?;
        let gaits = [
            Gait::from_model(&model, "default")?,
            Gait::from_model(&model, "paper")?,
        ];
        Ok(Robot {
            model,
            sixbar,
            gaits,
        })
    }

    /// The config as a TOML document.
    fn config_toml(&self) -> Result<String> {
        toml::to_string(&self.model.config).map_err(|e| {
            Error::Core(irondog_core::Error::ConfigParse {
                message: e.to_string(),
            })
        })
    }

    /// Total mass (kg).
    fn total_mass(&self) -> f64 {
        self.model.total_mass()
    }

    /// Link masses (kg): trunk, coxa, femur, tibia.
    fn link_masses(&self) -> [f64; 4] {
        self.model.link_masses()
    }

    /// Joint limits (rad), 12 rows of (min, max) in `JOINT_NAMES` order.
    fn joint_limits(&self) -> Vec<[f64; 2]> {
        irondog_core::Leg::ALL
            .iter()
            .flat_map(|leg| (0..3).map(move |j| self.model.joint_limits(*leg, j)))
            .collect()
    }

    /// The standing pose of Table 5 (rad), 12 values in `JOINT_NAMES` order.
    fn standing_q(&self) -> Vec<f64> {
        irondog_core::Leg::ALL
            .iter()
            .flat_map(|leg| self.model.standing_q(*leg))
            .collect()
    }

    /// The URDF.
    fn urdf(&self) -> Result<String> {
        Ok(irondog_core::urdf::urdf(&self.model)?)
    }

    /// Every valid dotted config key.
    #[staticmethod]
    fn valid_keys() -> Vec<String> {
        RobotConfig::valid_keys()
    }

    /// Table 2 rows: (part, count, unit mass kg, link, note).
    #[staticmethod]
    fn mass_table() -> Vec<(&'static str, u32, f64, &'static str, &'static str)> {
        TABLE2
            .iter()
            .map(|r| (r.part, r.count, r.unit_mass, r.link, r.note))
            .collect()
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Robot>()
}
