//! The typed robot and task config: the TOML document with serde `deny_unknown_fields`, its
//! dotted overrides and the validation of plain values. Plain data only: this module depends on
//! nothing but the crate's errors, so the maths modules can take their own tables from it.

pub mod gait;
pub mod physics;
pub mod sixbar;
pub mod task;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_positive, check_value};

pub use gait::{GaitConfig, Pattern, PatternConfig, STAND_LIMITS};
pub use physics::{EngineKind, PhysicsConfig, TreePhysicsConfig};
pub use sixbar::{SixBarConfig, SixBarGeometry};
pub use task::{CommandRanges, TaskConfig};

/// The shipped Iron Dog Mini config (`python/irondog/configs/iron_dog_mini.toml`).
pub const DEFAULT_CONFIG_TOML: &str =
    include_str!("../../../../python/irondog/configs/iron_dog_mini.toml");

/// The trunk: everything that does not move with a leg.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrunkConfig {
    /// Box length along x (m). Default 0.30 (Table 2 base).
    pub length: f64,
    /// Box width along y (m). Default 0.12 (Table 2 head module).
    pub width: f64,
    /// Box height along z (m). Default 0.07 (Table 2 head module).
    pub height: f64,
    /// Mass (kg). Default 1.121 (Table 2 parts fixed to the trunk, coxa actuators included).
    pub mass: f64,
}

/// Where the legs attach and the coxa offset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegsConfig {
    /// Hip (coxa axis) x from the trunk centre (m), front +, back −. Default 0.12.
    pub hip_x: f64,
    /// Hip (coxa axis) y from the trunk centre (m), left +, right −. Default 0.06.
    pub hip_y: f64,
    /// Coxa offset L1 (m), roll axis to leg plane. Default 0.05.
    pub coxa_offset: f64,
    /// Foot sphere radius (m). Default 0.01.
    pub foot_radius: f64,
}

/// The coxa link (the roll stage, carrying the femur and tibia servos).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoxaConfig {
    /// Mass (kg), per leg. Default 0.233 (two actuators and their mounts, Table 2).
    pub mass: f64,
    /// Box size x, y, z (m). Default [0.056, 0.05, 0.04].
    pub size: [f64; 3],
}

/// A bar link of the leg plane (femur or tibia).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BarConfig {
    /// Pivot-to-pivot length (m). Default femur 0.12, tibia 0.17 (Table 2).
    pub length: f64,
    /// Width in the leg plane (m). Default 0.025 (Table 2).
    pub width: f64,
    /// Thickness across the leg plane (m). Default 0.01.
    pub thickness: f64,
    /// Mass (kg), per leg. Default femur 0.0818 (with the six-bar rods), tibia 0.048 (Table 2).
    pub mass: f64,
}

/// The servo (35 kg·cm class hobby servo).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoConfig {
    /// Stall torque (N·m). Default 3.4323 (35 kg·cm).
    pub stall_torque: f64,
    /// No-load speed (rad/s). Default 8.0554 (0.13 s/60° at 7.4 V).
    pub no_load_speed: f64,
    /// Mass (kg). Default 0.080 (Table 2 actuator).
    pub mass: f64,
    /// Proportional gain of the servo's position loop (N·m/rad). Default 100: full stall
    /// torque at about 2° of error, a stiff digital servo. Not in the paper.
    pub kp: f64,
    /// Derivative gain (N·m·s/rad). Default 0.5 (damping ratio about 0.56 on the armature
    /// alone). Not in the paper.
    pub kd: f64,
    /// Reflected rotor inertia on the output shaft (kg·m²). Default 2.0e-3: a 0.5 g·cm² coreless
    /// rotor behind a 200:1 gearbox (rust/irondog-sim/src/servo.rs). Not in the paper.
    pub armature: f64,
    /// Command latency (control steps): a target sent at control step n acts from step
    /// n + latency. Default 1 (20 ms). `task.randomization.latency` draws it per episode instead.
    pub latency: u32,
    /// Deadband (rad): position errors smaller than this give no proportional torque, larger
    /// ones are reduced by it. Default 0 (off).
    pub deadband: f64,
}

