//! Plausibility ranges of the scenario format: every numeric key has a range wide enough for every
//! real servo drive, and a value outside it is refused as bad input with the key, the range in the
//! file's units and the reason (`drive.tei must be in [1e-7, 1] s (a current loop faster than
//! 0.1 us or slower than 1 s is not a servo drive), got 1e-9`).
//!
//! Ranges are stated in the model's own units (per-unit, s, dimensionless), so that one table
//! serves every unit system: an SI value is converted to per-unit with the file's bases and checked
//! there, and the message gives the range converted back into the file's unit. Frequencies and
//! gains are relative to the drive (the sampling time `T`, `TB`, `TM`): [`Range`] values built by
//! the functions below. The README's "Scenario files" tables list every range and the reasoning.
//!
//! The JSON Schema carries, for each key, the widest bounds over every drive and unit system
//! (the `SCHEMA_*` constants): an editor flags what no drive could have, the parser checks the
//! range of the scenario's own drive.

use crate::message::{num, num_sig};

/// A closed range `[lo, hi]` of a key's value in the model's units, and why it is plausible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Smallest plausible value.
    pub lo: f64,
    /// Largest plausible value.
    pub hi: f64,
    /// Why values outside are not a servo drive (shown in the error message).
    pub why: &'static str,
}

impl Range {
    /// `true` if `v` is finite and within `[lo, hi]`.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && v >= self.lo && v <= self.hi
    }

    /// `[-x, x]`.
    pub const fn symmetric(x: f64, why: &'static str) -> Range {
        Range { lo: -x, hi: x, why }
    }
}

/// The largest torque (p.u., also the largest force in a linear drive): 100 times the rated
/// torque, beyond the peak torque of any real drive (typically 2 to 5 times rated).
pub const TORQUE_MAX: f64 = 100.0;
/// The largest speed (p.u.): 100 times the rated speed (field weakening reaches about 10).
pub const SPEED_MAX: f64 = 100.0;

