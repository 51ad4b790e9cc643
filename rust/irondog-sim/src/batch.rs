//! Many episodes at once ([`BatchSim`]): N [`Env`]s stepped in parallel by rayon on a private
//! thread pool, writing into flat, preallocated buffers. Env i is seeded with `seed + i`, so
//! its rollout does not depend on N or the thread count. No auto-reset here: the caller resets
//! the envs it chooses ([`BatchSim::reset_subset`]).

use std::sync::Arc;

use irondog_core::RobotModel;
use irondog_core::task::OBS_SIZE;
use rayon::prelude::*;

use crate::env::{Env, EnvOptions, N_REWARD_TERMS, StepInfo};
use crate::error::{Error, Result};
use crate::terrain::{TerrainKind, TerrainLevels};

/// The number of action components per env.
pub const ACTION_SIZE: usize = 12;

/// N envs and their output buffers.
pub struct BatchSim {
    envs: Vec<Env>,
    pool: rayon::ThreadPool,
    obs: Vec<f32>,
    reward: Vec<f32>,
    reward_terms: Vec<f32>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
    sim_unstable: Vec<u8>,
    infos: Vec<StepInfo>,
    /// Per env, the error of its last step (none normally; preallocated, so no allocation).
    failures: Vec<Option<Error>>,
}

fn bad(name: &str, message: String) -> Error {
    Error::InvalidParameter {
        name: name.to_string(),
        message,
    }
}

/// One env's step on its chunks of the batch's buffers.
fn step_one(e: &mut Env, a: &[f32], o: &mut [f32], t: &mut [f32]) -> Result<StepInfo> {
    let a: &[f32; ACTION_SIZE] = a
        .try_into()
        .map_err(|_| bad("actions", "a chunk of 12".to_string()))?;
    let t: &mut [f32; N_REWARD_TERMS] = t
        .try_into()
        .map_err(|_| bad("reward terms", format!("a chunk of {N_REWARD_TERMS}")))?;
    e.step(a, o, t)
}

impl BatchSim {
    /// `num_envs` envs of one model and options, on a pool of `num_threads` threads (0: all
    /// cores). Call [`BatchSim::reset`] before stepping.
    pub fn new(
        model: &RobotModel,
        opts: EnvOptions,
        num_envs: usize,
        num_threads: usize,
    ) -> Result<BatchSim> {
        if num_envs == 0 {
            return Err(bad("num_envs", "must be >= 1, got 0".to_string()));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(num_threads)
            .thread_name(|i| format!("irondog-sim-{i}"))
            .build()
            .map_err(|e| bad("num_threads", e.to_string()))?;
        let mut opts = opts;
        let t = &model.config.task.terrain;
        if t.curriculum && opts.terrain == TerrainKind::Rough && opts.terrain_levels.is_none() {
            // Built once, shared by every env (`Env::new` checks the config first).
            model.config.task.validate()?;
            opts.terrain_levels = Some(Arc::new(TerrainLevels::new(t)));
        }
        let envs = (0..num_envs)
            .map(|_| Env::new(model, opts.clone()))
            .collect::<Result<Vec<_>>>()?;
        Ok(BatchSim {
            envs,
            pool,
            obs: vec![0.0; num_envs * OBS_SIZE],
            reward: vec![0.0; num_envs],
            reward_terms: vec![0.0; num_envs * N_REWARD_TERMS],
            terminated: vec![0; num_envs],
            truncated: vec![0; num_envs],
            sim_unstable: vec![0; num_envs],
            infos: vec![StepInfo::default(); num_envs],
            failures: vec![None; num_envs],
        })
    }

    /// The number of envs.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The pool's thread count.
    pub fn num_threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Env `i`.
    pub fn env(&self, i: usize) -> Option<&Env> {
        self.envs.get(i)
    }

    /// All envs, in order.
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// Each env's [`Env::baseline_action`] for its next step, N × 12, env-major.
    pub fn baseline_actions(&self) -> Result<Vec<f32>> {
        let mut out = Vec::with_capacity(self.envs.len() * ACTION_SIZE);
        for e in &self.envs {
            out.extend_from_slice(&e.baseline_action()?);
        }
        Ok(out)
    }

    /// Env `i`, mutable (tests and perturbations).
    pub fn env_mut(&mut self, i: usize) -> Option<&mut Env> {
        self.envs.get_mut(i)
    }

    /// Reset every env, env i with `seed + i` (wrapping); the observations are in
    /// [`BatchSim::observations`] and the step outputs are cleared.
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        let seeds: Vec<Option<u64>> = (0..self.envs.len())
            .map(|i| Some(seed.wrapping_add(i as u64)))
            .collect();
        self.reset_with(&seeds)
    }

