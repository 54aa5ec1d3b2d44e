//! One linear Kalman filter per plane axis (thesis sec. 4.1.2, appendix A.2).
//!
//! State `[position, velocity]`, transition `A` (4.3), measurement `H = [1 0]`
//! (4.7–4.9), process noise from a white acceleration of deviation σ_a (A.22, A.25),
//! measurement noise σ_z² (A.23, A.26), start `x̂₀ = 0`, `P₀ = L·I` (A.24, A.27).
//!
//! Choice: the control matrix of (4.4) is printed `B_y = [Δt², Δt]ᵀ`; we use
//! `[Δt²/2, Δt]ᵀ`, the exact discretisation of a constant acceleration and the same
//! noise gain from which A.25's `Q_y` is built. With the printed form the filter's
//! prediction would be `a·Δt²/2` (0.34 mm at 5°, 30 Hz) off every frame; the test
//! `time_update_is_exact_for_constant_acceleration` pins the choice.

use nalgebra::{Matrix2, Vector2};

/// A two-state (position, velocity) Kalman filter for one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisFilter {
    /// A posteriori estimate `x̂ = [p, v]`.
    pub x: Vector2<f64>,
    /// A posteriori error covariance `P`.
    pub p: Matrix2<f64>,
    sigma_a: f64,
    sigma_z: f64,
    l0: f64,
}

/// Transition matrix `A` (4.3).
pub fn transition(dt: f64) -> Matrix2<f64> {
    Matrix2::new(1.0, dt, 0.0, 1.0)
}

/// Control matrix `B` (4.4, with the `Δt²/2` of the module doc).
pub fn control(dt: f64) -> Vector2<f64> {
    Vector2::new(0.5 * dt * dt, dt)
}

/// Process noise covariance `Q` for a white acceleration of deviation `sigma_a`
/// (A.22, A.25).
pub fn process_noise(dt: f64, sigma_a: f64) -> Matrix2<f64> {
    let (d2, d3, d4) = (dt * dt, dt * dt * dt, dt * dt * dt * dt);
    Matrix2::new(d4 / 4.0, d3 / 2.0, d3 / 2.0, d2) * (sigma_a * sigma_a)
}

impl AxisFilter {
    /// A filter at its initial state `x̂₀ = 0`, `P₀ = L·I` (A.24, A.27).
    pub fn new(sigma_a: f64, sigma_z: f64, l0: f64) -> Self {
        Self {
            x: Vector2::zeros(),
            p: Matrix2::identity() * l0,
            sigma_a,
            sigma_z,
            l0,
        }
    }

    /// Back to the initial state (after a hit or when the ball leaves the plane).
    pub fn reset(&mut self) {
        self.x = Vector2::zeros();
        self.p = Matrix2::identity() * self.l0;
    }

    /// Time update (A.15, A.16) over `dt` with control input `u` (an acceleration).
    pub fn predict(&mut self, dt: f64, u: f64) {
        let a = transition(dt);
        self.x = a * self.x + control(dt) * u;
        self.p = a * self.p * a.transpose() + process_noise(dt, self.sigma_a);
    }

    /// Normalised innovation squared `ν²/S` of a position measurement `z` against the
    /// a priori estimate (after [`predict`](Self::predict)): `ν = z − p̂`,
    /// `S = P₀₀ + σ_z²`, the denominator of the gain (A.17). χ² with one degree of
    /// freedom while the motion model holds.
    pub fn innovation(&self, z: f64) -> f64 {
        let nu = z - self.x[0];
        nu * nu / (self.p[(0, 0)] + self.sigma_z * self.sigma_z)
    }

    /// Measurement update (A.17–A.19) with a position measurement `z`.
    pub fn update(&mut self, z: f64) {
        // H = [1 0] (4.9): H P Hᵀ = P₀₀, P Hᵀ = first column of P.
        let s = self.p[(0, 0)] + self.sigma_z * self.sigma_z;
        let k = Vector2::new(self.p[(0, 0)], self.p[(1, 0)]) / s; // (A.17)
        self.x += k * (z - self.x[0]); // (A.18)
        let i_kh = Matrix2::new(1.0 - k[0], 0.0, -k[1], 1.0);
        self.p = i_kh * self.p; // (A.19)
    }

    /// The estimate carried `tau` seconds ahead by the motion model, without changing
    /// the filter: `(position, velocity)`.
    pub fn ahead(&self, tau: f64, u: f64) -> (f64, f64) {
        let x = transition(tau) * self.x + control(tau) * u;
        (x[0], x[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_update_is_exact_for_constant_acceleration() {
        let mut f = AxisFilter::new(0.1, 0.01, 20.0);
        f.x = Vector2::new(0.5, 0.7);
        let a = -0.61;
        let dt = 1.0 / 30.0;
        for _ in 0..30 {
            f.predict(dt, a);
        }
        let t = 30.0 * dt;
        assert!((f.x[0] - (0.5 + 0.7 * t + 0.5 * a * t * t)).abs() < 1e-12);
        assert!((f.x[1] - (0.7 + a * t)).abs() < 1e-12);
    }

    #[test]
    fn converges_to_a_uniform_motion_from_noiseless_measurements() {
        let mut f = AxisFilter::new(0.15, 0.01, 20.0);
        let dt = 1.0 / 30.0;
        for k in 1..=60 {
            f.predict(dt, 0.0);
            f.update(0.1 + 0.3 * k as f64 * dt);
        }
        assert!((f.x[1] - 0.3).abs() < 1e-3, "v = {}", f.x[1]);
        assert!((f.x[0] - (0.1 + 0.3 * 2.0)).abs() < 1e-4);
        // The covariance stays symmetric and positive.
        assert!((f.p[(0, 1)] - f.p[(1, 0)]).abs() < 1e-12);
        assert!(f.p[(0, 0)] > 0.0 && f.p.determinant() > 0.0);
        // On its course a measurement is well inside the gate; 5 cm off it is not.
        f.predict(dt, 0.0);
        let on_course = 0.1 + 0.3 * 61.0 * dt;
        assert!(f.innovation(on_course) < 1e-3);
        assert!(f.innovation(on_course + 0.05) > 20.0);
        f.reset();
        assert_eq!(f.x, Vector2::zeros());
        assert_eq!(f.p, Matrix2::identity() * 20.0);
    }
}
