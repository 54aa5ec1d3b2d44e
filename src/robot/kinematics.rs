//! Forward and inverse kinematics of CoRA (thesis sec. 4.1.3): a 1-DoF trunk and a
//! 7-DoF arm — shoulder roll-pitch-roll, elbow, wrist roll-pitch-roll — all
//! rotational.
//!
//! **Forward kinematics** is the product of exponentials of the eight joints, each
//! a rotation about its axis through its position in the initial (stretched)
//! configuration, as the robot file gives them; it assumes nothing about the
//! structure.
//!
//! **Inverse kinematics** is the closed form of eqs. 4.13–4.19 (Pieper). It needs
//! CoRA's structure — every joint on one line along x in the initial configuration,
//! axes z, x, z, x, z, x, z, x — which [`Kinematics::new`] checks. Then joints 1–3
//! meet at the shoulder S (joint 2's position), joints 5–7 at the wrist W (joint
//! 6's), joint 4 sits at the elbow E, and the trunk turns S about the vertical
//! through joint 0.
//!
//! Frames and the choices the thesis leaves open:
//! - **Robot frame Σ_b**: origin under the trunk axis, z up, x along the stretched
//!   arm. The plane frame Σ_P (x along the hitting line, y up the slope, z the
//!   plane's normal, as in the plane world) sits at `plane.origin` turned by
//!   `R_p = R_z(yaw)·R_x(α)`.
//! - **Hand frame Σ_wst of (4.18)** has the axes of Σ_P: the azimuth φ_eef is the
//!   angle in the plane the plane world's `racket.phi_eef` means, and the elevation
//!   ϑ_eef = 0 of the task keeps the hand parallel to the plane, so the racket
//!   normal (the hand direction) stays parallel to the plane as sec. 4.1.3
//!   requires. With α = 0 this is the thesis's world frame.
//! - **Racket**: its centre is `racket.offset` from the grip point in the gripper
//!   frame (x along the hand, y along r_g of (4.19), z = x × y, pointing into the
//!   plane when ϑ = 0), and `racket.height` above the plane surface.
//! - **Redundancy**: β of (4.17) turns the elbow about the shoulder–wrist line from
//!   the direction R_x(φ_wst)·R_z(ϑ_wst)·ê_z; each of the three roll–pitch pairs
//!   has two solutions (θ, ϑ) and (θ + π, −ϑ): the one nearest the previous solution
//!   when there is one, else the one with the roll in [−π/2, π/2] (away from the ±π
//!   ends of the joints' ranges).

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// Number of joints (trunk + 7).
pub const JOINTS: usize = 8;

/// Joint angles θ₀…θ₇, rad.
pub type Joints = [f64; JOINTS];

/// One joint in the initial configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointGeom {
    /// A point on the axis, m (robot frame).
    pub position: Vector3<f64>,
    /// Unit axis.
    pub axis: Unit<Vector3<f64>>,
}

/// Position limits of one joint, rad, and the module that drives it (for messages).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointRange {
    /// Lower limit, rad.
    pub min: f64,
    /// Upper limit, rad.
    pub max: f64,
    /// Bus address of its module.
    pub module: u8,
}

/// Where the inclined plane is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanePose {
    /// Origin of Σ_P (centre of the hitting line, on the surface), m.
    pub origin: Vector3<f64>,
    /// Turn of Σ_P about the robot's z, rad.
    pub yaw: f64,
    /// Inclination α, rad.
    pub inclination: f64,
}

impl PlanePose {
    /// `R_p = R_z(yaw)·R_x(α)`: Σ_P → Σ_b.
    pub fn rotation(&self) -> Rotation3<f64> {
        rot_z(self.yaw) * rot_x(self.inclination)
    }
    /// A plane-frame point in the robot frame.
    pub fn to_robot(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.origin + self.rotation() * p
    }
    /// A robot-frame point in the plane frame.
    pub fn to_plane(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.rotation().inverse() * (p - self.origin)
    }
    /// The plane's normal in the robot frame, `R_x(α)·ê_z` of (4.19) turned by the yaw.
    pub fn normal(&self) -> Vector3<f64> {
        self.rotation() * Vector3::z()
    }
}

