//! How each structure looks: a colour, a dash pattern and a marker, so that every structure is
//! told apart by any one of them (in colour, in grey scale, with a colour-vision deficiency).
//!
//! The palette is the project's own: the well-known colour-blind-safe sets (Okabe-Ito, Tol) have
//! fewer than ten entries usable on white, and pairs of equal lightness (Okabe-Ito's orange and
//! sky blue are both near CIELAB L* 70, its green and vermillion near 56), so they fail in grey
//! scale. These ten colours have lightnesses 5 L* apart, from 30 to 77, and stay at least 20
//! CIELAB units (Delta E 1976) apart under simulated protanopia, deuteranopia and tritanopia
//! (Machado, Oliveira and Fernandes 2009, severity 1, applied to linear sRGB); the tests check
//! the table below.
//!
//! | entry | colour | L* | nearest other entry, Delta E: normal / protan / deutan / tritan |
//! |---|---|---:|---|
//! | 0 | `#522E9E` violet | 30.0 | 30.2 / 25.1 / 30.0 / 23.9 |
//! | 1 | `#D77E65` salmon | 61.9 | 35.3 / 20.0 / 24.5 / 21.1 |
//! | 2 | `#10968C` teal | 55.9 | 38.1 / 21.9 / 20.1 / 20.5 |
//! | 3 | `#8E3652` wine | 36.0 | 37.0 / 27.9 / 20.8 / 22.6 |
//! | 4 | `#8A9FF3` periwinkle | 67.0 | 30.3 / 24.4 / 24.6 / 20.5 |
//! | 5 | `#9F7110` ochre | 50.9 | 35.3 / 20.3 / 24.7 / 21.8 |
//! | 6 | `#436B2D` moss | 41.1 | 38.1 / 20.0 / 21.0 / 25.7 |
//! | 7 | `#E798CA` pink | 72.0 | 32.4 / 22.9 / 20.1 / 21.1 |
//! | 8 | `#875BA3` purple | 46.0 | 30.2 / 25.1 / 24.6 / 23.9 |
//! | 9 | `#BCC643` lime | 77.0 | 40.7 / 31.7 / 25.3 / 33.2 |
//!
//! The order puts the most different colours first (the first structures of a scenario, A and
//! the first B, are the ones compared most). Beyond ten structures the colours repeat with
//! another dash pattern and marker.

use plotters::style::RGBColor;

/// The palette (see the table above).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0x52, 0x2E, 0x9E),
    RGBColor(0xD7, 0x7E, 0x65),
    RGBColor(0x10, 0x96, 0x8C),
    RGBColor(0x8E, 0x36, 0x52),
    RGBColor(0x8A, 0x9F, 0xF3),
    RGBColor(0x9F, 0x71, 0x10),
    RGBColor(0x43, 0x6B, 0x2D),
    RGBColor(0xE7, 0x98, 0xCA),
    RGBColor(0x87, 0x5B, 0xA3),
    RGBColor(0xBC, 0xC6, 0x43),
];

/// SVG dash patterns (px at a 2-px line), solid first.
pub const DASHES: [&str; 10] = [
    "",
    "8 3",
    "2 2.5",
    "10 3 2 3",
    "4 3",
    "12 3 2 3 2 3",
    "14 3 4 3",
    "6 2 1 2",
    "14 5",
    "3 2 8 2",
];

/// Marker shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// A filled circle.
    Circle,
    /// A filled square.
    Square,
    /// A triangle pointing up.
    TriangleUp,
    /// A diamond.
    Diamond,
    /// A triangle pointing down.
    TriangleDown,
    /// A plus.
    Plus,
    /// A cross (the plus turned by 45 degrees).
    Cross,
    /// A pentagon.
    Pentagon,
    /// A five-pointed star.
    Star,
    /// A hexagon.
    Hexagon,
}

/// Markers in the order of the palette.
pub const MARKERS: [Marker; 10] = [
    Marker::Circle,
    Marker::Square,
    Marker::TriangleUp,
    Marker::Diamond,
    Marker::TriangleDown,
    Marker::Plus,
    Marker::Cross,
    Marker::Pentagon,
    Marker::Star,
    Marker::Hexagon,
];

/// The look of one structure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Line and marker colour.
    pub colour: RGBColor,
    /// SVG dash pattern (empty: solid).
    pub dash: &'static str,
    /// Marker shape.
    pub marker: Marker,
    /// Line width (px).
    pub width: f64,
}

/// The look of structure `i` (colour, dash and marker; beyond ten the dash and marker shift
/// against the colour so that no two structures share all three).
pub fn look(i: usize) -> Look {
    let n = PALETTE.len();
    let shift = i / n;
    Look {
        colour: PALETTE[i % n],
        dash: DASHES[(i + shift) % n],
        marker: MARKERS[(i + 2 * shift) % n],
        width: 2.0,
    }
}