/// `tm`: the mechanical time constant `TM = J wn / Mn` (s).
pub const TM: Range = Range {
    lo: 1e-5,
    hi: 1e4,
    why: "TM is the time to reach rated speed at rated torque: below 10 us or above about 3 hours \
          is not a servo drive",
};
/// `tb`: the base time of position `TB` (s).
pub const TB: Range = Range {
    lo: 1e-6,
    hi: 1e6,
    why: "TB is the time to travel one position unit at rated speed: below 1 us or above 11 days \
          no position unit fits the drive",
};
/// `tei`: the equivalent lag of the closed current loop (s).
pub const TEI: Range = Range {
    lo: 1e-7,
    hi: 1.0,
    why: "a current loop faster than 0.1 us or slower than 1 s is not a servo drive",
};
/// `sample_time`: the controller's sampling time `T` (s).
pub const SAMPLE_TIME: Range = Range {
    lo: 1e-6,
    hi: 1.0,
    why: "a speed and position controller sampled faster than 1 MHz or slower than 1 Hz is not \
          a servo drive",
};
/// `torque_limit`, `force_limit`, `peak_torque / rated_torque`, and a structure's
/// `output_limit` times its `output_gain` (p.u. torque).
pub const TORQUE_LIMIT: Range = Range {
    lo: 1e-3,
    hi: TORQUE_MAX,
    why: "a limit between 0.1 % and 100 times the rated torque",
};
/// `rated_torque` (N m), `rated_force` (N): the torque base of an SI file.
pub const RATED_TORQUE: Range = Range {
    lo: 1e-6,
    hi: 1e8,
    why: "from a micro motor (1 uN m) to the largest mill and ship drives (1e8 N m)",
};
/// `encoder_resolution` other than 0 (position units).
pub const ENCODER_QUANTUM: Range = Range {
    lo: 1e-12,
    hi: 10.0,
    why: "from a picometre interferometer to a few counts per revolution, or 0 for an ideal \
          encoder",
};
/// `encoder_counts` (per revolution).
pub const ENCODER_COUNTS: Range = Range {
    lo: 1.0,
    hi: 1e12,
    why: "at least one count, at most 1e12 (a 40-bit encoder)",
};
/// `noise`: standard deviation of the position noise (position units).
pub const NOISE: Range = Range {
    lo: 0.0,
    hi: 10.0,
    why: "measurement noise above 10 position units is no position measurement",
};
/// `tm_error`: relative error of the design's `TM`.
pub const TM_ERROR: Range = Range {
    lo: -0.99,
    hi: 99.0,
    why: "the design TM (1 + tm_error) TM within a factor of 100 of the true one",
};
/// Friction torques `static`, `coulomb` (p.u. torque).
pub const FRICTION_TORQUE: Range = Range {
    lo: 0.0,
    hi: TORQUE_MAX,
    why: "at most 100 times the rated torque",
};
/// `viscous`, LuGre's `sigma2` (p.u. torque per p.u. speed).
pub const VISCOUS: Range = Range {
    lo: 0.0,
    hi: TORQUE_MAX,
    why: "at most 100 times the rated torque at rated speed",
};
/// `stribeck_speed` (p.u. speed).
pub const STRIBECK_SPEED: Range = Range {
    lo: 1e-6,
    hi: 10.0,
    why: "between 1e-6 and 10 times the rated speed",
};
/// `exponent` of the Stribeck curve.
pub const EXPONENT: Range = Range {
    lo: 0.1,
    hi: 10.0,
    why: "Stribeck exponents are about 0.5 to 2",
};
/// LuGre's `sigma0` (p.u. torque per p.u. speed s, the unit of `z`).
pub const SIGMA0: Range = Range {
    lo: 1.0,
    hi: 1e10,
    why: "a pre-sliding displacement mC/sigma0 between 1e-11 and 0.1 p.u. speed times s",
};
/// LuGre's `sigma1` (p.u. torque s).
pub const SIGMA1: Range = Range {
    lo: 0.0,
    hi: 1e8,
    why: "the critical damping 2 sqrt(sigma0 TM) of the stiffest bristle on the largest inertia \
          is 2e7",
};
/// Cogging amplitude and load values (p.u. torque).
pub const TORQUE: Range = Range::symmetric(TORQUE_MAX, "at most 100 times the rated torque");
/// Values of a speed reference (p.u. speed).
pub const SPEED: Range = Range::symmetric(SPEED_MAX, "at most 100 times the rated speed");
/// A phase (rad).
pub const PHASE: Range = Range::symmetric(
    std::f64::consts::TAU,
    "an angle of at most one turn either way",
);
/// The controller's time constants `te`, `tf`, `teo` (s).
pub const TIME_CONSTANT: Range = Range {
    lo: 1e-7,
    hi: 1e4,
    why: "between the fastest current loop (0.1 us) and the slowest mechanics (TM <= 1e4 s)",
};
/// The acceleration feedback gain `km`.
pub const KM: Range = Range {
    lo: 0.0,
    hi: 100.0,
    why: "acceleration feedback of at most 100 times the inertia",
};
/// The damping-optimum ratios `d2`, `d3`, `d4`.
pub const DAMPING_RATIO: Range = Range {
    lo: 0.01,
    hi: 10.0,
    why: "the damping optimum is 0.5; ratios outside [0.01, 10] are no damping optimum",
};
/// `min_damping`: the smallest accepted damping ratio of the exact discrete loop.
pub const MIN_DAMPING: Range = Range {
    lo: 0.0,
    hi: 0.99,
    why: "a damping ratio below 1",
};
/// `torque_noise_budget`: the largest rms torque-reference noise of a default design (p.u. torque).
pub const TORQUE_NOISE_BUDGET: Range = Range {
    lo: 1e-6,
    hi: TORQUE_MAX,
    why: "an rms torque noise between 1e-6 (below the resolution of any current loop) and 100 \
          times the rated torque",
};
/// `output_gain` (p.u. torque per controller unit).
pub const OUTPUT_GAIN: Range = Range {
    lo: 1e-9,
    hi: 1e9,
    why: "a controller unit worth between 1e-9 and 1e9 times the rated torque",
};
/// Coefficients of a `speed_filter`.
pub const FIR_COEFFICIENT: Range = Range::symmetric(
    100.0,
    "a position filter summing to 1 with coefficients of at most 100",
);
/// `metrics.stick_speed` (p.u. speed).
pub const STICK_SPEED: Range = Range {
    lo: 1e-9,
    hi: 1.0,
    why: "a stuck-speed band between 1e-9 and 1 times the rated speed",
};
/// The times of a table file (s).
pub const TABLE_TIME: Range = Range {
    lo: 0.0,
    hi: 1e6,
    why: "from the start of the run to the longest run (1e6 sampling times of 1 s)",
};
/// The largest table file (bytes), also the largest scenario file.
pub const MAX_FILE_BYTES: u64 = 16 << 20;
/// The most rows of a table file.
pub const MAX_TABLE_ROWS: usize = 1_000_000;
/// The longest scenario or structure name (characters): it names files.
pub const MAX_NAME_CHARS: usize = 64;
/// The most sampling periods of a run, `duration / sample_time`: its trace (about 20 columns of
/// f64 per sample) then takes about 160 MB.
pub const MAX_SAMPLES: f64 = 1e6;

