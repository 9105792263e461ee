//! The built-in study: the shipped `scenarios/*.toml`, embedded at compile time.

use crate::input::{self, InputError};
use crate::scenario::Scenario;

/// `(file name, contents)` of every built-in scenario, in report order.
pub const FILES: [(&str, &str); 9] = [
    (
        "low-speed.toml",
        include_str!("../../../scenarios/low-speed.toml"),
    ),
    (
        "reversal.toml",
        include_str!("../../../scenarios/reversal.toml"),
    ),
    (
        "position-step.toml",
        include_str!("../../../scenarios/position-step.toml"),
    ),
    (
        "position-move.toml",
        include_str!("../../../scenarios/position-move.toml"),
    ),
    (
        "load-step.toml",
        include_str!("../../../scenarios/load-step.toml"),
    ),
    (
        "virtual-lab.toml",
        include_str!("../../../scenarios/virtual-lab.toml"),
    ),
    (
        "compensation-low-speed.toml",
        include_str!("../../../scenarios/compensation-low-speed.toml"),
    ),
    (
        "compensation-positioning.toml",
        include_str!("../../../scenarios/compensation-positioning.toml"),
    ),
    (
        "compensation-move.toml",
        include_str!("../../../scenarios/compensation-move.toml"),
    ),
];

/// The built-in scenarios, validated.
pub fn builtin() -> Result<Vec<Scenario>, InputError> {
    FILES
        .iter()
        .map(|(name, src)| input::parse(&format!("scenarios/{name}"), src, None))
        .collect()
}