/// The racket as the robot holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RacketMount {
    /// Racket centre in the gripper frame, m.
    pub offset: Vector3<f64>,
    /// Height of the racket centre above the plane surface, m.
    pub height: f64,
}

/// The task-space pose of the racket in the plane frame (what the plane world's
/// motor ports command).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskPose {
    /// Racket centre x in Σ_P, m.
    pub x: f64,
    /// Racket centre y in Σ_P, m.
    pub y: f64,
    /// Azimuth of the racket normal in the plane, rad (π/2 faces up the slope).
    pub phi: f64,
}

/// Where forward kinematics puts the hand and the racket.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Gripper frame (columns: hand direction, r_g, their cross product) in Σ_b.
    pub rotation: Rotation3<f64>,
    /// Grip point, m (Σ_b).
    pub grip: Vector3<f64>,
    /// Wrist centre, m (Σ_b).
    pub wrist: Vector3<f64>,
    /// Elbow, m (Σ_b).
    pub elbow: Vector3<f64>,
    /// Shoulder, m (Σ_b).
    pub shoulder: Vector3<f64>,
    /// Racket centre, m (Σ_b).
    pub racket: Vector3<f64>,
}

/// Why the inverse kinematics refused a target.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// A target coordinate is NaN or infinite.
    #[error("target ({x}, {y}, {phi}) is not finite")]
    NotFinite {
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
        /// φ, rad.
        phi: f64,
    },
    /// A grip point or gripper frame with a NaN or infinite coordinate.
    #[error("the grip point or the hand's frame is not finite")]
    NotFiniteGrip,
    /// The wrist is farther from the shoulder than upper arm + forearm.
    #[error(
        "out of reach: the wrist would be {distance:.4} m from the shoulder, the arm reaches {reach:.4} m"
    )]
    OutOfReach {
        /// Shoulder–wrist distance needed, m.
        distance: f64,
        /// Longest possible, m.
        reach: f64,
    },
    /// The wrist is closer to the shoulder than the arm can fold.
    #[error(
        "too close: the wrist would be {distance:.4} m from the shoulder, the arm folds to {fold:.4} m at least"
    )]
    TooClose {
        /// Shoulder–wrist distance needed, m.
        distance: f64,
        /// Shortest possible, m.
        fold: f64,
    },
    /// A singular configuration (an angle is undefined there).
    #[error("singular configuration: {0}")]
    Singular(&'static str),
    /// A joint would leave its range.
    #[error(
        "joint {joint} (module {module}): {angle:.4} rad is outside its range [{min:.4}, {max:.4}] rad"
    )]
    Limit {
        /// Joint index 0..7.
        joint: usize,
        /// Its module.
        module: u8,
        /// The angle needed, rad.
        angle: f64,
        /// Lower limit, rad.
        min: f64,
        /// Upper limit, rad.
        max: f64,
    },
}

impl IkError {
    /// The joint a limit error names.
    pub fn joint(&self) -> Option<usize> {
        match self {
            Self::Limit { joint, .. } => Some(*joint),
            _ => None,
        }
    }
}

/// Rotation about x by `a` (right hand).
pub fn rot_x(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::x_axis(), a)
}
/// Rotation about y by `a` (right hand).
pub fn rot_y(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), a)
}
/// Rotation about z by `a` (right hand).
pub fn rot_z(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), a)
}

/// The lengths the closed form needs, read off the initial configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Structure {
    /// The trunk axis point at arm height.
    trunk: Vector3<f64>,
    /// Trunk axis → shoulder, m.
    l_sh: f64,
    /// ‖r_u‖, shoulder → elbow, m.
    l_u: f64,
    /// ‖r_f‖, elbow → wrist, m.
    l_f: f64,
    /// l_h, wrist → grip point, m.
    l_h: f64,
}

/// CoRA's kinematics with its limits, racket and plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    joints: [JointGeom; JOINTS],
    grip0: Vector3<f64>,
    s: Structure,
    /// Position limits per joint.
    pub ranges: [JointRange; JOINTS],
    /// The racket.
    pub racket: RacketMount,
    /// The plane.
    pub plane: PlanePose,
    /// Elbow angle β on the redundancy circle (4.17), rad.
    pub beta: f64,
    /// Hand elevation ϑ_eef (4.18), rad.
    pub elevation: f64,
}