/// Signal frequencies (Hz): at most the Nyquist frequency `1/(2T)` for what the controller samples
/// (a reference, an injected signal), at most 10 times it for a load acting on the plant.
pub fn frequency(sample_time: f64, load: bool) -> Range {
    if load {
        Range {
            lo: 0.0,
            hi: 5.0 / sample_time,
            why: "a load oscillating faster than 10 times the Nyquist frequency 1/(2T) is \
                  averaged out by the inertia",
        }
    } else {
        Range {
            lo: 0.0,
            hi: 0.5 / sample_time,
            why: "above the Nyquist frequency 1/(2T) the controller sees only an alias",
        }
    }
}

/// Cogging periods per position unit: at rated speed (`1/TB` position units per s) the cogging
/// frequency `periods/TB` is at most 10 times the sampling rate `1/T` (so at the largest
/// plausible speed, 100 times rated, at most 1000 times).
pub fn cogging_periods(tb: f64, sample_time: f64) -> Range {
    Range {
        lo: 0.0,
        hi: 10.0 * tb / sample_time,
        why: "at rated speed the cogging frequency periods/TB must be at most 10 times the \
              sampling rate 1/T",
    }
}

/// Values of a position reference (position units): the distance covered at 100 times the rated
/// speed within the run, `100 duration / TB`.
pub fn position(duration: f64, tb: f64) -> Range {
    Range::symmetric(
        SPEED_MAX * duration / tb,
        "the distance covered at 100 times the rated speed within the run, 100 duration/TB",
    )
}

/// Values of an injected signal (controller units): at most 100 times the rated torque.
pub fn injected(output_gain: f64) -> Range {
    Range::symmetric(
        TORQUE_MAX / output_gain,
        "at most 100 times the rated torque: 100/output_gain controller units",
    )
}

/// A ramp's slope for values within `values` over the run of `duration`.
pub fn slope(values: &Range, duration: f64) -> Range {
    Range::symmetric(
        values.hi / duration,
        "the ramp must stay within the signal's range over the run",
    )
}

/// The start of a signal (s): within the run.
pub fn start(duration: f64) -> Range {
    Range {
        lo: 0.0,
        hi: duration,
        why: "within the run [0, duration]",
    }
}

/// A position profile's `max_speed` (position units per s): `TB max_speed` between 1e-9 and 100
/// times the rated speed.
pub fn profile_speed(tb: f64) -> Range {
    Range {
        lo: 1e-9 / tb,
        hi: SPEED_MAX / tb,
        why: "the cruise speed TB max_speed between 1e-9 and 100 times the rated speed",
    }
}