/// Joint ranges, in the joint convention of `JOINT_NAMES` (Table 5 zero and sign).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsConfig {
    /// Coxa range [min, max] (rad), all legs. Default ±0.6109 (±35°).
    pub coxa: [f64; 2],
    /// Femur range [min, max] (rad) of the left legs; right legs use [−max, −min].
    /// Default [−1.0472, 1.7453] (−60° to 100°).
    pub femur: [f64; 2],
    /// Tibia (knee) range [min, max] (rad), all legs. Default [0.3491, 2.5307] (20° to 145°, the
    /// six-bar's working range `sixbar.knee_range`).
    pub tibia: [f64; 2],
}

/// The whole robot and task configuration, as in `iron_dog_mini.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// The trunk.
    pub trunk: TrunkConfig,
    /// Hip placement and coxa offset.
    pub legs: LegsConfig,
    /// The coxa link.
    pub coxa: CoxaConfig,
    /// The femur link.
    pub femur: BarConfig,
    /// The tibia link.
    pub tibia: BarConfig,
    /// The servo.
    pub servo: ServoConfig,
    /// Joint ranges.
    pub limits: LimitsConfig,
    /// The Watt six-bar geometry.
    pub sixbar: SixBarConfig,
    /// The gait presets and command limits.
    pub gait: GaitConfig,
    /// The trot task: control rate, commands, actions, termination and reward.
    pub task: TaskConfig,
    /// The physics engine.
    pub physics: PhysicsConfig,
}

/// Valid keys that the shipped config leaves unset (each has a meaning when absent; see its
/// field's doc).
pub const OPTIONAL_KEYS: [&str; 5] = [
    "task.commands.vx",
    "task.commands.vy",
    "task.commands.yaw_rate",
    "task.randomization.latency",
    "task.randomization.servo_deadband",
];

fn range(field: &str, r: [f64; 2]) -> Result<()> {
    if r.iter().all(|v| v.is_finite()) && r[0] < r[1] {
        Ok(())
    } else {
        Err(Error::InvalidValue {
            field: field.to_string(),
            message: format!(
                "must be [min, max] with min < max, got [{}, {}]",
                r[0], r[1]
            ),
        })
    }
}

impl RobotConfig {
    /// The shipped Iron Dog Mini config.
    pub fn iron_dog_mini() -> RobotConfig {
        // The shipped file is validated by the test suite; a failure here is a build defect.
        Self::from_toml_str(DEFAULT_CONFIG_TOML).expect("the shipped config is valid")
    }