/// The axes the closed form needs, joint by joint.
pub const CORA_AXES: [char; JOINTS] = ['z', 'x', 'z', 'x', 'z', 'x', 'z', 'x'];

/// Why a chain is not one the closed form solves.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("joint {joint}: {message}")]
pub struct StructureError {
    /// The joint (8 for the tool point).
    pub joint: usize,
    /// What is wrong.
    pub message: String,
}

impl Kinematics {
    /// Check the chain has CoRA's structure and build the solver.
    pub fn new(
        joints: [JointGeom; JOINTS],
        grip0: Vector3<f64>,
        ranges: [JointRange; JOINTS],
        racket: RacketMount,
        plane: PlanePose,
        beta: f64,
        elevation: f64,
    ) -> Result<Self, StructureError> {
        const TOL: f64 = 1e-9;
        let line = joints[1].position;
        for (i, j) in joints.iter().enumerate() {
            let want = match CORA_AXES[i] {
                'x' => Vector3::x(),
                _ => Vector3::z(),
            };
            if (j.axis.into_inner() - want).norm() > TOL {
                return Err(StructureError {
                    joint: i,
                    message: format!(
                        "the closed-form IK of sec. 4.1.3 needs axis {} here (axes z, x, z, x, z, x, z, x)",
                        CORA_AXES[i]
                    ),
                });
            }
        }
        for (i, p) in joints
            .iter()
            .map(|j| j.position)
            .chain(std::iter::once(grip0))
            .enumerate()
            .skip(1)
        {
            if (p.y - line.y).abs() > TOL || (p.z - line.z).abs() > TOL {
                return Err(StructureError {
                    joint: i,
                    message: format!(
                        "the arm must lie on one line along x in the initial configuration (y = {}, z = {} like joint 1)",
                        line.y, line.z
                    ),
                });
            }
        }
        let xs: Vec<f64> = joints
            .iter()
            .map(|j| j.position.x)
            .chain(std::iter::once(grip0.x))
            .collect();
        let t = joints[0].position;
        for (i, pair) in [(2, 0), (4, 2), (6, 4), (8, 6)].iter().enumerate() {
            if xs[pair.0] <= xs[pair.1] {
                return Err(StructureError {
                    joint: pair.0,
                    message: format!(
                        "{} must lie beyond joint {} along x (shoulder, elbow, wrist and grip point in order)",
                        [
                            "the shoulder (joint 2)",
                            "the elbow (joint 4)",
                            "the wrist (joint 6)",
                            "the grip point"
                        ][i],
                        pair.1
                    ),
                });
            }
        }
        let s = Structure {
            trunk: Vector3::new(t.x, t.y, line.z),
            l_sh: xs[2] - t.x,
            l_u: xs[4] - xs[2],
            l_f: xs[6] - xs[4],
            l_h: xs[8] - xs[6],
        };
        Ok(Self {
            joints,
            grip0,
            s,
            ranges,
            racket,
            plane,
            beta,
            elevation,
        })
    }

    /// Upper arm, forearm and hand lengths `(‖r_u‖, ‖r_f‖, l_h)`, m.
    pub fn lengths(&self) -> (f64, f64, f64) {
        (self.s.l_u, self.s.l_f, self.s.l_h)
    }

    /// Forward kinematics: product of exponentials over the eight joints.
    pub fn fk(&self, q: &Joints) -> Pose {
        let mut r = Rotation3::identity();
        let mut t = Vector3::zeros();
        let mut at = [Vector3::zeros(); JOINTS];
        for (i, (j, &a)) in self.joints.iter().zip(q).enumerate() {
            at[i] = r * j.position + t;
            // x ↦ R_i (x − p_i) + p_i, composed on the right.
            let ri = Rotation3::from_axis_angle(&j.axis, a);
            t += r * (j.position - ri * j.position);
            r *= ri;
        }
        let grip = r * self.grip0 + t;
        Pose {
            rotation: r,
            grip,
            wrist: at[6],
            elbow: at[4],
            shoulder: at[2],
            racket: grip + r * self.racket.offset,
        }
    }