/// A position profile's `acceleration` (position units per s^2): the torque `TM TB acceleration`
/// between 1e-9 and 100 times the rated torque.
pub fn profile_acceleration(tb: f64, tm: f64) -> Range {
    Range {
        lo: 1e-9 / (tb * tm),
        hi: TORQUE_MAX / (tb * tm),
        why: "the torque TM TB acceleration between 1e-9 and 100 times the rated torque",
    }
}

/// A trapezoid's `max_speed` of a signal that is not a position (value units per s): from 1e-9 of
/// the signal's range per s to the whole range within one sampling time.
pub fn rate(values: &Range, sample_time: f64) -> Range {
    Range {
        lo: 1e-9 * values.hi,
        hi: values.hi / sample_time,
        why: "from 1e-9 of the signal's range per s to the whole range within one sampling time",
    }
}

/// A trapezoid's `acceleration` of a signal that is not a position (value units per s^2).
pub fn rate_of_rate(values: &Range, sample_time: f64) -> Range {
    Range {
        lo: 1e-9 * values.hi,
        hi: values.hi / (sample_time * sample_time),
        why: "from 1e-9 of the signal's range per s^2 to the whole range within one sampling time \
              squared",
    }
}

/// Explicit `kw` as a torque gain (p.u. torque per p.u. speed, the controller's `kw` times its
/// output gain): the speed loop's crossover `Kw/TM` at most 100/T.
pub fn kw(tm: f64, sample_time: f64) -> Range {
    Range {
        lo: 0.0,
        hi: 100.0 * tm / sample_time,
        why: "the speed loop's crossover Kw/TM at most 100/T (16 times the sampling rate)",
    }
}

/// Explicit `ti` as a torque-gain integral time (s, the controller's `ti` over its output gain):
/// the integral loop's frequency `1/sqrt(TI TM)` between `1e-4/T` and `100/T`.
pub fn ti(tm: f64, sample_time: f64) -> Range {
    let t2 = sample_time * sample_time;
    Range {
        lo: 1e-4 * t2 / tm,
        hi: 1e8 * t2 / tm,
        why: "the integral loop's frequency 1/sqrt(TI TM) between 1e-4/T and 100/T",
    }
}

/// Explicit `ka` (p.u. speed per p.u. position): the position loop's crossover `Ka/TB` between
/// `1e-6/T` and `100/T`.
pub fn ka(tb: f64, sample_time: f64) -> Range {
    Range {
        lo: 1e-6 * tb / sample_time,
        hi: 100.0 * tb / sample_time,
        why: "the position loop's crossover Ka/TB between 1e-6/T and 100/T",
    }
}

/// Checks `value` (as written in the file) against `range` after converting it with `to_range`
/// (the range's value is `value * to_range`). The message gives the key, the range in the file's
/// unit `unit`, the reason and the value as written.
pub fn check(
    key: &str,
    value: f64,
    to_range: f64,
    range: &Range,
    unit: &str,
) -> Result<(), String> {
    check_why(key, value, to_range, range, range.why, unit)
}

/// As [`check`], with the reason `why` instead of the range's own (for a key that sets a derived
/// quantity, e.g. `rated_speed` setting `TB`).
pub fn check_why(
    key: &str,
    value: f64,
    to_range: f64,
    range: &Range,
    why: &str,
    unit: &str,
) -> Result<(), String> {
    // A relative slack of 1e-12: a bound as printed (or as computed from the file's units) is in.
    let v = value * to_range;
    let slack = |b: f64| 1e-12 * b.abs();
    if v.is_finite() && v >= range.lo - slack(range.lo) && v <= range.hi + slack(range.hi) {
        return Ok(());
    }
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Err(format!(
        "{key} must be in [{}, {}]{unit} ({}), got {}",
        num_sig(range.lo / to_range, 6),
        num_sig(range.hi / to_range, 6),
        why,
        num(value)
    ))
}

