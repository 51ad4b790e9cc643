//! The reward table: names, keys and signs agree, the shipped scales are the table's defaults,
//! and the `[task.reward.scales]` table takes exactly the table's keys.

use irondog_core::config::DEFAULT_CONFIG_TOML;
use irondog_core::gait::Command;
use irondog_core::reward::{
    N_REWARD_TERMS, REWARD_SCALE_KEYS, REWARD_TABLE, REWARD_TERMS, RewardInputs, earned,
    weighted_terms,
};
use irondog_core::task::RewardScales;
use irondog_core::{Error, RobotConfig};

#[test]
fn each_term_is_named_after_its_key_with_a_scale_of_its_sign() {
    assert_eq!(REWARD_TERMS.len(), N_REWARD_TERMS);
    let c = RobotConfig::iron_dog_mini();
    for (i, t) in REWARD_TABLE.iter().enumerate() {
        assert_eq!(REWARD_TERMS[i], t.name);
        assert_eq!(REWARD_SCALE_KEYS[i], t.key);
        let cost = t.name.strip_prefix("cost_");
        assert_eq!(
            cost.or(t.name.strip_prefix("reward_")),
            Some(t.key),
            "{}: not reward_/cost_ + its key {}",
            t.name,
            t.key
        );
        let s = c
            .task
            .reward
            .scales
            .get(t.key)
            .expect("every key has a scale");
        assert_eq!(
            s, t.default_scale,
            "{}: the shipped scale is not the table's",
            t.key
        );
        if cost.is_some() {
            assert!(s <= 0.0, "{} has a positive scale {s}", t.name);
        } else {
            assert!(s >= 0.0, "{} has a negative scale {s}", t.name);
        }
        assert!(t.doc.ends_with(')'), "{}: the doc names no unit", t.name);
    }
    let mut keys = REWARD_SCALE_KEYS.to_vec();
    keys.sort_unstable();
    keys.dedup();
    assert_eq!(keys.len(), N_REWARD_TERMS, "two terms share a key");
    assert_eq!(c.task.reward.scales, RewardScales::defaults());
}

#[test]
fn only_the_alive_bonus_is_lost_by_a_terminating_step() {
    let lost: Vec<&str> = (0..N_REWARD_TERMS)
        .filter(|&i| !earned(i, true))
        .map(|i| REWARD_TERMS[i])
        .collect();
    assert_eq!(lost, ["reward_alive"]);
    assert!((0..N_REWARD_TERMS).all(|i| earned(i, false)));
}

#[test]
fn a_still_stand_on_command_earns_the_tracking_and_alive_scales_only() {
    let r = RobotConfig::iron_dog_mini().task.reward;
    let inputs = RewardInputs {
        lin_vel: [0.0; 2],
        yaw_rate: 0.0,
        command: Command::ZERO,
        roll: 0.0,
        pitch: 0.0,
        height_error: 0.0,
        servo_torque: [1.0; 12],
        servo_velocity: [0.0; 12],
        action: [0.5; 12],
        prev_action: [0.5; 12],
        foot_contact: [true; 4],
        foot_velocity: [[0.0; 2]; 4],
        touchdown: [false; 4],
        air_time: [0.0; 4],
        link_contacts: 0,
    };
    let t = weighted_terms(&inputs, &r);
    for (i, term) in REWARD_TABLE.iter().enumerate() {
        let want = if term.name.starts_with("reward_") {
            term.default_scale
        } else {
            0.0
        };
        assert_eq!(t[i], want, "{}", term.name);
    }
}

fn with_scales(table: &str) -> String {
    let start = DEFAULT_CONFIG_TOML
        .find("[task.reward.scales]")
        .expect("the shipped config has the scales table");
    let end = start
        + DEFAULT_CONFIG_TOML[start..]
            .find("\n[")
            .expect("a table follows");
    format!(
        "{}[task.reward.scales]\n{table}{}",
        &DEFAULT_CONFIG_TOML[..start],
        &DEFAULT_CONFIG_TOML[end..]
    )
}

#[test]
fn the_scales_table_takes_exactly_the_terms_keys() {
    let all: String = REWARD_TABLE
        .iter()
        .map(|t| format!("{} = {}\n", t.key, t.default_scale))
        .collect();
    let c = RobotConfig::from_toml_str(&with_scales(&all)).expect("every key once");
    assert_eq!(c.task.reward.scales, RewardScales::defaults());
    let missing: String = REWARD_TABLE
        .iter()
        .filter(|t| t.key != "foot_slip")
        .map(|t| format!("{} = {}\n", t.key, t.default_scale))
        .collect();
    match RobotConfig::from_toml_str(&with_scales(&missing)) {
        Err(Error::ConfigParse { message }) => {
            assert!(message.contains("missing field `foot_slip`"), "{message}");
        }
        other => panic!("expected ConfigParse, got {other:?}"),
    }
    match RobotConfig::from_toml_str(&with_scales(&format!("{all}enrgy = -1.0\n"))) {
        Err(Error::ConfigParse { message }) => {
            assert!(message.contains("unknown field `enrgy`"), "{message}");
            assert!(message.contains("`energy`"), "{message}");
        }
        other => panic!("expected ConfigParse, got {other:?}"),
    }
    let o = |k: &str, v: f64| vec![(k.to_string(), toml::Value::Float(v))];
    match RobotConfig::with_overrides(None, &o("task.reward.scales.enrgy", -1.0)) {
        Err(Error::UnknownKey { key, suggestions }) => {
            assert_eq!(key, "task.reward.scales.enrgy");
            assert_eq!(suggestions[0], "task.reward.scales.energy");
        }
        other => panic!("expected UnknownKey, got {other:?}"),
    }
    match RobotConfig::with_overrides(None, &o("task.reward.scales.alive", f64::NAN)) {
        Err(Error::InvalidValue { field, .. }) => assert_eq!(field, "task.reward.scales.alive"),
        other => panic!("expected InvalidValue, got {other:?}"),
    }
}

