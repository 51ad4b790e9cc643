//! `BatchSim`: N simulated episodes stepped by one call, a thin layer over
//! `irondog_sim::BatchSim`.
//!
//! The outputs live in numpy arrays that this object allocates once and owns. `reset`,
//! `reset_subset` and `step` overwrite them in place (one bulk copy per buffer, no per-env
//! Python objects), and the getters and the tuple `step` returns hand out these same arrays: a
//! caller that wants to keep a value past the next call copies it.

use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::error::{Error, Result};
use crate::robot::Robot;
use irondog_core::config::EngineKind;
use irondog_core::gait::Pattern;
use irondog_core::task::OBS_SIZE;
use irondog_sim::batch::ACTION_SIZE;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::task::ActionMode;
use irondog_sim::terrain::TerrainKind;
use irondog_sim::{BatchSim as Batch, EnvOptions, Physics};

/// A shape as Python prints a tuple: `(12,)`, `(64, 12)`.
fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn argument(arg: impl Into<String>, expected: impl Into<String>, got: impl Into<String>) -> Error {
    Error::Argument {
        arg: arg.into(),
        expected: expected.into(),
        got: got.into(),
    }
}

/// A 1-D sequence (list, tuple, numpy array) of non-negative integers.
fn u64_list(arg: &str, obj: &Bound<'_, PyAny>) -> Result<Vec<u64>> {
    let items = obj.try_iter().map_err(|_| {
        argument(
            arg,
            "a 1-D sequence of non-negative integers",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".to_string()),
        )
    })?;
    items
        .enumerate()
        .map(|(k, item)| {
            let item = item?;
            item.extract::<u64>().map_err(|_| {
                argument(
                    format!("{arg}[{k}]"),
                    "a non-negative integer",
                    item.repr()
                        .map(|r| r.to_string())
                        .unwrap_or_else(|_| "?".to_string()),
                )
            })
        })
        .collect()
}

/// A seed: a Python integer in [0, 2^64).
fn seed_arg(arg: &str, obj: &Bound<'_, PyAny>) -> Result<u64> {
    obj.extract::<u64>().map_err(|_| {
        argument(
            arg,
            "an integer in [0, 2**64)",
            obj.repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "?".to_string()),
        )
    })
}

/// The actions as N × 12 float32s, env-major, checked for shape, dtype and finiteness.
fn read_actions(py: Python<'_>, actions: &Bound<'_, PyAny>, n: usize) -> Result<Vec<f32>> {
    let array = match actions.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => py
            .import("numpy")?
            .call_method1("asarray", (actions,))?
            .cast_into::<PyUntypedArray>()
            .map_err(PyErr::from)?,
    };
    let shape = array.shape().to_vec();
    if shape != [n, ACTION_SIZE] {
        return Err(argument(
            "actions",
            format!("shape {}", shape_str(&[n, ACTION_SIZE])),
            shape_str(&shape),
        ));
    }
    let dtype = array.dtype();
    let kind = dtype.kind();
    let values: Vec<f32> = if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
        let a = array.cast::<PyArray2<f32>>().map_err(PyErr::from)?;
        a.try_readonly()
            .map_err(|e| argument("actions", "a readable array", e.to_string()))?
            .as_array()
            .iter()
            .copied()
            .collect()
    } else if dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        let a = array.cast::<PyArray2<f64>>().map_err(PyErr::from)?;
        a.try_readonly()
            .map_err(|e| argument("actions", "a readable array", e.to_string()))?
            .as_array()
            .iter()
            .map(|&x| x as f32)
            .collect()
    } else if matches!(kind, b'f' | b'i' | b'u') {
        let a = array
            .call_method1("astype", ("float32",))?
            .cast_into::<PyArray2<f32>>()
            .map_err(PyErr::from)?;
        a.try_readonly()
            .map_err(|e| argument("actions", "a readable array", e.to_string()))?
            .as_array()
            .iter()
            .copied()
            .collect()
    } else {
        return Err(argument(
            "actions",
            "a numeric dtype (float32 or float64)",
            format!("dtype {}", dtype.str()?),
        ));
    };
    if let Some(i) = values.iter().position(|x| !x.is_finite()) {
        return Err(argument(
            format!("actions[{}, {}]", i / ACTION_SIZE, i % ACTION_SIZE),
            "a finite float32",
            if values[i].is_nan() {
                "nan".to_string()
            } else {
                values[i].to_string()
            },
        ));
    }
    Ok(values)
}

