//! The arm's planar two-link kinematics.

/// Planar two-link kinematics of the arm (shoulder at the origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Link lengths, m.
    pub l1: f64,
    /// Second link, m.
    pub l2: f64,
    /// Height of the basket line, m.
    pub basket_z: f64,
}

impl Kinematics {
    /// Forward kinematics: end-effector `(x, z)` of joint angles `q` (rad; `q[0]`
    /// from the `x` axis, `q[1]` relative to the first link).
    pub fn fk(&self, q: [f64; 2]) -> (f64, f64) {
        (
            self.l1 * q[0].cos() + self.l2 * (q[0] + q[1]).cos(),
            self.l1 * q[0].sin() + self.l2 * (q[0] + q[1]).sin(),
        )
    }

    /// Elbow-up inverse kinematics of the basket-line point `(x, basket_z)`;
    /// `None` when it is out of reach.
    pub fn ik(&self, x: f64) -> Option<[f64; 2]> {
        let z = self.basket_z;
        let c = (x * x + z * z - self.l1 * self.l1 - self.l2 * self.l2) / (2.0 * self.l1 * self.l2);
        if !c.is_finite() || !(-1.0..=1.0).contains(&c) {
            return None;
        }
        // Elbow up: the elbow lies above the shoulder–hand line (q2 ≤ 0 for x > 0).
        let q2 = -c.acos();
        let q1 = z.atan2(x) - (self.l2 * q2.sin()).atan2(self.l1 + self.l2 * q2.cos());
        Some([q1, q2])
    }

    /// The reachable stretch `[x_min, x_max]` of the basket line in front of the
    /// shoulder.
    pub fn reach(&self) -> (f64, f64) {
        let z2 = self.basket_z * self.basket_z;
        let r_min = (self.l1 - self.l2).abs();
        let r_max = self.l1 + self.l2;
        (
            (r_min * r_min - z2).max(0.0).sqrt(),
            (r_max * r_max - z2).max(0.0).sqrt(),
        )
    }
}
