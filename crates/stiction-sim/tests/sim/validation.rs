//! Bad input: every validation error names the parameter and the constraint; non-finite controller
//! output stops the run with an error naming the time.

use crate::common::OpenLoop;
use stiction_sim::{
    Cogging, CoulombViscous, Engine, EngineConfig, FrictionModel, InitialState, IntegratorConfig,
    Karnopp, LuGre, Noise, Plant, Signal, SimError, Stribeck,
};

fn plant_err(p: Plant) -> (&'static str, &'static str) {
    let e = Engine::new(p, FrictionModel::None, EngineConfig::default()).unwrap_err();
    (e.param, e.constraint)
}

#[test]
fn plant_parameters_are_validated() {
    let d = Plant::default;
    assert_eq!(plant_err(Plant { tm: -1.0, ..d() }), ("plant.tm", "> 0"));
    assert_eq!(
        plant_err(Plant {
            tm: f64::NAN,
            ..d()
        }),
        ("plant.tm", "finite")
    );
    assert_eq!(plant_err(Plant { tb: 0.0, ..d() }), ("plant.tb", "> 0"));
    assert_eq!(
        plant_err(Plant {
            tei: f64::INFINITY,
            ..d()
        }),
        ("plant.tei", "finite")
    );
    assert_eq!(
        plant_err(Plant {
            torque_limit: Some(0.0),
            ..d()
        }),
        ("plant.torque_limit", "> 0")
    );
    let cog = Cogging {
        amplitude: 0.01,
        periods_per_unit: 4.0,
        phase: 0.0,
    };
    for (c, name) in [
        (
            Cogging {
                amplitude: f64::NAN,
                ..cog
            },
            "plant.cogging.amplitude",
        ),
        (
            Cogging {
                periods_per_unit: f64::INFINITY,
                ..cog
            },
            "plant.cogging.periods_per_unit",
        ),
        (
            Cogging {
                phase: f64::NAN,
                ..cog
            },
            "plant.cogging.phase",
        ),
    ] {
        assert_eq!(
            plant_err(Plant {
                cogging: Some(c),
                ..d()
            }),
            (name, "finite")
        );
    }
    // A signal's error names the signal and the field (before: only `plant.load`).
    let load_err = |load: Signal| {
        let e = Engine::new(
            Plant { load, ..d() },
            FrictionModel::None,
            EngineConfig::default(),
        )
        .unwrap_err();
        assert_eq!(e.param, "plant.load");
        assert_eq!(
            e.to_string(),
            format!("{} must be {}, got {}", e.name(), e.constraint, e.value)
        );
        e.to_string()
    };
    assert_eq!(
        load_err(Signal::Table(vec![(0.0, 1.0), (-1.0, 2.0)])),
        "plant.load.time must be strictly increasing, got -1"
    );
    assert_eq!(
        load_err(Signal::Table(vec![(0.0, 1.0), (1.0, f64::NAN)])),
        "plant.load.value must be finite, got NaN"
    );
    assert_eq!(
        load_err(Signal::Table(vec![])),
        "plant.load must be a non-empty table, got 0"
    );
    assert_eq!(
        load_err(Signal::Sine {
            amplitude: 1.0,
            frequency_hz: -1.0,
            phase: 0.0,
            offset: 0.0
        }),
        "plant.load.frequency_hz must be >= 0, got -1"
    );
    assert_eq!(
        load_err(Signal::Sine {
            amplitude: 1.0,
            frequency_hz: 1.0,
            phase: 0.0,
            offset: f64::INFINITY
        }),
        "plant.load.offset must be finite, got inf"
    );
    let trapezoid = |max_speed: f64, acceleration: f64| Signal::Trapezoid {
        distance: 1.0,
        max_speed,
        acceleration,
        start: 0.0,
    };
    assert_eq!(
        load_err(trapezoid(0.0, 1.0)),
        "plant.load.max_speed must be > 0, got 0"
    );
    assert_eq!(
        load_err(trapezoid(1.0, -2.0)),
        "plant.load.acceleration must be > 0, got -2"
    );
    assert_eq!(
        load_err(trapezoid(1.0, 1.0).speed_profile(f64::NAN)),
        "plant.load.distance must be finite, got NaN"
    );
    assert_eq!(
        load_err(Signal::Step {
            amplitude: 1.0,
            start: f64::NAN
        }),
        "plant.load.start must be finite, got NaN"
    );
    assert_eq!(
        load_err(Signal::Ramp {
            slope: f64::NEG_INFINITY,
            start: 0.0
        }),
        "plant.load.slope must be finite, got -inf"
    );
    let e = Engine::new(
        Plant { tm: -1.0, ..d() },
        FrictionModel::None,
        EngineConfig::default(),
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "plant.tm must be > 0, got -1");
}