    /// Parse and validate a complete config.
    pub fn from_toml_str(text: &str) -> Result<RobotConfig> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| Error::ConfigParse {
                message: e.to_string(),
            })?;
        Self::from_table(table)
    }

    /// The shipped config, with a partial TOML document merged over it and then dotted-key
    /// overrides (`("femur.mass", 0.09)`) applied in order. Unknown keys are errors that name the
    /// closest valid keys.
    pub fn with_overrides(
        partial_toml: Option<&str>,
        overrides: &[(String, toml::Value)],
    ) -> Result<RobotConfig> {
        let mut base: toml::Table =
            DEFAULT_CONFIG_TOML
                .parse()
                .map_err(|e: toml::de::Error| Error::ConfigParse {
                    message: e.to_string(),
                })?;
        let keys = Self::valid_keys();
        if let Some(text) = partial_toml {
            let user: toml::Table =
                text.parse()
                    .map_err(|e: toml::de::Error| Error::ConfigParse {
                        message: e.to_string(),
                    })?;
            merge(&mut base, user, "", &keys)?;
        }
        for (key, value) in overrides {
            set_dotted(&mut base, key, value.clone(), &keys)?;
        }
        Self::from_table(base)
    }

    /// Every valid dotted key of the config, e.g. `femur.length`: the shipped file's, then
    /// [`OPTIONAL_KEYS`].
    pub fn valid_keys() -> Vec<String> {
        let mut keys = DEFAULT_CONFIG_TOML
            .parse::<toml::Table>()
            .map(|t| dotted_keys(&t))
            .unwrap_or_default();
        keys.extend(OPTIONAL_KEYS.iter().map(|k| k.to_string()));
        keys
    }

    /// The command ranges an env with gait `pattern` samples from: each `[task.commands]`
    /// range, or the pattern's default command where it is unset (zero for
    /// [`Pattern::Stand`]). Errors if a range lies outside the pattern's limits
    /// (`gait.<pattern>.max_vx`, `max_vy`, `max_yaw_rate`), naming both keys and values.
    pub fn command_ranges(&self, pattern: Pattern) -> Result<CommandRanges> {
        let lim: &PatternConfig = self.gait.pattern(pattern);
        let c = &self.task.commands;
        let name = pattern.name();
        let pick = |key: &str, set: Option<[f64; 2]>, default: f64, max_key: &str, max: f64| {
            let Some(r) = set else {
                return Ok([default, default]);
            };
            if r[0] >= -max && r[1] <= max {
                return Ok(r);
            }
            let message = if pattern == Pattern::Stand {
                format!(
                    "[{}, {}] is not zero: gait `stand` holds the feet still and commands zero; \
                     leave task.commands.{key} unset or set it to [0, 0]",
                    r[0], r[1]
                )
            } else {
                format!(
                    "[{}, {}] exceeds `gait.{name}.{max_key}` {max}, the limit of the gait in use \
                     (`{name}`): keep it within [{}, {max}], raise gait.{name}.{max_key}, or leave \
                     task.commands.{key} unset for the gait's default ({default})",
                    r[0], r[1], -max
                )
            };
            Err(Error::InvalidValue {
                field: format!("task.commands.{key}"),
                message,
            })
        };
        Ok(CommandRanges {
            vx: pick("vx", c.vx, lim.default_vx, "max_vx", lim.max_vx)?,
            vy: pick("vy", c.vy, lim.default_vy, "max_vy", lim.max_vy)?,
            yaw_rate: pick(
                "yaw_rate",
                c.yaw_rate,
                lim.default_yaw_rate,
                "max_yaw_rate",
                lim.max_yaw_rate,
            )?,
        })
    }

    fn from_table(table: toml::Table) -> Result<RobotConfig> {
        let cfg: RobotConfig =
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| Error::ConfigParse {
                    message: e.to_string(),
                })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Check every value: lengths and masses positive, ranges ordered.
    pub fn validate(&self) -> Result<()> {
        let t = &self.trunk;
        check_positive("trunk.length", t.length)?;
        check_positive("trunk.width", t.width)?;
        check_positive("trunk.height", t.height)?;
        check_positive("trunk.mass", t.mass)?;
        let l = &self.legs;
        check_positive("legs.hip_x", l.hip_x)?;
        check_positive("legs.hip_y", l.hip_y)?;
        check_positive("legs.coxa_offset", l.coxa_offset)?;
        check_positive("legs.foot_radius", l.foot_radius)?;
        check_positive("coxa.mass", self.coxa.mass)?;
        for (i, s) in self.coxa.size.iter().enumerate() {
            check_positive(&format!("coxa.size[{i}]"), *s)?;
        }
        for (name, bar) in [("femur", &self.femur), ("tibia", &self.tibia)] {
            check_positive(&format!("{name}.length"), bar.length)?;
            check_positive(&format!("{name}.width"), bar.width)?;
            check_positive(&format!("{name}.thickness"), bar.thickness)?;
            check_positive(&format!("{name}.mass"), bar.mass)?;
        }
        check_positive("servo.stall_torque", self.servo.stall_torque)?;
        check_positive("servo.no_load_speed", self.servo.no_load_speed)?;
        check_positive("servo.mass", self.servo.mass)?;
        let sv = &self.servo;
        for (key, v, unit) in [
            ("kp", sv.kp, "N·m/rad"),
            ("kd", sv.kd, "N·m·s/rad"),
            ("armature", sv.armature, "kg·m²"),
            ("deadband", sv.deadband, "rad"),
        ] {
            check_value(
                &format!("servo.{key}"),
                v,
                v >= 0.0,
                &format!("a finite number >= 0 ({unit})"),
            )?;
        }
        check_value(
            "servo.latency",
            f64::from(sv.latency),
            sv.latency <= 10,
            "at most 10 control steps",
        )?;
        range("limits.coxa", self.limits.coxa)?;
        range("limits.femur", self.limits.femur)?;
        range("limits.tibia", self.limits.tibia)?;
        self.sixbar.validate()?;
        let ([lo, hi], [klo, khi]) = (self.limits.tibia, self.sixbar.knee_range);
        if lo < klo || hi > khi {
            return Err(Error::InvalidValue {
                field: "limits.tibia".to_string(),
                message: format!(
                    "must lie within the six-bar's working range sixbar.knee_range = [{klo}, {khi}], got [{lo}, {hi}]"
                ),
            });
        }
        self.gait.validate()?;
        self.task.validate()?;
        self.physics.tree.validate()?;
        Ok(())
    }

    /// The geometry [`crate::sixbar::SixBar::new`] reads: the `[sixbar]` table and the femur and
    /// tibia lengths.
    pub fn sixbar_geometry(&self) -> SixBarGeometry {
        SixBarGeometry::from(self)
    }
}

