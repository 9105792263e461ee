//! The drive (plant constants) and its exact zero-order-hold discretization.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::error::{DesignError, positive};

/// Plant constants of MODEL.md, all in seconds (normalized per-unit quantities).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    /// Mechanical time constant `TM` (s): `TM dw/dt = m1 - mf - m2`.
    pub tm: f64,
    /// Base time of position `TB` (s): `TB da/dt = w`.
    pub tb: f64,
    /// Equivalent lag of the closed current loop `Tei` (s, > 0).
    pub tei: f64,
    /// Sampling time of the controller `T` (s).
    pub sample_time: f64,
}

impl Default for Drive {
    /// The project's default drive: `TM = 0.1 s`, `TB = 1 s`, `Tei = 0.5 ms`, `T = 1 ms`.
    fn default() -> Self {
        Self {
            tm: 0.1,
            tb: 1.0,
            tei: 0.5e-3,
            sample_time: 1e-3,
        }
    }
}

impl Drive {
    /// Validated drive: every time constant finite and > 0.
    pub fn try_new(tm: f64, tb: f64, tei: f64, sample_time: f64) -> Result<Self, DesignError> {
        let d = Self {
            tm,
            tb,
            tei,
            sample_time,
        };
        d.validate()?;
        Ok(d)
    }

    /// Checks every field (for a `Drive` built with a struct literal).
    pub fn validate(&self) -> Result<(), DesignError> {
        positive("tm", self.tm)?;
        positive("tb", self.tb)?;
        positive("tei", self.tei)?;
        positive("sample_time", self.sample_time)?;
        Ok(())
    }

    /// Continuous state matrices, state `x = (m1, w, a)`, input `(m1R, m2)`.
    pub fn continuous(&self) -> (Matrix3<f64>, SMatrix<f64, 3, 2>) {
        let a = Matrix3::new(
            -1.0 / self.tei,
            0.0,
            0.0,
            1.0 / self.tm,
            0.0,
            0.0,
            0.0,
            1.0 / self.tb,
            0.0,
        );
        let b = SMatrix::<f64, 3, 2>::new(1.0 / self.tei, 0.0, 0.0, -1.0 / self.tm, 0.0, 0.0);
        (a, b)
    }

    /// Exact ZOH discretization over one sampling interval `T`.
    pub fn zoh(&self) -> ZohPlant {
        self.zoh_over(self.sample_time)
    }

    /// Exact ZOH discretization over an interval `h` (both inputs held constant), by the matrix
    /// exponential of the augmented matrix `[[A, B], [0, 0]] h`.
    pub fn zoh_over(&self, h: f64) -> ZohPlant {
        let (a, b) = self.continuous();
        let mut m = SMatrix::<f64, 5, 5>::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(a * h));
        m.fixed_view_mut::<3, 2>(0, 3).copy_from(&(b * h));
        let e = crate::linalg::expm(&m);
        ZohPlant {
            phi: e.fixed_view::<3, 3>(0, 0).into_owned(),
            gamma_torque: e.fixed_view::<3, 1>(0, 3).into_owned(),
            gamma_load: e.fixed_view::<3, 1>(0, 4).into_owned(),
        }
    }
}

/// `x[k+1] = phi x[k] + gamma_torque m1R[k] + gamma_load m2[k]`, state `x = (m1, w, a)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ZohPlant {
    /// State transition over one interval.
    pub phi: Matrix3<f64>,
    /// Input vector of the held torque reference `m1R`.
    pub gamma_torque: Vector3<f64>,
    /// Input vector of the held load torque `m2` (a step load at a sample instant is exact).
    pub gamma_load: Vector3<f64>,
}

/// Index of the motor torque `m1` in the plant state.
pub const M1: usize = 0;
/// Index of the speed `w` in the plant state.
pub const W: usize = 1;
/// Index of the position `a` in the plant state.
pub const A: usize = 2;