fn friction_err(f: FrictionModel) -> (&'static str, &'static str) {
    let e = Engine::new(Plant::default(), f, EngineConfig::default()).unwrap_err();
    (e.param, e.constraint)
}

#[test]
fn friction_parameters_are_validated() {
    let k = Karnopp::default();
    assert_eq!(
        friction_err(
            Karnopp {
                breakaway: 0.06,
                ..k
            }
            .into()
        ),
        ("friction.karnopp.breakaway", ">= the Coulomb torque")
    );
    assert_eq!(
        friction_err(
            Karnopp {
                coulomb: -0.01,
                breakaway: 0.0,
                ..k
            }
            .into()
        ),
        ("friction.karnopp.coulomb", ">= 0")
    );
    assert_eq!(
        friction_err(Karnopp { viscous: -1.0, ..k }.into()),
        ("friction.karnopp.viscous", ">= 0")
    );
    assert_eq!(
        friction_err(
            CoulombViscous {
                coulomb: -1.0,
                viscous: 0.0
            }
            .into()
        ),
        ("friction.coulomb_viscous.coulomb", ">= 0")
    );
    let s = Stribeck::default();
    assert_eq!(
        friction_err(
            Stribeck {
                stribeck_speed: -1e-3,
                ..s
            }
            .into()
        ),
        ("friction.stribeck.stribeck_speed", "> 0")
    );
    assert_eq!(
        friction_err(Stribeck { exponent: 0.0, ..s }.into()),
        ("friction.stribeck.exponent", "> 0")
    );
    assert_eq!(
        friction_err(
            Stribeck {
                breakaway: f64::NAN,
                ..s
            }
            .into()
        ),
        ("friction.stribeck.breakaway", "finite")
    );
    let l = LuGre::default();
    assert_eq!(
        friction_err(LuGre { sigma0: 0.0, ..l }.into()),
        ("friction.lugre.sigma0", "> 0")
    );
    assert_eq!(
        friction_err(LuGre { sigma1: -1.0, ..l }.into()),
        ("friction.lugre.sigma1", ">= 0")
    );
    assert_eq!(
        friction_err(LuGre { sigma2: -1.0, ..l }.into()),
        ("friction.lugre.sigma2", ">= 0")
    );
    assert_eq!(
        friction_err(
            LuGre {
                curve: Stribeck {
                    breakaway: 0.0,
                    coulomb: 0.0,
                    ..s
                },
                ..l
            }
            .into()
        ),
        ("friction.lugre.coulomb", "> 0")
    );
    // mS > 0 but mC = 0: g(w) -> 0 while sliding, the bristle rate would divide by zero. This
    // passed validation before (only mS > 0 was required) and the run divided by 0 in the RHS.
    let zero_coulomb = LuGre {
        curve: Stribeck { coulomb: 0.0, ..s },
        ..l
    };
    assert_eq!(
        friction_err(zero_coulomb.into()),
        ("friction.lugre.coulomb", "> 0")
    );
    let e = Engine::new(
        Plant::default(),
        FrictionModel::LuGre(zero_coulomb),
        EngineConfig::default(),
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "friction.lugre.coulomb must be > 0, got 0");
}

fn config_err(c: EngineConfig) -> (&'static str, &'static str) {
    let e = Engine::new(Plant::default(), FrictionModel::None, c).unwrap_err();
    (e.param, e.constraint)
}