/// All dotted leaf keys of a table (arrays are leaves).
fn dotted_keys(table: &toml::Table) -> Vec<String> {
    fn walk(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(sub) => walk(sub, &key, out),
                _ => out.push(key),
            }
        }
    }
    let mut out = Vec::new();
    walk(table, "", &mut out);
    out
}

fn unknown(key: &str, valid: &[String]) -> Error {
    Error::UnknownKey {
        key: key.to_string(),
        suggestions: closest(key, valid, 3),
    }
}

/// The `n` valid keys closest to `key`: first those under the longest table path that `key`
/// shares with valid keys (`task` and `task.comands.vx` both look under `task.`), then the
/// rest; each group by edit distance (ties keep file order).
pub fn closest(key: &str, valid: &[String], n: usize) -> Vec<String> {
    let parts: Vec<&str> = key.split('.').collect();
    let prefix = (1..=parts.len())
        .rev()
        .map(|d| format!("{}.", parts[..d].join(".")))
        .find(|p| valid.iter().any(|v| v.starts_with(p.as_str())));
    let mut scored: Vec<(bool, usize, &String)> = valid
        .iter()
        .map(|v| {
            let outside = prefix.as_ref().is_none_or(|p| !v.starts_with(p.as_str()));
            (outside, levenshtein(key, v), v)
        })
        .collect();
    scored.sort_by_key(|(outside, d, _)| (*outside, *d));
    scored
        .into_iter()
        .take(n)
        .map(|(_, _, v)| v.clone())
        .collect()
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

fn merge(base: &mut toml::Table, user: toml::Table, prefix: &str, valid: &[String]) -> Result<()> {
    for (k, v) in user {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) => merge(b, u, &key, valid)?,
            (Some(toml::Value::Table(_)), _) => {
                return Err(Error::InvalidValue {
                    field: key,
                    message: "is a table of settings, not a value".to_string(),
                });
            }
            (Some(slot), v) => *slot = v,
            (None, v) if OPTIONAL_KEYS.contains(&key.as_str()) => {
                base.insert(k, v);
            }
            (None, _) => return Err(unknown(&key, valid)),
        }
    }
    Ok(())
}

fn set_dotted(
    base: &mut toml::Table,
    key: &str,
    value: toml::Value,
    valid: &[String],
) -> Result<()> {
    let Some((path, leaf)) = key.rsplit_once('.') else {
        return Err(unknown(key, valid));
    };
    let mut table = base;
    for part in path.split('.') {
        match table.get_mut(part) {
            Some(toml::Value::Table(sub)) => table = sub,
            _ => return Err(unknown(key, valid)),
        }
    }
    match table.get_mut(leaf) {
        Some(slot) if !slot.is_table() => {
            *slot = value;
            Ok(())
        }
        None if OPTIONAL_KEYS.contains(&key) => {
            table.insert(leaf.to_string(), value);
            Ok(())
        }
        _ => Err(unknown(key, valid)),
    }
}