    /// Reset the envs `indices` with `seeds` (one each, no index twice); the others keep
    /// running untouched.
    pub fn reset_subset(&mut self, indices: &[usize], seeds: &[u64]) -> Result<()> {
        if indices.len() != seeds.len() {
            return Err(bad(
                "seeds",
                format!("expected {} seeds, got {}", indices.len(), seeds.len()),
            ));
        }
        let mut per_env: Vec<Option<u64>> = vec![None; self.envs.len()];
        for (&i, &s) in indices.iter().zip(seeds) {
            let slot = per_env.get_mut(i).ok_or_else(|| {
                bad(
                    "indices",
                    format!("index {i} out of range for {} envs", self.envs.len()),
                )
            })?;
            if slot.is_some() {
                return Err(bad("indices", format!("index {i} given twice")));
            }
            *slot = Some(s);
        }
        self.reset_with(&per_env)
    }

    fn reset_with(&mut self, seeds: &[Option<u64>]) -> Result<()> {
        let BatchSim {
            envs,
            pool,
            obs,
            reward,
            reward_terms,
            terminated,
            truncated,
            sim_unstable,
            infos,
            ..
        } = self;
        let reset_one = |((e, o), s): ((&mut Env, &mut [f32]), &Option<u64>)| {
            if let Some(s) = s {
                e.reset(*s)?;
                o.copy_from_slice(e.observation());
            }
            Ok::<(), Error>(())
        };
        if serial(pool, envs.len()) {
            envs.iter_mut()
                .zip(obs.chunks_mut(OBS_SIZE))
                .zip(seeds.iter())
                .try_for_each(reset_one)?;
        } else {
            pool.install(|| {
                envs.par_iter_mut()
                    .zip(obs.par_chunks_mut(OBS_SIZE))
                    .zip(seeds.par_iter())
                    .try_for_each(reset_one)
            })?;
        }
        for (i, s) in seeds.iter().enumerate() {
            if s.is_some() {
                reward[i] = 0.0;
                reward_terms[i * N_REWARD_TERMS..(i + 1) * N_REWARD_TERMS].fill(0.0);
                terminated[i] = 0;
                truncated[i] = 0;
                sim_unstable[i] = 0;
                infos[i] = StepInfo::default();
            }
        }
        Ok(())
    }

