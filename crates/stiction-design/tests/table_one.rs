//! Table I against hand-computed values, and the normalized polynomial against the target.

use stiction_design::{
    DampingOptimum, DesignError, FreeParameter, LoopMode, characteristic_polynomial, normalized,
    table_one,
};

const TM: f64 = 0.1;
const TB: f64 = 1.0;
// Default drive: T = 1 ms, Tei = 0.5 ms -> TS = T + Tei = 1.5 ms (structure A).
const TS: f64 = 1.5e-3;

fn close(a: f64, b: f64) -> bool {
    // Hand values are exact decimals; 1e-12 relative covers the round-off of a few products.
    (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
}

#[test]
fn speed_km_zero_golden() {
    let t = table_one(
        LoopMode::Speed,
        &DampingOptimum::SPEED,
        TM,
        TB,
        TS,
        FreeParameter::None,
    )
    .unwrap();
    // Te = TS/(D3 D2) = 1.5e-3/0.25 = 6e-3
    assert!(close(t.te, 6e-3), "{t:?}");
    // TI = D2 Te^2/TM = 0.5 * 36e-6 / 0.1 = 1.8e-4
    assert!(close(t.ti, 1.8e-4), "{t:?}");
    // Kw = Te/TI = 6e-3/1.8e-4 = 100/3
    assert!(close(t.kw, 100.0 / 3.0), "{t:?}");
    assert_eq!(t.km, 0.0);
    assert_eq!(t.ka, None);
}

#[test]
fn speed_golden_with_d3_unlike_d2() {
    // D2 = 0.5, D3 = 0.4: Te = TS/(D3 D2) = 1.5e-3/0.2 = 7.5e-3 (D2^2 would give 6e-3);
    // TI = D2 Te^2/TM = 0.5 * 56.25e-6 / 0.1 = 2.8125e-4; Kw = Te/TI = 80/3.
    let opt = DampingOptimum::try_new(0.5, 0.4, 0.5).unwrap();
    assert!(close(opt.ts_ratio(LoopMode::Speed), 0.2));
    let t = table_one(LoopMode::Speed, &opt, TM, TB, TS, FreeParameter::None).unwrap();
    assert!(close(t.te, 7.5e-3), "{t:?}");
    assert!(close(t.ti, 2.8125e-4), "{t:?}");
    assert!(close(t.kw, 80.0 / 3.0), "{t:?}");
}

#[test]
fn speed_with_km_golden() {
    let t = table_one(
        LoopMode::Speed,
        &DampingOptimum::SPEED,
        TM,
        TB,
        TS,
        FreeParameter::Km(1.0),
    )
    .unwrap();
    // Te = TS/(D3 D2 (1+Km)) = 1.5e-3/0.5 = 3e-3
    assert!(close(t.te, 3e-3), "{t:?}");
    // TI = D3 D2^2 Te^3/(TM TS) = 0.125 * 27e-9 / 1.5e-4 = 2.25e-5
    assert!(close(t.ti, 2.25e-5), "{t:?}");
    // Kw = Te/TI = 3e-3/2.25e-5 = 400/3
    assert!(close(t.kw, 400.0 / 3.0), "{t:?}");
    assert!(close(t.km, 1.0));
    // The same column given by Te: Km = TS/(D3 D2 Te) - 1 = 1.5e-3/(0.25*3e-3) - 1 = 1
    let u = table_one(
        LoopMode::Speed,
        &DampingOptimum::SPEED,
        TM,
        TB,
        TS,
        FreeParameter::Te(3e-3),
    )
    .unwrap();
    assert!(
        close(u.km, 1.0) && close(u.ti, t.ti) && close(u.kw, t.kw),
        "{u:?}"
    );
}

#[test]
fn position_km_zero_golden() {
    let t = table_one(
        LoopMode::Position,
        &DampingOptimum::POSITION,
        TM,
        TB,
        TS,
        FreeParameter::None,
    )
    .unwrap();
    // Te = TS/(D4 D3 D2) = 1.5e-3/(0.5*0.5*0.38) = 1.5e-3/0.095 = 0.0157894736842...
    assert!(close(t.te, 1.5e-3 / 0.095), "{t:?}");
    // TI = D3 D2^2 Te^2/TM = 0.5*0.1444*(2.25e-6/0.009025)/0.1 = 0.722 * 2.25e-6/0.009025
    //    = 80 * 2.25e-6 = 1.8e-4   (0.722/0.009025 = 80)
    assert!(close(t.ti, 1.8e-4), "{t:?}");
    // Kw = D2 Te/TI = 0.38*(1.5e-3/0.095)/1.8e-4 = 6e-3/1.8e-4 = 100/3
    assert!(close(t.kw, 100.0 / 3.0), "{t:?}");
    // Ka = TB/Te = 0.095/1.5e-3 = 63.333...
    assert!(close(t.ka.unwrap(), 0.095 / 1.5e-3), "{t:?}");
    assert_eq!(t.km, 0.0);
}

#[test]
fn position_with_km_golden() {
    let t = table_one(
        LoopMode::Position,
        &DampingOptimum::POSITION,
        TM,
        TB,
        TS,
        FreeParameter::Km(1.0),
    )
    .unwrap();
    // Te = TS/(D4 D3 D2 (1+Km)) = 1.5e-3/0.19
    assert!(close(t.te, 1.5e-3 / 0.19), "{t:?}");
    // TI = D4 D3^2 D2^3 Te^3/(TM TS) = 0.006859 * (3.375e-9/0.006859)/1.5e-4 = 2.25e-5
    assert!(close(t.ti, 2.25e-5), "{t:?}");
    // Kw = D2 Te/TI = 0.38*1.5e-3/0.19/2.25e-5 = 3e-3/2.25e-5 = 400/3
    assert!(close(t.kw, 400.0 / 3.0), "{t:?}");
    // Ka = TB/Te = 0.19/1.5e-3 = 126.666...
    assert!(close(t.ka.unwrap(), 0.19 / 1.5e-3), "{t:?}");
}

#[test]
fn normalized_polynomial_equals_target_all_four_cases() {
    let mut checked = 0;
    for (mode, opt) in [
        (LoopMode::Speed, DampingOptimum::SPEED),
        // D3 != D2 in speed mode: the TS rule's ratio is D3 D2, not D2^2.
        (
            LoopMode::Speed,
            DampingOptimum::try_new(0.45, 0.6, 0.5).unwrap(),
        ),
        (LoopMode::Position, DampingOptimum::POSITION),
        (
            LoopMode::Position,
            DampingOptimum::try_new(0.45, 0.55, 0.6).unwrap(),
        ),
    ] {
        for free in [
            FreeParameter::None,
            FreeParameter::Km(0.7),
            FreeParameter::Te(2e-3),
        ] {
            let t = table_one(mode, &opt, TM, TB, TS, free).unwrap();
            let order = if mode == LoopMode::Speed { 3 } else { 4 };
            let target = opt.polynomial(t.te, order);
            let got = normalized(&characteristic_polynomial(&t, TM, TB));
            assert_eq!(got.len(), target.len());
            for (i, (g, w)) in got.iter().zip(&target).enumerate() {
                // Coefficient i scales like Te^i: compare relative to the target coefficient.
                assert!(
                    (g - w).abs() <= 1e-12 * w.abs(),
                    "{mode:?} {free:?} a{i}: {g} vs {w}"
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 12);
}

#[test]
fn negative_km_is_rejected_naming_te() {
    // Te above the Km = 0 value (6 ms in speed mode) would need Km < 0.
    let e = table_one(
        LoopMode::Speed,
        &DampingOptimum::SPEED,
        TM,
        TB,
        TS,
        FreeParameter::Te(7e-3),
    )
    .unwrap_err();
    match e {
        DesignError::NegativeKm { te, km, te_max } => {
            assert_eq!(te, 7e-3);
            assert!(km < 0.0);
            assert!(close(te_max, 6e-3));
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("`te`") && e.to_string().contains("`km`"));
    let e = table_one(
        LoopMode::Position,
        &DampingOptimum::POSITION,
        TM,
        TB,
        TS,
        FreeParameter::Km(-0.1),
    )
    .unwrap_err();
    assert!(
        matches!(e, DesignError::OutOfRange { field: "km", .. }),
        "{e:?}"
    );
}

#[test]
fn bad_inputs_name_the_field() {
    let o = DampingOptimum::SPEED;
    let m = LoopMode::Speed;
    let f = FreeParameter::None;
    assert!(matches!(
        table_one(m, &o, 0.0, TB, TS, f),
        Err(DesignError::NotPositive { field: "tm", .. })
    ));
    assert!(matches!(
        table_one(m, &o, TM, -1.0, TS, f),
        Err(DesignError::NotPositive { field: "tb", .. })
    ));
    assert!(matches!(
        table_one(m, &o, TM, TB, f64::NAN, f),
        Err(DesignError::NonFinite { field: "ts", .. })
    ));
    assert!(matches!(
        table_one(m, &o, TM, TB, TS, FreeParameter::Te(f64::INFINITY)),
        Err(DesignError::NonFinite { field: "te", .. })
    ));
    assert!(matches!(
        DampingOptimum::try_new(0.5, 0.0, 0.5),
        Err(DesignError::NotPositive { field: "d3", .. })
    ));
    assert!(matches!(
        DampingOptimum::try_new(f64::NAN, 0.5, 0.5),
        Err(DesignError::NonFinite { field: "d2", .. })
    ));
}