#[test]
fn the_scales_serialize_under_their_keys_in_table_order() {
    let text = toml::to_string(&RewardScales::defaults()).expect("serializes");
    let keys: Vec<&str> = text.lines().filter_map(|l| l.split(" = ").next()).collect();
    assert_eq!(keys, REWARD_SCALE_KEYS);
}

#[test]
fn docs_envs_lists_every_term_with_its_key_default_and_falling_step_rule() {
    let doc = include_str!("../../../docs/envs.md");
    let rows: Vec<&str> = doc
        .lines()
        .filter(|l| l.starts_with("| `reward_") || l.starts_with("| `cost_"))
        .collect();
    assert_eq!(rows.len(), N_REWARD_TERMS, "docs/envs.md's reward table");
    for (row, t) in rows.iter().zip(REWARD_TABLE) {
        assert!(
            row.starts_with(&format!("| `{}` | `{}` |", t.name, t.key)),
            "{row}"
        );
        let rule = if t.when_terminated { "earned" } else { "zero" };
        assert!(
            row.ends_with(&format!("| {} | {rule} |", t.default_scale)),
            "{row}: expected the default {} and `{rule}`",
            t.default_scale
        );
    }
}

fn term(name: &str) -> &'static irondog_core::reward::RewardTerm {
    REWARD_TABLE
        .iter()
        .find(|t| t.name == name)
        .expect("a term of that name")
}

fn still_inputs() -> RewardInputs {
    RewardInputs {
        lin_vel: [0.0; 2],
        yaw_rate: 0.0,
        command: Command::new(0.1, 0.0, 0.0),
        roll: 0.0,
        pitch: 0.0,
        height_error: 0.0,
        servo_torque: [0.0; 12],
        servo_velocity: [0.0; 12],
        action: [0.0; 12],
        prev_action: [0.0; 12],
        foot_contact: [true; 4],
        foot_velocity: [[0.0; 2]; 4],
        touchdown: [false; 4],
        air_time: [0.0; 4],
        link_contacts: 0,
    }
}

#[test]
fn feet_air_time_sums_the_touchdowns_air_time_over_the_target_when_a_move_is_commanded() {
    let r = RobotConfig::iron_dog_mini().task.reward;
    assert_eq!(r.feet_air_time_target, 0.25);
    assert_eq!(r.feet_air_time_min_command, 0.02);
    let f = term("reward_feet_air_time").value;
    let mut i = still_inputs();
    assert_eq!(f(&i, &r), 0.0, "no touchdown, nothing earned");
    // FR and BL touch down after 0.30 s and 0.22 s in the air; FL is in the air (0.1 s so far)
    // and BR stands: only the touchdowns count.
    i.touchdown = [true, false, false, true];
    i.air_time = [0.30, 0.10, 0.02, 0.22];
    let want = (0.30 - 0.25) + (0.22 - 0.25);
    assert!((f(&i, &r) - want).abs() < 1e-12, "{} vs {want}", f(&i, &r));
    // A lateral or diagonal command counts by its norm.
    i.command = Command::new(0.015, 0.015, 0.0);
    assert!(
        (f(&i, &r) - want).abs() < 1e-12,
        "|(0.015, 0.015)| = 0.021 m/s is a move"
    );
    // Below the threshold (a stand, or a yaw-only command) it is zero.
    i.command = Command::new(0.01, 0.01, 0.3);
    assert_eq!(f(&i, &r), 0.0);
    i.command = Command::ZERO;
    assert_eq!(f(&i, &r), 0.0);
}

#[test]
fn collision_counts_the_links_other_than_the_feet_on_the_ground() {
    let r = RobotConfig::iron_dog_mini().task.reward;
    let f = term("cost_collision").value;
    let mut i = still_inputs();
    assert_eq!(f(&i, &r), 0.0);
    i.link_contacts = 3;
    assert_eq!(f(&i, &r), 3.0);
    let k = REWARD_SCALE_KEYS
        .iter()
        .position(|k| *k == "collision")
        .expect("key");
    let o = vec![(
        "task.reward.scales.collision".to_string(),
        toml::Value::Float(-0.5),
    )];
    let scaled = RobotConfig::with_overrides(None, &o)
        .expect("override")
        .task
        .reward;
    assert_eq!(weighted_terms(&i, &scaled)[k], -1.5);
}