/// Copy `src` into the numpy array `dst` (same number of elements, C-contiguous).
fn fill<T: numpy::Element + Copy, D: numpy::ndarray::Dimension>(
    py: Python<'_>,
    name: &str,
    dst: &Py<numpy::PyArray<T, D>>,
    src: impl ExactSizeIterator<Item = T>,
) -> Result<()> {
    let bound = dst.bind(py);
    let mut rw = bound
        .try_readwrite()
        .map_err(|e| argument(name, "a writable output array", e.to_string()))?;
    let slice = rw
        .as_slice_mut()
        .map_err(|e| argument(name, "a contiguous output array", e.to_string()))?;
    if slice.len() != src.len() {
        return Err(argument(
            name,
            format!("{} elements", src.len()),
            slice.len().to_string(),
        ));
    }
    for (d, s) in slice.iter_mut().zip(src) {
        *d = s;
    }
    Ok(())
}

/// The cores this process may run on (`std::thread::available_parallelism`, which honours the
/// CPU affinity and cgroup quotas); 1 if the platform cannot tell.
fn machine_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn never_reset() -> Error {
    argument(
        "BatchSim",
        "reset() before reading the state",
        "an env never reset",
    )
}

/// A flat vector as a (len / width, width) array.
fn rows<'py, T: numpy::Element>(
    py: Python<'py>,
    flat: Vec<T>,
    width: usize,
) -> Result<Bound<'py, PyArray2<T>>> {
    let n = flat.len() / width.max(1);
    Ok(PyArray1::from_vec(py, flat).reshape([n, width])?)
}

/// N episodes of one robot, stepped together (GIL released, rayon threads). Env i is reset
/// with `seed + i`. Outputs are reused numpy arrays owned by this object (see the module doc).
#[pyclass(module = "irondog._native")]
pub struct BatchSim {
    sim: Batch,
    control_dt: f64,
    physics_dt: f64,
    engine: EngineKind,
    obs: Py<PyArray2<f32>>,
    reward: Py<PyArray1<f32>>,
    reward_terms: Py<PyArray2<f32>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
    sim_unstable: Py<PyArray1<bool>>,
    x_velocity: Py<PyArray1<f32>>,
    distance: Py<PyArray1<f32>>,
    roll: Py<PyArray1<f32>>,
    pitch: Py<PyArray1<f32>>,
    clamped: Py<PyArray1<i32>>,
    terrain_level: Py<PyArray1<i32>>,
}

type StepOutputs = (
    Py<PyArray2<f32>>,
    Py<PyArray1<f32>>,
    Py<PyArray1<bool>>,
    Py<PyArray1<bool>>,
    Py<PyArray1<bool>>,
);

impl BatchSim {
    /// Copy every output of the core batch into the numpy arrays.
    fn publish(&self, py: Python<'_>) -> Result<()> {
        let s = &self.sim;
        fill(
            py,
            "observations",
            &self.obs,
            s.observations().iter().copied(),
        )?;
        fill(py, "rewards", &self.reward, s.rewards().iter().copied())?;
        fill(
            py,
            "reward_terms",
            &self.reward_terms,
            s.reward_terms().iter().copied(),
        )?;
        fill(
            py,
            "terminated",
            &self.terminated,
            s.terminated().iter().map(|&f| f != 0),
        )?;
        fill(
            py,
            "truncated",
            &self.truncated,
            s.truncated().iter().map(|&f| f != 0),
        )?;
        fill(
            py,
            "sim_unstable",
            &self.sim_unstable,
            s.sim_unstable().iter().map(|&f| f != 0),
        )?;
        let infos = s.infos();
        fill(
            py,
            "x_velocity",
            &self.x_velocity,
            infos.iter().map(|i| i.x_velocity as f32),
        )?;
        fill(
            py,
            "distance",
            &self.distance,
            infos.iter().map(|i| i.distance as f32),
        )?;
        fill(py, "roll", &self.roll, infos.iter().map(|i| i.roll as f32))?;
        fill(
            py,
            "pitch",
            &self.pitch,
            infos.iter().map(|i| i.pitch as f32),
        )?;
        fill(
            py,
            "clamped",
            &self.clamped,
            infos.iter().map(|i| i.clamped as i32),
        )?;
        fill(
            py,
            "terrain_level",
            &self.terrain_level,
            infos.iter().map(|i| i.terrain_level as i32),
        )?;
        Ok(())
    }