    /// Step every env with its action: `actions` holds N × 12 floats, env-major. Writes the
    /// observations, rewards, reward terms and flags. Errors (before anything is stepped) for a
    /// wrong length, a non-finite action or an env that was never reset. If a step fails inside
    /// an env (not a blow-up, [`Error::StepFailed`]), every other env is still stepped and its
    /// outputs written (the batch stays consistent and deterministic); the error of the lowest
    /// such env index is returned, naming that index, and its outputs are left at zero flags
    /// (it refuses to step until it is reset).
    pub fn step(&mut self, actions: &[f32]) -> Result<()> {
        let n = self.envs.len();
        if actions.len() != n * ACTION_SIZE {
            return Err(bad(
                "actions",
                format!(
                    "expected {n} × {ACTION_SIZE} = {} floats, got {}",
                    n * ACTION_SIZE,
                    actions.len()
                ),
            ));
        }
        if let Some(i) = actions.iter().position(|a| !a.is_finite()) {
            return Err(bad(
                "actions",
                format!(
                    "env {} action[{}] is not finite: {}",
                    i / ACTION_SIZE,
                    i % ACTION_SIZE,
                    actions[i]
                ),
            ));
        }
        if let Some(i) = self.envs.iter().position(|e| e.world().is_none()) {
            return Err(bad("env", format!("env {i} was never reset")));
        }
        let BatchSim {
            envs,
            pool,
            obs,
            reward_terms,
            infos,
            failures,
            ..
        } = self;
        let work = |((((e, o), t), a), (info, failure)): StepItem| match step_one(e, a, o, t) {
            Ok(i) => *info = i,
            Err(err) => {
                *info = StepInfo::default();
                *failure = Some(err);
            }
        };
        if serial(pool, envs.len()) {
            envs.iter_mut()
                .zip(obs.chunks_mut(OBS_SIZE))
                .zip(reward_terms.chunks_mut(N_REWARD_TERMS))
                .zip(actions.chunks(ACTION_SIZE))
                .zip(infos.iter_mut().zip(failures.iter_mut()))
                .for_each(work);
        } else {
            // One task per env: an env's step costs several times more when its links touch
            // the ground, so rayon's default pieces of several envs left one thread idle at the
            // end of a step (the results do not depend on the split).
            pool.install(|| {
                envs.par_iter_mut()
                    .zip(obs.par_chunks_mut(OBS_SIZE))
                    .zip(reward_terms.par_chunks_mut(N_REWARD_TERMS))
                    .zip(actions.par_chunks(ACTION_SIZE))
                    .zip(infos.par_iter_mut().zip(failures.par_iter_mut()))
                    .with_max_len(1)
                    .for_each(work)
            });
        }
        for (i, info) in self.infos.iter().enumerate() {
            self.reward[i] = info.reward;
            self.terminated[i] = u8::from(info.terminated);
            self.truncated[i] = u8::from(info.truncated);
            self.sim_unstable[i] = u8::from(info.sim_unstable);
        }
        let mut error = None;
        for (i, f) in self.failures.iter_mut().enumerate() {
            if let Some(e) = f.take()
                && error.is_none()
            {
                error = Some(match e {
                    Error::StepFailed { step, source, .. } => Error::StepFailed {
                        env: Some(i),
                        step,
                        source,
                    },
                    other => Error::InvalidParameter {
                        name: format!("env {i}"),
                        message: other.to_string(),
                    },
                });
            }
        }
        error.map_or(Ok(()), Err)
    }

    /// Observations, N × `OBS_SIZE`, env-major.
    pub fn observations(&self) -> &[f32] {
        &self.obs
    }

    /// Rewards of the last step, N.
    pub fn rewards(&self) -> &[f32] {
        &self.reward
    }

    /// Reward terms of the last step, N × `N_REWARD_TERMS` (`REWARD_TERMS` order).
    pub fn reward_terms(&self) -> &[f32] {
        &self.reward_terms
    }

    /// Terminated flags (0 or 1) of the last step, N.
    pub fn terminated(&self) -> &[u8] {
        &self.terminated
    }

    /// Truncated flags (0 or 1) of the last step, N.
    pub fn truncated(&self) -> &[u8] {
        &self.truncated
    }

    /// Unstable-simulation flags (0 or 1) of the last step, N.
    pub fn sim_unstable(&self) -> &[u8] {
        &self.sim_unstable
    }

    /// Each env's terrain level now ([`Env::terrain_level`]): after a reset, the level of the
    /// episode it starts.
    pub fn terrain_levels(&self) -> Vec<u32> {
        self.envs.iter().map(Env::terrain_level).collect()
    }

    /// Each env's [`StepInfo`] of the last step (x velocity, distance, roll, pitch, …).
    pub fn infos(&self) -> &[StepInfo] {
        &self.infos
    }
}

/// One env's share of a batch step: the env, its observation, reward terms and action, and its
/// info and failure slots.
type StepItem<'a> = (
    (((&'a mut Env, &'a mut [f32]), &'a mut [f32]), &'a [f32]),
    (&'a mut StepInfo, &'a mut Option<Error>),
);

/// Whether a batch call runs on the calling thread: a one-thread pool or a single env gains
/// nothing from the pool, and handing the work to a pool thread and back costs a wake-up each
/// way (the results are the same either way: each env steps alone).
fn serial(pool: &rayon::ThreadPool, envs: usize) -> bool {
    pool.current_num_threads() == 1 || envs <= 1
}