/// The reference: a wide light-grey band under the curves, unlike every structure's line.
pub const REFERENCE: Look = Look {
    colour: RGBColor(0xB0, 0xB0, 0xB0),
    dash: "",
    marker: Marker::Circle,
    width: 5.0,
};

/// A secondary signal in a panel (friction torque beside the torque reference, the continuous
/// step beside the exact one): thin, dark grey, dashed.
pub const SECONDARY: Look = Look {
    colour: RGBColor(0x55, 0x55, 0x55),
    dash: "4 2",
    marker: Marker::Circle,
    width: 1.2,
};

/// Context curves behind a small multiple's own: every other structure, faint.
pub const CONTEXT: Look = Look {
    colour: RGBColor(0xD0, 0xD0, 0xD0),
    dash: "",
    marker: Marker::Circle,
    width: 1.2,
};

/// `#RRGGBB`.
pub fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// The SVG path of a marker of radius `r` centred at the origin.
pub fn marker_path(m: Marker, r: f64) -> String {
    let poly = |pts: &[(f64, f64)]| {
        let mut s = String::new();
        for (i, (x, y)) in pts.iter().enumerate() {
            s.push_str(&format!(
                "{}{:.2},{:.2}",
                if i == 0 { "M" } else { "L" },
                x * r,
                y * r
            ));
        }
        s.push('Z');
        s
    };
    let regular = |n: usize, rot: f64, k: f64| -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let a = rot + std::f64::consts::TAU * i as f64 / n as f64;
                (k * a.sin(), -k * a.cos())
            })
            .collect()
    };
    match m {
        Marker::Circle => format!(
            "M{:.2},0A{r:.2},{r:.2} 0 1,0 {:.2},0A{r:.2},{r:.2} 0 1,0 {:.2},0Z",
            -r,
            r,
            -r,
            r = r
        ),
        Marker::Square => poly(&[(-0.85, -0.85), (0.85, -0.85), (0.85, 0.85), (-0.85, 0.85)]),
        Marker::TriangleUp => poly(&regular(3, 0.0, 1.15)),
        Marker::TriangleDown => poly(&regular(3, std::f64::consts::PI, 1.15)),
        Marker::Diamond => poly(&[(0.0, -1.2), (1.0, 0.0), (0.0, 1.2), (-1.0, 0.0)]),
        Marker::Plus | Marker::Cross => {
            let w = 0.38;
            let arm: Vec<(f64, f64)> = vec![
                (-w, -1.1),
                (w, -1.1),
                (w, -w),
                (1.1, -w),
                (1.1, w),
                (w, w),
                (w, 1.1),
                (-w, 1.1),
                (-w, w),
                (-1.1, w),
                (-1.1, -w),
                (-w, -w),
            ];
            if m == Marker::Plus {
                poly(&arm)
            } else {
                let c = std::f64::consts::FRAC_1_SQRT_2;
                let turned: Vec<(f64, f64)> = arm
                    .iter()
                    .map(|(x, y)| (c * (x - y), c * (x + y)))
                    .collect();
                poly(&turned)
            }
        }
        Marker::Pentagon => poly(&regular(5, 0.0, 1.05)),
        Marker::Star => {
            let outer = regular(5, 0.0, 1.3);
            let inner = regular(5, std::f64::consts::PI / 5.0, 0.55);
            let pts: Vec<(f64, f64)> = outer
                .iter()
                .zip(&inner)
                .flat_map(|(o, i)| [*o, *i])
                .collect();
            poly(&pts)
        }
        Marker::Hexagon => poly(&regular(6, 0.0, 1.0)),
    }
}

#[cfg(test)]
pub(crate) mod colour {
    //! sRGB to CIELAB and the simulated colour-vision deficiencies of the palette's tests.
    use plotters::style::RGBColor;

    fn linear(c: u8) -> f64 {
        let c = c as f64 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    }

