//! `ReferenceFeedforward`: exact reference speed on a ramp, acceleration torque on a parabola,
//! the speed-reference form and its refusal of a speed gain. Dyadic references: every difference
//! and product is exact, so the values are compared with `==` in f32 and f64.

use crate::common::*;
use stiction_control::*;

fn position_ff<F: Real>(kvf: f64, kaf: f64) -> ReferenceFeedforward<F> {
    ReferenceFeedforward::try_new(ReferenceFeedforwardParams {
        position_reference: true,
        tb_over_t: c(1000.0),
        tm_over_t: c(100.0),
        speed_gain: c(kvf),
        acceleration_gain: c(kaf),
    })
    .unwrap()
}

/// `aR[k] = 1/4 + k 2^-12` (slope `2^-12 / T`): `wr[0] = 0` (`aR[-1] = aR[0]`), then
/// `wr = TB slope = (TB/T) 2^-12 = 0.244140625` exactly at every sample; `wff = kvf wr`; the
/// acceleration torque is `kaf (TM/T) wr[1] = 24.4140625` at `k = 1` (the ramp starts as a
/// speed step) and exactly 0 from `k = 2` on.
fn ramp<F: Real>() {
    let ff = position_ff::<F>(0.75, 1.0);
    let mut s = ReferenceFeedforwardState::default();
    let wr = 1000.0 / 4096.0;
    assert_eq!((wr, 100.0 * wr), (0.244140625, 24.4140625));
    for k in 0..200 {
        let a = 0.25 + k as f64 / 4096.0;
        let o = ff.update(&mut s, c(a));
        let f = |x: F| x.to_f64();
        let (speed, torque) = match k {
            0 => (0.0, 0.0),
            1 => (wr, 100.0 * wr),
            _ => (wr, 0.0),
        };
        assert_eq!(f(o.reference_speed), speed, "k {k}");
        assert_eq!(f(o.speed), 0.75 * speed, "k {k}");
        assert_eq!(f(o.torque), torque, "k {k}");
    }
}

#[test]
fn ramp_f64() {
    ramp::<f64>();
}

#[test]
fn ramp_f32() {
    ramp::<f32>();
}

/// `aR[k] = 1/4 + 2^-17 k^2` (constant acceleration, exact in f32 for `k < 181`):
/// `wr[k] = (TB/T) 2^-17 (2k - 1)` for `k >= 1` (the backward difference lags half a sample),
/// `mff = kaf (TM/T)(wr[k] - wr[k-1]) = 0.5 * 100 * 1000 * 2^-16 = 0.762939453125` from `k = 2`,
/// half of it at `k = 1` (`wr[0] = 0`).
fn parabola<F: Real>() {
    let ff = position_ff::<F>(1.0, 0.5);
    let mut s = ReferenceFeedforwardState::default();
    let q = 2.0f64.powi(-17);
    let mff = 0.5 * 100.0 * 1000.0 * 2.0 * q;
    assert_eq!(mff, 0.762939453125);
    for k in 0..181usize {
        let a = 0.25 + q * (k * k) as f64;
        let o = ff.update(&mut s, c(a));
        let f = |x: F| x.to_f64();
        let (wr, torque) = match k {
            0 => (0.0, 0.0),
            1 => (1000.0 * q, mff / 2.0),
            _ => (1000.0 * q * (2 * k - 1) as f64, mff),
        };
        assert_eq!(f(o.reference_speed), wr, "k {k}");
        assert_eq!(f(o.speed), wr, "k {k}");
        assert_eq!(f(o.torque), torque, "k {k}");
    }
}

#[test]
fn parabola_f64() {
    parabola::<f64>();
}

#[test]
fn parabola_f32() {
    parabola::<f32>();
}

/// Speed reference: `wr = wR` as given, no speed feedforward, `mff = kaf (TM/T)(wR[k] - wR[k-1])`
/// with `wR[-1] = wR[0]` (no torque on the first sample even at a nonzero reference).
fn speed_reference<F: Real>() {
    let ff = ReferenceFeedforward::<F>::try_new(ReferenceFeedforwardParams {
        position_reference: false,
        tb_over_t: c(1000.0),
        tm_over_t: c(100.0),
        speed_gain: F::ZERO,
        acceleration_gain: c(0.5),
    })
    .unwrap();
    let mut s = ReferenceFeedforwardState::default();
    for (wr, torque) in [
        (0.5, 0.0),
        (0.5, 0.0),
        (0.75, 12.5),
        (0.75, 0.0),
        (-0.25, -50.0),
    ] {
        let o = ff.update(&mut s, c(wr));
        assert_eq!(o.reference_speed.to_f64(), wr);
        assert_eq!(o.speed.to_f64(), 0.0);
        assert_eq!(o.torque.to_f64(), torque, "wR {wr}");
    }
}

#[test]
fn speed_reference_f64() {
    speed_reference::<f64>();
}

#[test]
fn speed_reference_f32() {
    speed_reference::<f32>();
}

#[test]
fn reference_validation_errors() {
    let p = position_ff::<f64>(1.0, 1.0).params();
    let make = ReferenceFeedforward::try_new;
    use Param::*;
    // A speed reference is the speed: a speed gain would feed it forward twice.
    let speed_mode = ReferenceFeedforwardParams {
        position_reference: false,
        ..p
    };
    assert_eq!(
        make(speed_mode),
        Err(Error::Inconsistent(SpeedFeedforwardGain))
    );
    assert_eq!(
        Error::Inconsistent(SpeedFeedforwardGain).to_string(),
        "speed feedforward gain must be 0 in speed mode (the reference is the speed)"
    );
    assert!(
        make(ReferenceFeedforwardParams {
            speed_gain: 0.0,
            ..speed_mode
        })
        .is_ok()
    );
    for (q, err) in [
        (
            ReferenceFeedforwardParams {
                tb_over_t: 0.0,
                ..p
            },
            Error::NotPositive(TbOverT),
        ),
        (
            ReferenceFeedforwardParams {
                tb_over_t: f64::NAN,
                ..p
            },
            Error::NonFinite(TbOverT),
        ),
        (
            ReferenceFeedforwardParams {
                tm_over_t: -100.0,
                ..p
            },
            Error::NotPositive(TmOverT),
        ),
        (
            ReferenceFeedforwardParams {
                speed_gain: -1.0,
                ..p
            },
            Error::Negative(SpeedFeedforwardGain),
        ),
        (
            ReferenceFeedforwardParams {
                acceleration_gain: f64::NAN,
                ..p
            },
            Error::NonFinite(AccelerationFeedforwardGain),
        ),
        (
            ReferenceFeedforwardParams {
                acceleration_gain: -0.5,
                ..p
            },
            Error::Negative(AccelerationFeedforwardGain),
        ),
    ] {
        assert_eq!(make(q), Err(err));
    }
}