    /// The racket pose in the plane frame, and its height above the surface, from
    /// joint angles: centre `(x, y)`, the azimuth of the racket normal projected on
    /// the plane, and `z`.
    pub fn task_pose(&self, q: &Joints) -> (TaskPose, f64) {
        let p = self.fk(q);
        let c = self.plane.to_plane(p.racket);
        let n = self.plane.rotation().inverse() * (p.rotation * Vector3::x());
        (
            TaskPose {
                x: c.x,
                y: c.y,
                phi: n.y.atan2(n.x),
            },
            c.z,
        )
    }

    /// The hand direction of (4.18) in Σ_b: `R_p · R_z(φ_eef) R_y(ϑ_eef) ê_x`
    /// (unit; times l_h it is r_h).
    pub fn hand_direction(&self, phi: f64) -> Vector3<f64> {
        self.plane.rotation() * rot_z(phi) * rot_y(self.elevation) * Vector3::x()
    }

    /// Inverse kinematics of eqs. 4.13–4.19 for a racket pose; `prev` picks, for
    /// each roll–pitch pair, the solution nearest the previous one (continuity along
    /// a movement). Every angle is checked against its joint's range.
    pub fn ik(&self, target: TaskPose, prev: Option<&Joints>) -> Result<Joints, IkError> {
        let TaskPose { x, y, phi } = target;
        if !(x.is_finite() && y.is_finite() && phi.is_finite()) {
            return Err(IkError::NotFinite { x, y, phi });
        }
        // (4.18): the hand vector r_h = R_z(φ) R_y(ϑ) ê_x l_h in Σ_wst (axes of Σ_P).
        let h = self.hand_direction(phi);
        // (4.19): r_g = r_h × (R_x(α) ê_z), the gripper axis parallel to the plane.
        let g = h.cross(&self.plane.normal());
        let gn = g.norm();
        if gn < 1e-9 {
            return Err(IkError::Singular(
                "the hand is perpendicular to the plane (elevation ±90°)",
            ));
        }
        let g = g / gn;
        let tool = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[h, g, h.cross(&g)]));
        // The racket centre on the plane, then the grip point r_grip.
        let centre = self.plane.to_robot(Vector3::new(x, y, self.racket.height));
        let grip = centre - tool * self.racket.offset;
        self.ik_grip(grip, tool, prev)
    }

    /// Inverse kinematics for a grip point and a gripper frame in Σ_b (columns:
    /// the hand direction r̂_h, the gripper axis r̂_g, their cross product) — what
    /// [`Kinematics::ik`] solves once it has placed the racket, and what the
    /// robot-only world (`--world cora`) commands directly: eqs. 4.14–4.19 from the
    /// wrist on. `prev` and the range checks as for [`Kinematics::ik`].
    pub fn ik_grip(
        &self,
        grip: Vector3<f64>,
        tool: Rotation3<f64>,
        prev: Option<&Joints>,
    ) -> Result<Joints, IkError> {
        if !(grip.iter().all(|v| v.is_finite()) && tool.matrix().iter().all(|v| v.is_finite())) {
            return Err(IkError::NotFiniteGrip);
        }
        let s = &self.s;
        let h = tool * Vector3::x();
        let g = tool * Vector3::y();
        // (4.14): r_wst = r_grip − r_h.
        let w = grip - h * s.l_h;
        // Fig. 4.12: the wrist position determines the trunk angle θ₀.
        let dw = w - s.trunk;
        if dw.x.hypot(dw.y) < 1e-6 {
            return Err(IkError::Singular("the wrist is on the trunk axis"));
        }
        let q0 = dw.y.atan2(dw.x);
        let turn = rot_z(q0);
        let shoulder = s.trunk + turn * Vector3::new(s.l_sh, 0.0, 0.0);
        // r_wst in the shoulder frame Σ_sh.
        let r = turn.inverse() * (w - shoulder);
        let d = r.norm();
        let (lu, lf) = (s.l_u, s.l_f);
        if d > lu + lf {
            return Err(IkError::OutOfReach {
                distance: d,
                reach: lu + lf,
            });
        }
        if d < (lu - lf).abs() || d < 1e-9 {
            return Err(IkError::TooClose {
                distance: d,
                fold: (lu - lf).abs(),
            });
        }
        let (centre_dist, radius) = redundancy_circle(lu, lf, d);
        // (4.16): r_m = (‖r_u‖² − ‖r_f‖² + ‖r_wst‖²) / (2‖r_wst‖²) · r_wst.
        let r_m = r * (centre_dist / d);
        // (4.17): r_u = (R_x(φ_wst) R_z(ϑ_wst) R_x(β) ê_z) R + r_m, with
        // r̂_wst = R_x(φ_wst) R_z(ϑ_wst) ê_x.
        let phi_w = r.z.atan2(r.y);
        let theta_w = r.y.hypot(r.z).atan2(r.x);
        let n = rot_x(phi_w) * rot_z(theta_w) * rot_x(self.beta) * Vector3::z();
        let elbow = n * radius + r_m;
        let u = elbow / lu;
        let f = (r - elbow) / lf;
        let pv = |i: usize| prev.map(|p| (p[i], p[i + 1]));
        // θ₁, θ₂ from r_u: û = R_x(θ₁) R_z(θ₂) ê_x.
        let (q1, q2) = roll_pitch(u, pv(1));
        let r_u = rot_x(q1) * rot_z(q2);
        // θ₃, θ₄ from r_f in the upper-arm frame.
        let (q3, q4) = roll_pitch(r_u.inverse() * f, pv(3));
        let r_f = r_u * rot_x(q3) * rot_z(q4);
        // θ₅, θ₆ from r_h in the forearm frame (4.18).
        let (q5, q6) = roll_pitch(r_f.inverse() * (turn.inverse() * h), pv(5));
        let r_h = r_f * rot_x(q5) * rot_z(q6);
        // θ₇ from r_g in the hand frame (4.19): R_x(θ₇) ê_y = r̂_g.
        let gl = r_h.inverse() * (turn.inverse() * g);
        let q7 = gl.z.atan2(gl.y);
        let mut q = [q0, q1, q2, q3, q4, q5, q6, q7];
        for (i, a) in q.iter_mut().enumerate() {
            *a = self.representative(i, *a, prev.map(|p| p[i]))?;
        }
        Ok(q)
    }

    /// `a` or `a ± 2π`: inside the joint's range, nearest `near` (else nearest 0).
    fn representative(&self, i: usize, a: f64, near: Option<f64>) -> Result<f64, IkError> {
        use std::f64::consts::TAU;
        let JointRange { min, max, module } = self.ranges[i];
        let reference = near.unwrap_or(0.0);
        let base = a + TAU * ((reference - a) / TAU).round();
        [base, base - TAU, base + TAU]
            .into_iter()
            .filter(|c| (min - 1e-12..=max + 1e-12).contains(c))
            .min_by(|p, q| (p - reference).abs().total_cmp(&(q - reference).abs()))
            .ok_or(IkError::Limit {
                joint: i,
                module,
                angle: wrap(a),
                min,
                max,
            })
    }

    /// The joint (if any) outside its range in `q`, as an error.
    pub fn check_ranges(&self, q: &Joints) -> Result<(), IkError> {
        for (i, (&a, r)) in q.iter().zip(&self.ranges).enumerate() {
            if !(r.min..=r.max).contains(&a) {
                return Err(IkError::Limit {
                    joint: i,
                    module: r.module,
                    angle: a,
                    min: r.min,
                    max: r.max,
                });
            }
        }
        Ok(())
    }
}