    /// Machado, Oliveira and Fernandes (2009), severity 1.0, on linear sRGB.
    pub const PROTANOPIA: [[f64; 3]; 3] = [
        [0.152286, 1.052583, -0.204868],
        [0.114503, 0.786281, 0.099216],
        [-0.003882, -0.048116, 1.051998],
    ];
    /// As [`PROTANOPIA`].
    pub const DEUTERANOPIA: [[f64; 3]; 3] = [
        [0.367322, 0.860646, -0.227968],
        [0.280085, 0.672501, 0.047413],
        [-0.011820, 0.042940, 0.968881],
    ];
    /// As [`PROTANOPIA`].
    pub const TRITANOPIA: [[f64; 3]; 3] = [
        [1.255528, -0.076749, -0.178779],
        [-0.078411, 0.930809, 0.147602],
        [0.004733, 0.691367, 0.303900],
    ];
    /// Normal vision.
    pub const NORMAL: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    /// CIELAB (D65) of a colour as seen through `vision`.
    pub fn lab(c: RGBColor, vision: &[[f64; 3]; 3]) -> [f64; 3] {
        let l = [linear(c.0), linear(c.1), linear(c.2)];
        let v: Vec<f64> = vision
            .iter()
            .map(|row| (row[0] * l[0] + row[1] * l[1] + row[2] * l[2]).clamp(0.0, 1.0))
            .collect();
        let m = [
            [0.4124, 0.3576, 0.1805],
            [0.2126, 0.7152, 0.0722],
            [0.0193, 0.1192, 0.9505],
        ];
        let xyz: Vec<f64> = m
            .iter()
            .map(|r| r[0] * v[0] + r[1] * v[1] + r[2] * v[2])
            .collect();
        let white: Vec<f64> = m.iter().map(|r| r[0] + r[1] + r[2]).collect();
        let f = |t: f64| {
            let d: f64 = 6.0 / 29.0;
            if t > d.powi(3) {
                t.cbrt()
            } else {
                t / (3.0 * d * d) + 4.0 / 29.0
            }
        };
        let (fx, fy, fz) = (
            f(xyz[0] / white[0]),
            f(xyz[1] / white[1]),
            f(xyz[2] / white[2]),
        );
        [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
    }

    /// CIE 1976 colour difference.
    pub fn delta_e(a: [f64; 3], b: [f64; 3]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::colour::*;
    use super::*;

    /// The lightness column of the table, and distinct greys: every two entries at least 4.5 L*
    /// apart.
    #[test]
    fn the_palette_is_distinct_in_grey_scale() {
        let table = [30.0, 61.9, 55.9, 36.0, 67.0, 50.9, 41.1, 72.0, 46.0, 77.0];
        for (c, l) in PALETTE.iter().zip(table) {
            let got = lab(*c, &NORMAL)[0];
            assert!((got - l).abs() < 0.06, "{}: L* {got} vs {l}", hex(*c));
            // Visible on white.
            assert!(got <= 78.0);
        }
        for (i, a) in PALETTE.iter().enumerate() {
            for b in &PALETTE[i + 1..] {
                let d = (lab(*a, &NORMAL)[0] - lab(*b, &NORMAL)[0]).abs();
                assert!(d >= 4.5, "{} and {}: {d} L*", hex(*a), hex(*b));
            }
        }
        // The reference and secondary greys are not a structure's grey either.
        for g in [REFERENCE.colour, SECONDARY.colour] {
            assert!(PALETTE.iter().all(|c| c != &g));
        }
    }

    /// The Delta E columns of the table: every pair apart by at least 19.9 under each vision.
    #[test]
    fn the_palette_is_colour_blind_safe_per_its_table() {
        let table = [
            [30.2, 25.1, 30.0, 23.9],
            [35.3, 20.0, 24.5, 21.1],
            [38.1, 21.9, 20.1, 20.5],
            [37.0, 27.9, 20.8, 22.6],
            [30.3, 24.4, 24.6, 20.5],
            [35.3, 20.3, 24.7, 21.8],
            [38.1, 20.0, 21.0, 25.7],
            [32.4, 22.9, 20.1, 21.1],
            [30.2, 25.1, 24.6, 23.9],
            [40.7, 31.7, 25.3, 33.2],
        ];
        let visions = [NORMAL, PROTANOPIA, DEUTERANOPIA, TRITANOPIA];
        for (i, a) in PALETTE.iter().enumerate() {
            for (v, vision) in visions.iter().enumerate() {
                let nearest = PALETTE
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, b)| delta_e(lab(*a, vision), lab(*b, vision)))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    (nearest - table[i][v]).abs() < 0.06,
                    "{} vision {v}: {nearest} vs {}",
                    hex(*a),
                    table[i][v]
                );
                assert!(nearest >= 19.9, "{} vision {v}: {nearest}", hex(*a));
            }
        }
    }

    #[test]
    fn no_two_structures_look_the_same() {
        let looks: Vec<Look> = (0..30).map(look).collect();
        for (i, a) in looks.iter().enumerate() {
            for b in &looks[i + 1..] {
                assert!(a.colour != b.colour || a.dash != b.dash || a.marker != b.marker);
            }
        }
        // The first ten differ in every one of the three.
        for (i, a) in looks[..10].iter().enumerate() {
            for b in &looks[i + 1..10] {
                assert!(a.colour != b.colour && a.dash != b.dash && a.marker != b.marker);
            }
        }
    }
}