/// The widest bounds of each key over every drive and unit system: the JSON Schema's `minimum`
/// and `maximum` (an editor cannot know the drive, the parser then checks the drive's own range).
pub mod schema {
    use super::*;

    /// Largest speed base (rpm with rev positions: `TB = 60/n`).
    const SPEED_BASE_MAX: f64 = 60.0 / TB.lo;
    /// Smallest speed base (rad/s or m/s: `TB = 1/n`).
    const SPEED_BASE_MIN: f64 = 1.0 / TB.hi;
    /// Largest and smallest speed base in rad/s (or m/s).
    const WN_MAX: f64 = SPEED_BASE_MAX * std::f64::consts::TAU / 60.0;
    const WN_MIN: f64 = SPEED_BASE_MIN;
    /// Largest torque per speed unit factor `Mn / wn`.
    const PER_SPEED_MAX: f64 = RATED_TORQUE.hi / SPEED_BASE_MIN;

    /// `duration` (s): `[2 T, 1e6 T]`.
    pub const DURATION: (f64, f64) = (2.0 * SAMPLE_TIME.lo, 1e6 * SAMPLE_TIME.hi);
    /// Torques in any unit (p.u., N m, N).
    pub const TORQUE_ANY: f64 = TORQUE_MAX * RATED_TORQUE.hi;
    /// Torque limits in any unit.
    pub const LIMIT: (f64, f64) = (TORQUE_LIMIT.lo * RATED_TORQUE.lo, TORQUE_ANY);
    /// `inertia` (kg m^2) and `mass` (kg): `TM Mn / wn`.
    pub const INERTIA: (f64, f64) = (
        TM.lo * RATED_TORQUE.lo / WN_MAX,
        TM.hi * RATED_TORQUE.hi / WN_MIN,
    );
    /// `rated_speed` in any speed unit.
    pub const RATED_SPEED: (f64, f64) = (SPEED_BASE_MIN, SPEED_BASE_MAX);
    /// Torque per speed (viscous, sigma2) in any unit.
    pub const VISCOUS_ANY: f64 = VISCOUS.hi * PER_SPEED_MAX;
    /// `sigma0` in any unit.
    pub const SIGMA0_ANY: (f64, f64) = (
        SIGMA0.lo * RATED_TORQUE.lo / SPEED_BASE_MAX,
        SIGMA0.hi * PER_SPEED_MAX,
    );
    /// `sigma1` in any unit.
    pub const SIGMA1_ANY: f64 = SIGMA1.hi * PER_SPEED_MAX;
    /// Speeds (Stribeck speed) in any unit.
    pub const STRIBECK_ANY: (f64, f64) = (
        STRIBECK_SPEED.lo * SPEED_BASE_MIN,
        STRIBECK_SPEED.hi * SPEED_BASE_MAX,
    );
    /// `metrics.stick_speed` in any unit.
    pub const STICK_ANY: (f64, f64) = (
        STICK_SPEED.lo * SPEED_BASE_MIN,
        STICK_SPEED.hi * SPEED_BASE_MAX,
    );
    /// Cogging periods per position unit: `10 TB / T`.
    pub const PERIODS: f64 = 10.0 * TB.hi / SAMPLE_TIME.lo;
    /// Signal frequencies (Hz): a load's `5 / T`.
    pub const FREQUENCY: f64 = 5.0 / SAMPLE_TIME.lo;
    /// Signal values of any kind (positions `100 duration / TB`, speeds, torques, controller units).
    pub const VALUE: f64 = {
        let p = SPEED_MAX * DURATION.1 / TB.lo;
        let c = TORQUE_MAX / OUTPUT_GAIN.lo;
        if p > c { p } else { c }
    };
    /// Signal rates (slopes, trapezoid speeds) of any kind.
    pub const RATE: f64 = VALUE / SAMPLE_TIME.lo;
    /// Signal accelerations of any kind.
    pub const RATE_OF_RATE: f64 = VALUE / (SAMPLE_TIME.lo * SAMPLE_TIME.lo);
    /// `torque_noise_budget` in any unit.
    pub const NOISE_BUDGET: (f64, f64) = (
        TORQUE_NOISE_BUDGET.lo * RATED_TORQUE.lo,
        TORQUE_NOISE_BUDGET.hi * RATED_TORQUE.hi,
    );
    /// `output_gain` in any unit.
    pub const OUTPUT_GAIN_ANY: (f64, f64) = (
        OUTPUT_GAIN.lo * RATED_TORQUE.lo,
        OUTPUT_GAIN.hi * RATED_TORQUE.hi,
    );
    /// `output_limit` (controller units).
    pub const OUTPUT_LIMIT: (f64, f64) = (
        TORQUE_LIMIT.lo / OUTPUT_GAIN.hi,
        TORQUE_MAX / OUTPUT_GAIN.lo,
    );
    /// `ka` in any unit (p.u. or 1/s).
    pub const KA: (f64, f64) = (
        1e-6 * TB.lo / SAMPLE_TIME.hi,
        100.0 * TB.hi / SAMPLE_TIME.lo,
    );
    /// `kw` in any unit (controller units per speed unit).
    pub const KW: f64 = 100.0 * TM.hi / SAMPLE_TIME.lo / OUTPUT_GAIN.lo / SPEED_BASE_MIN;
    /// `ti` in any unit.
    pub const TI: (f64, f64) = (
        1e-4 * SAMPLE_TIME.lo * SAMPLE_TIME.lo / TM.hi * OUTPUT_GAIN.lo * SPEED_BASE_MIN,
        1e8 * SAMPLE_TIME.hi * SAMPLE_TIME.hi / TM.lo * OUTPUT_GAIN.hi * SPEED_BASE_MAX,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_message_names_key_range_reason_and_the_value_as_written() {
        assert_eq!(
            check("drive.tei", 1e-9, 1.0, &TEI, "s").unwrap_err(),
            "drive.tei must be in [1e-7, 1] s (a current loop faster than 0.1 us or slower than \
             1 s is not a servo drive), got 1e-9"
        );
        assert!(check("drive.tei", 1e-3, 1.0, &TEI, "s").is_ok());
        // In the file's units: 300 N m with a torque base of 2.5 N m is 120 p.u.
        assert_eq!(
            check(
                "friction.coulomb",
                300.0,
                1.0 / 2.5,
                &FRICTION_TORQUE,
                "N m"
            )
            .unwrap_err(),
            "friction.coulomb must be in [0, 250] N m (at most 100 times the rated torque), \
             got 300"
        );
        // Large and tiny values print compactly.
        let e = check("drive.tb", 1e308, 1.0, &TB, "s").unwrap_err();
        assert!(e.ends_with("got 1e308"), "{e}");
        let e = check(
            "drive.encoder_resolution",
            5e-324,
            1.0,
            &ENCODER_QUANTUM,
            "",
        )
        .unwrap_err();
        assert!(e.ends_with("got 5e-324"), "{e}");
        assert!(check("x", f64::NAN, 1.0, &TB, "s").is_err());
    }

    #[test]
    fn schema_bounds_are_finite_and_exclude_the_reproducers() {
        const {
            assert!(schema::INERTIA.0 > 0.0 && schema::INERTIA.1.is_finite());
            assert!(schema::VALUE.is_finite() && schema::RATE_OF_RATE.is_finite());
            assert!(schema::TI.0 > 0.0 && schema::TI.1.is_finite());
            assert!(schema::KW.is_finite());
            // The values that used to hang or overflow lie outside even the widest bounds.
            assert!(1e154 > schema::KW);
            assert!(1e-300 < schema::TI.0);
            assert!(1e98 > schema::VISCOUS_ANY);
            assert!(1e308 > schema::TORQUE_ANY);
        }
    }
}