#[test]
fn engine_settings_are_validated() {
    let d = EngineConfig::default;
    let i = IntegratorConfig::default();
    assert_eq!(
        config_err(EngineConfig {
            sample_time: 0.0,
            ..d()
        }),
        ("engine.sample_time", "> 0")
    );
    assert_eq!(
        config_err(EngineConfig {
            encoder_quantum: Some(-1.0),
            ..d()
        }),
        ("engine.encoder_quantum", "> 0")
    );
    assert_eq!(
        config_err(EngineConfig {
            noise: Some(Noise {
                std_dev: -1.0,
                seed: 1
            }),
            ..d()
        }),
        ("engine.noise.std_dev", ">= 0")
    );
    assert_eq!(
        config_err(EngineConfig {
            integrator: IntegratorConfig { rtol: 0.0, ..i },
            ..d()
        }),
        ("integrator.rtol", "> 0")
    );
    assert_eq!(
        config_err(EngineConfig {
            integrator: IntegratorConfig {
                atol: f64::NAN,
                ..i
            },
            ..d()
        }),
        ("integrator.atol", "finite")
    );
    assert_eq!(
        config_err(EngineConfig {
            integrator: IntegratorConfig {
                fixed_step: Some(0.0),
                ..i
            },
            ..d()
        }),
        ("integrator.fixed_step", "> 0")
    );
    assert_eq!(
        config_err(EngineConfig {
            integrator: IntegratorConfig {
                event_tolerance: -1.0,
                ..i
            },
            ..d()
        }),
        ("integrator.event_tolerance", "> 0")
    );
    assert_eq!(
        config_err(EngineConfig {
            integrator: IntegratorConfig {
                max_events_per_sample: 0,
                ..i
            },
            ..d()
        }),
        ("integrator.max_events_per_sample", ">= 1")
    );
    assert_eq!(
        config_err(EngineConfig {
            initial: InitialState {
                speed: f64::NAN,
                ..InitialState::default()
            },
            ..d()
        }),
        ("initial.speed", "finite")
    );
}