/// The redundancy circle of the elbow: the distance of its centre from the shoulder
/// along r_wst and its radius R, for upper arm `lu`, forearm `lf` and shoulder–wrist
/// distance `d`.
///
/// Eqs. 4.15–4.16 as printed divide by 2‖r_wst‖² inside the square root of (4.15),
/// which makes R = √(m² − (m²/m²)²) dimensionally inconsistent. The law of cosines
/// in the triangle shoulder–elbow–wrist gives the projection of r_u on r̂_wst as
///
/// ```text
/// a = (‖r_u‖² − ‖r_f‖² + ‖r_wst‖²) / (2 ‖r_wst‖),   R = √(‖r_u‖² − a²)   (4.15, corrected)
/// ```
///
/// (from ‖r_f‖² = ‖r_u‖² + ‖r_wst‖² − 2 ‖r_wst‖ a). The centre of the circle is
/// r_m = a · r̂_wst = (‖r_u‖² − ‖r_f‖² + ‖r_wst‖²) / (2 ‖r_wst‖²) · r_wst: (4.16) as
/// printed is right when r_wst there is the vector itself, not its direction.
pub fn redundancy_circle(lu: f64, lf: f64, d: f64) -> (f64, f64) {
    let a = (lu * lu - lf * lf + d * d) / (2.0 * d);
    (a, (lu * lu - a * a).max(0.0).sqrt())
}