    /// Env `index`'s world, checked.
    fn world(&self, index: i64) -> Result<&irondog_sim::World> {
        let n = self.sim.num_envs();
        let e = usize::try_from(index)
            .ok()
            .and_then(|i| self.sim.env(i))
            .ok_or_else(|| {
                argument(
                    "index",
                    format!("an env index in [0, {n})"),
                    index.to_string(),
                )
            })?;
        e.world().ok_or_else(never_reset)
    }

    /// One row of `width` float32s per env from its world.
    fn per_world<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        f: impl Fn(&irondog_sim::World) -> Vec<f64>,
    ) -> Result<Bound<'py, PyArray2<f32>>> {
        let mut out = Vec::with_capacity(width * self.sim.num_envs());
        for e in self.sim.envs() {
            let w = e.world().ok_or_else(never_reset)?;
            out.extend(f(w).into_iter().map(|x| x as f32));
        }
        rows(py, out, width)
    }

    fn outputs(&self, py: Python<'_>) -> StepOutputs {
        (
            self.obs.clone_ref(py),
            self.reward.clone_ref(py),
            self.terminated.clone_ref(py),
            self.truncated.clone_ref(py),
            self.sim_unstable.clone_ref(py),
        )
    }
}

#[pymethods]
impl BatchSim {
    /// `num_envs` episodes of `robot`; `num_threads` 0 means all cores, and more threads than
    /// the machine's cores (`max_threads()`) is a `ConfigError`; `gait` is the baseline's
    /// pattern; `joint_noise` bounds the initial joint-angle noise (rad). Call `reset` first.
    #[new]
    #[pyo3(signature = (
        robot, num_envs, action_mode="residual_foot", terrain="flat", num_threads=0,
        gait="trot", joint_noise=0.02
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        robot: &Robot,
        num_envs: i64,
        action_mode: &str,
        terrain: &str,
        num_threads: i64,
        gait: &str,
        joint_noise: f64,
    ) -> Result<BatchSim> {
        let n = usize::try_from(num_envs)
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| argument("num_envs", ">= 1", num_envs.to_string()))?;
        let threads = usize::try_from(num_threads)
            .map_err(|_| argument("num_threads", ">= 0", num_threads.to_string()))?;
        let cores = machine_cores();
        if threads > cores {
            return Err(Error::Config {
                arg: "num_threads".to_string(),
                expected: format!(
                    "0 (all cores) or at most the {cores} cores this machine has (more threads \
                     than cores only compete for them)"
                ),
                got: num_threads.to_string(),
            });
        }
        let opts = EnvOptions {
            action_mode: ActionMode::from_name(action_mode)?,
            terrain: TerrainKind::from_name(terrain)?,
            pattern: Pattern::from_name(gait).map_err(|_| {
                argument(
                    "gait",
                    format!("one of {:?}", Pattern::NAMES),
                    format!("{gait:?}"),
                )
            })?,
            joint_noise,
            ..EnvOptions::default()
        };
        let model = robot.model.clone();
        let engine = model.config.physics.engine;
        let sim = py.detach(move || Batch::new(&model, opts, n, threads))?;
        let (control_dt, physics_dt) = match sim.env(0) {
            Some(e) => (e.dt(), e.physics_dt()),
            None => return Err(argument("num_envs", ">= 1", "0")),
        };
        Ok(BatchSim {
            sim,
            control_dt,
            physics_dt,
            engine,
            obs: PyArray2::zeros(py, [n, OBS_SIZE], false).unbind(),
            reward: PyArray1::zeros(py, n, false).unbind(),
            reward_terms: PyArray2::zeros(py, [n, N_REWARD_TERMS], false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            sim_unstable: PyArray1::from_vec(py, vec![false; n]).unbind(),
            x_velocity: PyArray1::zeros(py, n, false).unbind(),
            distance: PyArray1::zeros(py, n, false).unbind(),
            roll: PyArray1::zeros(py, n, false).unbind(),
            pitch: PyArray1::zeros(py, n, false).unbind(),
            clamped: PyArray1::zeros(py, n, false).unbind(),
            terrain_level: PyArray1::zeros(py, n, false).unbind(),
        })
    }

    /// Reset every env, env i with `seed + i`; returns the observations array.
    fn reset(&mut self, py: Python<'_>, seed: &Bound<'_, PyAny>) -> Result<Py<PyArray2<f32>>> {
        let seed = seed_arg("seed", seed)?;
        let sim = &mut self.sim;
        py.detach(|| sim.reset(seed))?;
        self.publish(py)?;
        Ok(self.obs.clone_ref(py))
    }

    /// Reset the envs `indices` (no index twice) with `seeds` (one each); the others keep
    /// running. Returns the observations array.
    fn reset_subset(
        &mut self,
        py: Python<'_>,
        indices: &Bound<'_, PyAny>,
        seeds: &Bound<'_, PyAny>,
    ) -> Result<Py<PyArray2<f32>>> {
        let indices = u64_list("indices", indices)?
            .into_iter()
            .map(|i| usize::try_from(i).unwrap_or(usize::MAX))
            .collect::<Vec<_>>();
        let seeds = u64_list("seeds", seeds)?;
        let sim = &mut self.sim;
        py.detach(|| sim.reset_subset(&indices, &seeds))?;
        self.publish(py)?;
        Ok(self.obs.clone_ref(py))
    }

    /// Step every env with its row of `actions` ((num_envs, 12), float32 or float64, finite;
    /// checked before anything changes). Returns the reused arrays
    /// `(observations, rewards, terminated, truncated, sim_unstable)`.
    fn step(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> Result<StepOutputs> {
        let n = self.sim.num_envs();
        let actions = read_actions(py, actions, n)?;
        let sim = &mut self.sim;
        py.detach(|| sim.step(&actions))?;
        self.publish(py)?;
        Ok(self.outputs(py))
    }

    /// The number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.sim.num_envs()
    }

    /// The worker threads.
    #[getter]
    fn num_threads(&self) -> usize {
        self.sim.num_threads()
    }

    /// The cores this process may run on: the largest `num_threads` accepted.
    #[staticmethod]
    fn max_threads() -> usize {
        machine_cores()
    }

    /// The observation length per env.
    #[getter]
    fn obs_size(&self) -> usize {
        OBS_SIZE
    }

    /// The action length per env.
    #[getter]
    fn action_size(&self) -> usize {
        ACTION_SIZE
    }

    /// The control step (s).
    #[getter]
    fn control_dt(&self) -> f64 {
        self.control_dt
    }

    /// The physics step (s).
    #[getter]
    fn physics_dt(&self) -> f64 {
        self.physics_dt
    }

    /// The physics engine stepping the worlds: `"tree"` or `"rapier"` (the robot config's
    /// `physics.engine`).
    #[getter]
    fn physics(&self) -> &'static str {
        self.engine.name()
    }

    /// Observations, (N, OBS_SIZE) float32 (reused array).
    #[getter]
    fn observations(&self, py: Python<'_>) -> Py<PyArray2<f32>> {
        self.obs.clone_ref(py)
    }

    /// Rewards of the last step, (N,) float32 (reused array).
    #[getter]
    fn rewards(&self, py: Python<'_>) -> Py<PyArray1<f32>> {
        self.reward.clone_ref(py)
    }

    /// Reward terms of the last step, (N, len(REWARD_TERMS)) float32 (reused array).
    #[getter]
    fn reward_terms(&self, py: Python<'_>) -> Py<PyArray2<f32>> {
        self.reward_terms.clone_ref(py)
    }

    /// Terminated flags of the last step, (N,) bool (reused array).
    #[getter]
    fn terminated(&self, py: Python<'_>) -> Py<PyArray1<bool>> {
        self.terminated.clone_ref(py)
    }

    /// Truncated flags of the last step, (N,) bool (reused array).
    #[getter]
    fn truncated(&self, py: Python<'_>) -> Py<PyArray1<bool>> {
        self.truncated.clone_ref(py)
    }

    /// Unstable-simulation flags of the last step, (N,) bool (reused array).
    #[getter]
    fn sim_unstable(&self, py: Python<'_>) -> Py<PyArray1<bool>> {
        self.sim_unstable.clone_ref(py)
    }

    /// Trunk forward velocity (m/s) of the last step, (N,) float32 (reused array).
    #[getter]
    fn x_velocity(&self, py: Python<'_>) -> Py<PyArray1<f32>> {
        self.x_velocity.clone_ref(py)
    }

    /// Trunk x displacement since the reset (m), (N,) float32 (reused array).
    #[getter]
    fn distance(&self, py: Python<'_>) -> Py<PyArray1<f32>> {
        self.distance.clone_ref(py)
    }

    /// Trunk roll (rad) of the last step, (N,) float32 (reused array).
    #[getter]
    fn roll(&self, py: Python<'_>) -> Py<PyArray1<f32>> {
        self.roll.clone_ref(py)
    }

    /// Trunk pitch (rad) of the last step, (N,) float32 (reused array).
    #[getter]
    fn pitch(&self, py: Python<'_>) -> Py<PyArray1<f32>> {
        self.pitch.clone_ref(py)
    }

    /// Legs whose targets were clamped to the workspace or joint limits in the last step,
    /// (N,) int32 (reused array).
    #[getter]
    fn clamped(&self, py: Python<'_>) -> Py<PyArray1<i32>> {
        self.clamped.clone_ref(py)
    }

    /// The terrain level of the episode each env's last step belonged to (docs/envs.md,
    /// "Terrain curriculum"), (N,) int32 (reused array).
    #[getter]
    fn terrain_level(&self, py: Python<'_>) -> Py<PyArray1<i32>> {
        self.terrain_level.clone_ref(py)
    }

    /// Each env's terrain level now, (N,) int32 (a new array): after a reset, the level of the
    /// episode it starts (the curriculum moves it at resets).
    fn terrain_levels<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i32>> {
        let levels: Vec<i32> = self
            .sim
            .terrain_levels()
            .into_iter()
            .map(|l| l as i32)
            .collect();
        PyArray1::from_vec(py, levels)
    }

    /// The action of each env that reproduces the baseline gait at its next step, (N, 12)
    /// float32 (a new array): zero in the residual modes, the scaled baseline targets in
    /// `joint` mode.
    fn baseline_actions<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f32>>> {
        let a = self.sim.baseline_actions()?;
        rows(py, a, ACTION_SIZE)
    }

    /// True joint angles (rad, `JOINT_NAMES` order), (N, 12) float32 (a new array).
    fn joint_positions<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f32>>> {
        self.per_world(py, 12, |w| w.joint_positions().to_vec())
    }

    /// The joint targets (rad, `JOINT_NAMES` order) each env commanded at its last step, after
    /// the workspace and joint-limit clamps (the start pose after a reset), (N, 12) float64 (a
    /// new array).
    fn joint_targets<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f64>>> {
        let flat = self
            .sim
            .envs()
            .iter()
            .flat_map(|e| e.joint_targets())
            .collect();
        rows(py, flat, 12)
    }

    /// Servo shaft torques of the last physics step (N·m), (N, 12) float32 (a new array).
    fn servo_torques<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f32>>> {
        self.per_world(py, 12, |w| w.servo_torques().to_vec())
    }

    /// Servo shaft speeds of the last physics step (rad/s), (N, 12) float32 (a new array).
    fn servo_velocities<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f32>>> {
        self.per_world(py, 12, |w| w.servo_velocities().to_vec())
    }

    /// Trunk poses `[x, y, z, qw, qx, qy, qz]` (m), (N, 7) float32 (a new array).
    fn trunk_poses<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f32>>> {
        self.per_world(py, 7, |w| {
            let mut v = w.trunk_position().to_vec();
            v.extend_from_slice(&w.trunk_quaternion());
            v
        })
    }

    /// Foot sphere centres in the world (m), (N, 4, 3) float32 (a new array).
    fn foot_positions<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray3<f32>>> {
        let a = self.per_world(py, 12, |w| w.foot_positions().concat())?;
        Ok(a.reshape([self.sim.num_envs(), 4, 3])?)
    }

    /// Foot contact flags, (N, 4) bool (a new array).
    fn foot_contacts<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<bool>>> {
        let mut out = Vec::with_capacity(4 * self.sim.num_envs());
        for e in self.sim.envs() {
            let w = e.world().ok_or_else(never_reset)?;
            out.extend_from_slice(&w.foot_contacts());
        }
        rows(py, out, 4)
    }

    /// Each env's velocity command of the next step `[vx (m/s), vy (m/s), yaw rate (rad/s)]`,
    /// the yaw rate with the heading hold's correction (the command in the observation), (N, 3)
    /// float32 (a new array).
    fn commands<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f32>>> {
        let out = self
            .sim
            .envs()
            .iter()
            .flat_map(|e| {
                let c = e.command();
                [c.vx as f32, c.vy as f32, c.yaw_rate as f32]
            })
            .collect();
        rows(py, out, 3)
    }

    /// Test hook: env `index`'s next step fails with an error that is not a blow-up (it must
    /// raise `IronDogError`, not report `sim_unstable`).
    fn _fail_next_step(&mut self, index: usize) -> Result<()> {
        let n = self.sim.num_envs();
        let env = self
            .sim
            .env_mut(index)
            .ok_or_else(|| argument("index", format!("< {n}"), index.to_string()))?;
        env.fail_next_step();
        Ok(())
    }

    /// Each env's gait time of its next step (s), (N,) float64 (a new array).
    fn gait_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.sim.envs().iter().map(|e| e.time()).collect())
    }

    /// World poses of env `index`'s 13 links `[x, y, z, qw, qx, qy, qz]` (m): the trunk,
    /// then coxa, femur and tibia of each leg in leg order; (13, 7) float64 (a new array).
    fn link_poses<'py>(&self, py: Python<'py>, index: i64) -> Result<Bound<'py, PyArray2<f64>>> {
        let w = self.world(index)?;
        rows(py, w.link_poses().concat(), 7)
    }

    /// The ground height (m) under each `(x, y)` row of `points` in env `index`'s world,
    /// (K,) float64 (a new array).
    fn ground_heights<'py>(
        &self,
        py: Python<'py>,
        index: i64,
        points: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let w = self.world(index)?;
        let pts = py
            .import("numpy")?
            .call_method1("asarray", (points, "float64"))?
            .cast_into::<PyUntypedArray>()
            .map_err(PyErr::from)?;
        let shape = pts.shape().to_vec();
        if shape.len() != 2 || shape[1] != 2 {
            return Err(argument("points", "shape (K, 2)", shape_str(&shape)));
        }
        let a = pts.cast::<PyArray2<f64>>().map_err(PyErr::from)?;
        let ro = a
            .try_readonly()
            .map_err(|e| argument("points", "a readable array", e.to_string()))?;
        let view = ro.as_array();
        let h = view
            .rows()
            .into_iter()
            .map(|r| w.ground_height(r[0], r[1]))
            .collect();
        Ok(PyArray1::from_vec(py, h))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<BatchSim>()
}