#[test]
fn run_arguments_are_validated() {
    let e = Engine::new(
        Plant::default(),
        FrictionModel::default(),
        EngineConfig::default(),
    )
    .unwrap();
    let mut c = OpenLoop(|_| 0.0);
    match e.run(&mut c, &Signal::Constant(0.0), 0.0) {
        Err(SimError::Param(p)) => assert_eq!((p.param, p.constraint), ("run.duration", "> 0")),
        other => panic!("{other:?}"),
    }
    match e.run(&mut c, &Signal::Constant(f64::NAN), 1.0) {
        Err(SimError::Param(p)) => {
            assert_eq!((p.param, p.constraint), ("run.reference", "finite"));
            assert_eq!(p.to_string(), "run.reference.value must be finite, got NaN");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn non_finite_controller_output_stops_the_run_naming_the_time() {
    let e = Engine::new(
        Plant::default(),
        FrictionModel::default(),
        EngineConfig::default(),
    )
    .unwrap();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut c =
            OpenLoop(move |m: &stiction_sim::Measurement| if m.k == 37 { bad } else { 0.2 });
        let err = e.run(&mut c, &Signal::Constant(0.0), 0.1).unwrap_err();
        assert_eq!(
            err,
            SimError::NonFinite {
                what: "controller output",
                time: 37.0 * 1e-3
            }
        );
        assert_eq!(
            err.to_string(),
            "non-finite controller output at t = 0.037 s"
        );
    }
}

#[test]
fn a_diverging_plant_state_is_an_error_not_a_recorded_nan() {
    // A huge but finite torque reference makes the state (or the measured speed) overflow.
    let e = Engine::new(
        Plant::default(),
        FrictionModel::None,
        EngineConfig::default(),
    )
    .unwrap();
    let mut c = OpenLoop(|m: &stiction_sim::Measurement| if m.k >= 3 { f64::MAX } else { 0.0 });
    match e.run(&mut c, &Signal::Constant(0.0), 0.1) {
        Err(SimError::NonFinite { time, what }) => {
            assert!((3e-3..=5e-3).contains(&time), "{what} at {time}")
        }
        other => panic!("expected a non-finite error, got {other:?}"),
    }
}

#[test]
fn run_duration_is_bounded_by_the_sample_count() {
    // n = ceil(duration / T) intervals, n + 1 samples; at most MAX_SAMPLES = 10^7 samples. Before the
    // bound, 1e300 s saturated the cast, `n + 1` overflowed (panic) or `with_capacity` aborted.
    let e = Engine::new(
        Plant::default(),
        FrictionModel::default(),
        EngineConfig::default(),
    )
    .unwrap();
    assert_eq!(stiction_sim::MAX_SAMPLES, 10_000_000);
    let mut c = OpenLoop(|_| 0.0);
    let t = EngineConfig::default().sample_time;
    for duration in [1e300, f64::MAX, 1e7 * t, 2e4] {
        match e.run(&mut c, &Signal::Constant(0.0), duration) {
            Err(SimError::Param(p)) => {
                assert_eq!(p.param, "run.duration");
                assert_eq!(p.value, duration);
                assert_eq!(
                    p.to_string(),
                    format!(
                        "run.duration must be <= (10^7 - 1) engine.sample_time (at most 10^7 \
                         samples), got {duration}"
                    )
                );
            }
            other => panic!("duration {duration}: {other:?}"),
        }
    }
    // A tiny sampling time reaches the bound with an ordinary duration (duration / T = inf or huge).
    let tiny = Engine::new(
        Plant::default(),
        FrictionModel::default(),
        EngineConfig {
            sample_time: 1e-300,
            ..EngineConfig::default()
        },
    )
    .unwrap();
    assert!(matches!(
        tiny.run(&mut c, &Signal::Constant(0.0), 1.0),
        Err(SimError::Param(p)) if p.param == "run.duration"
    ));
    // Ordinary runs are unaffected.
    let ok = e.run(&mut c, &Signal::Constant(0.0), 1000.0 * t).unwrap();
    assert_eq!(ok.len(), 1001);
}

#[test]
fn an_overflowing_reference_or_load_stops_the_run_naming_the_time() {
    // Valid (finite) signals whose value overflows: slope 1e308 per s exceeds f64::MAX = 1.797e308
    // after 1.797 s, first at the sample t = 1.798 s. Before the check the reference was recorded as
    // inf and the run returned Ok.
    let e = Engine::new(
        Plant::default(),
        FrictionModel::default(),
        EngineConfig::default(),
    )
    .unwrap();
    let ramp = Signal::Ramp {
        slope: 1e308,
        start: 0.0,
    };
    let first_inf = (1..3000)
        .map(|k| k as f64 * 1e-3)
        .find(|&t| !ramp.value(t).is_finite())
        .unwrap();
    assert!((first_inf - 1.798).abs() < 1e-9, "{first_inf}");
    let err = e.run(&mut OpenLoop(|_| 0.0), &ramp, 2.0).unwrap_err();
    assert_eq!(
        err,
        SimError::NonFinite {
            what: "reference",
            time: first_inf
        }
    );
    assert_eq!(
        err.to_string(),
        format!("non-finite reference at t = {first_inf} s")
    );
    // A load that overflows at t = 0: offset + amplitude sin(pi/2) = 2e308 (each part finite). Before
    // the check this surfaced as a non-finite "measurement" (the acceleration torque).
    let plant = Plant {
        load: Signal::Sine {
            amplitude: 1e308,
            frequency_hz: 1.0,
            phase: std::f64::consts::FRAC_PI_2,
            offset: 1e308,
        },
        ..Plant::default()
    };
    for friction in [FrictionModel::None, FrictionModel::default()] {
        let e = Engine::new(plant.clone(), friction, EngineConfig::default()).unwrap();
        let err = e
            .run(&mut OpenLoop(|_| 0.0), &Signal::Constant(0.0), 0.1)
            .unwrap_err();
        assert_eq!(
            err,
            SimError::NonFinite {
                what: "load torque",
                time: 0.0
            }
        );
    }
}

#[test]
fn a_dynamic_mode_state_without_lugre_is_an_error_not_a_panic() {
    // PlantState's fields are public: a caller can hand a static model a state in the LuGre mode.
    // Before, Hybrid::advance reached `expect("dynamic mode only with LuGre")` and panicked.
    let plant = Plant::default();
    for friction in [FrictionModel::default(), FrictionModel::None] {
        let mut h =
            stiction_sim::Hybrid::new(&plant, &friction, IntegratorConfig::default()).unwrap();
        let mut s = stiction_sim::PlantState {
            m1: 0.0,
            w: 0.0,
            a: 0.0,
            z: 0.0,
            mode: stiction_sim::FrictionMode::Dynamic,
        };
        match h.advance(&mut s, 0.1, 0.0, 1e-3) {
            Err(SimError::Param(p)) => {
                assert_eq!(p.param, "state.mode");
                assert_eq!(p.value, 3.0);
            }
            other => panic!("{other:?}"),
        }
    }
    // with LuGre the same state advances normally
    let lugre = FrictionModel::LuGre(LuGre::default());
    let mut h = stiction_sim::Hybrid::new(&plant, &lugre, IntegratorConfig::default()).unwrap();
    let mut s = h.initial_state(&InitialState::default(), 0.0);
    assert_eq!(s.mode, stiction_sim::FrictionMode::Dynamic);
    h.advance(&mut s, 0.1, 0.0, 1e-3).unwrap();
    assert!(s.m1 > 0.0);
}
