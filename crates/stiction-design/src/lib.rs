#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod analysis;
pub mod closed_loop;
pub mod defaults;
pub mod design;
pub mod discretize;
pub mod error;
pub mod linalg;
pub mod optimum;
pub mod plant;
pub mod request;
pub mod tuning;

pub use analysis::{Analysis, analyze, analyze_with};
pub use closed_loop::{ClosedLoop, LoopCheck};
pub use design::{design, design_all, evaluate};
pub use error::DesignError;
pub use optimum::{
    DampingOptimum, FreeParameter, LoopMode, Tuning, characteristic_polynomial, normalized,
    table_one,
};
pub use plant::{Drive, ZohPlant};
pub use request::{
    DEFAULT_MIN_DAMPING, DesignRequest, EstimatorKind, ExplicitGains, Filters, Structure,
};
pub use stiction_control::{PositionFir, SpeedControllerForm};
pub use tuning::{Coefficients, ControllerForm, Design, EstimatorCoefficients};

/// The modules stand in one order (ARCHITECTURE.md): a module names only modules before it, so
/// the design of one structure, the analysis of a design and the search for defaults each stand on
/// their own below the entry point.
#[cfg(test)]
mod layering {
    const ORDER: [(&str, &str); 10] = [
        ("error", include_str!("error.rs")),
        ("linalg", include_str!("linalg.rs")),
        ("plant", include_str!("plant.rs")),
        ("optimum", include_str!("optimum.rs")),
        ("request", include_str!("request.rs")),
        ("discretize", include_str!("discretize.rs")),
        ("closed_loop", include_str!("closed_loop.rs")),
        ("tuning", include_str!("tuning.rs")),
        ("analysis", include_str!("analysis.rs")),
        ("defaults", include_str!("defaults.rs")),
    ];

    #[test]
    fn modules_name_only_lower_modules() {
        let all: Vec<&str> = ORDER.iter().map(|(n, _)| *n).chain(["design"]).collect();
        for (i, (name, src)) in ORDER.iter().enumerate() {
            // Code only: doc comments may point upwards ("chosen above it").
            let code: String = src
                .lines()
                .filter(|l| !l.trim_start().starts_with("//"))
                .collect::<Vec<_>>()
                .join("\n");
            for higher in &all[i + 1..] {
                let (a, b) = (format!("crate::{higher}::"), format!("crate::{higher};"));
                let c = format!("crate::{higher}::{{");
                assert!(
                    !code.contains(&a) && !code.contains(&b) && !code.contains(&c),
                    "{name}.rs names the higher module {higher}"
                );
            }
        }
        // `analysis` and `defaults` are siblings: neither names the other.
        let defaults = ORDER[9].1;
        assert!(!defaults.contains("crate::analysis"));
    }
}
