//! Friction compensation beyond the paper: each component against hand computations and
//! independent integrations, the compositions of `CompensatedCascade`, and a proptest that no step
//! with every method enabled returns a non-finite value.

mod compensated;
mod dither;
mod friction;
mod hunting;
mod lugre;
mod proptests;
mod reference;

use core::fmt::Debug;

/// Bitwise equality of two values made of floats: `Debug` prints the shortest representation
/// that round-trips and the sign of zero, so equal strings mean equal bits (NaN payloads aside).
#[track_caller]
fn assert_same<T: Debug>(a: &T, b: &T, what: &str) {
    let (x, y) = (format!("{a:?}"), format!("{b:?}"));
    assert!(x == y, "{what}:\n  {x}\n  {y}");
}

/// `|x - y| <= tol * scale`, with the numbers in the message.
#[track_caller]
fn assert_close(x: f64, y: f64, tol: f64, scale: f64, what: &str) {
    assert!(
        (x - y).abs() <= tol * scale,
        "{what}: {x:e} vs {y:e} (difference {:e}, allowed {:e})",
        (x - y).abs(),
        tol * scale
    );
}