/// A roll–pitch pair from a direction `v = R_x(θ) R_z(ϑ) ê_x`: `(θ, ϑ)` with
/// ϑ ∈ [0, π], or `(θ + π, −ϑ)`: whichever is nearer `prev`, else the one with
/// |θ| ≤ π/2.
fn roll_pitch(v: Vector3<f64>, prev: Option<(f64, f64)>) -> (f64, f64) {
    let pitch = v.y.hypot(v.z).atan2(v.x);
    let roll = v.z.atan2(v.y);
    let a = (roll, pitch);
    let b = (wrap(roll + std::f64::consts::PI), -pitch);
    match prev {
        // Rolls near 0 keep away from the ±π ends of the joints' ranges.
        None if roll.abs() > std::f64::consts::FRAC_PI_2 => b,
        None => a,
        Some((r0, p0)) => {
            let cost = |(r, p): (f64, f64)| {
                // Near ϑ = 0 the roll is undefined: only the pitch counts.
                let roll_w = p.abs().sin().min(1.0);
                roll_w * wrap(r - r0).abs() + wrap(p - p0).abs()
            };
            if cost(b) < cost(a) { b } else { a }
        }
    }
}

/// The gripper frame in Σ_b for a hand orientation given as angles, the
/// robot-only world's `hand.*` ports: the hand direction
/// `r̂_h = R_z(φ)·R_y(ϑ)·ê_x` (azimuth φ about the robot's z from its x; elevation
/// ϑ, positive downward, as in (4.18)), the gripper axis `r̂_g` the horizontal
/// `r̂_h × ê_z` of (4.19) (with α = 0) turned by `roll` about r̂_h, and their cross
/// product. The hand pointing straight up or down (ϑ = ±90°) leaves the roll
/// undefined: a [`IkError::Singular`].
pub fn hand_frame(phi: f64, theta: f64, roll: f64) -> Result<Rotation3<f64>, IkError> {
    if !(phi.is_finite() && theta.is_finite() && roll.is_finite()) {
        return Err(IkError::NotFiniteGrip);
    }
    let h = rot_z(phi) * rot_y(theta) * Vector3::x();
    let g0 = h.cross(&Vector3::z());
    if g0.norm() < 1e-6 {
        return Err(IkError::Singular(
            "the hand points straight up or down (elevation ±90°): its roll is undefined there",
        ));
    }
    let g = Rotation3::from_axis_angle(&Unit::new_normalize(h), roll) * g0.normalize();
    Ok(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        h,
        g,
        h.cross(&g),
    ])))
}

/// The angles `(φ, ϑ, roll)` of a gripper frame, the inverse of [`hand_frame`]
/// (roll NaN where the hand points straight up or down).
pub fn hand_angles(r: &Rotation3<f64>) -> (f64, f64, f64) {
    let h = r * Vector3::x();
    let g = r * Vector3::y();
    let phi = h.y.atan2(h.x);
    let theta = (-h.z).atan2(h.x.hypot(h.y));
    let g0 = h.cross(&Vector3::z());
    let roll = if g0.norm() < 1e-6 {
        f64::NAN
    } else {
        let g0 = g0.normalize();
        g0.cross(&g).dot(&h).atan2(g0.dot(&g))
    };
    (phi, theta, roll)
}

/// An angle in (−π, π].
pub fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = a - TAU * (a / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

#[cfg(test)]
mod tests;
