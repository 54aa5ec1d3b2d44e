use super::*;
use crate::robot::description::Robot;

pub(crate) fn cora() -> Kinematics {
    Robot::open("cora").expect("robots/cora.toml").kinematics
}

/// The hitting region of worlds/plane.toml (line minus the safety margins, from the
/// bottom edge to the hitting line) and the swing of the stroke rule.
fn grid() -> Vec<TaskPose> {
    let mut v = Vec::new();
    for ix in 0..=16 {
        for iy in 0..=6 {
            for ip in 0..=10 {
                v.push(TaskPose {
                    x: -0.38 + 0.76 * f64::from(ix) / 16.0,
                    y: -0.15 + 0.15 * f64::from(iy) / 6.0,
                    phi: (65.0 + 50.0 * f64::from(ip) / 10.0).to_radians(),
                });
            }
        }
    }
    v
}

#[test]
fn fk_of_ik_is_the_target_over_the_hitting_region() {
    let k = cora();
    let mut worst = 0.0f64;
    for t in grid() {
        let q = k.ik(t, None).unwrap_or_else(|e| panic!("{t:?}: {e}"));
        let (back, h) = k.task_pose(&q);
        let err = (back.x - t.x)
            .abs()
            .max((back.y - t.y).abs())
            .max(wrap(back.phi - t.phi).abs())
            .max((h - k.racket.height).abs());
        worst = worst.max(err);
        let p = k.fk(&q);
        // Elevation 0: the hand lies in the plane's directions; (4.19): the gripper
        // axis r_g is parallel to the plane, so the racket normal is too.
        let m = k.plane.normal();
        assert!((p.rotation * Vector3::x()).dot(&m).abs() < 1e-9);
        assert!((p.rotation * Vector3::y()).dot(&m).abs() < 1e-9);
        // Segment lengths hold.
        let (lu, lf, lh) = k.lengths();
        assert!(((p.elbow - p.shoulder).norm() - lu).abs() < 1e-9);
        assert!(((p.wrist - p.elbow).norm() - lf).abs() < 1e-9);
        assert!(((p.grip - p.wrist).norm() - lh).abs() < 1e-9);
    }
    assert!(worst < 1e-9, "worst FK(IK(p)) − p = {worst:e}");
    eprintln!(
        "FK(IK(p)) = p over {} poses, worst {worst:.1e}",
        grid().len()
    );
}

#[test]
fn the_corrected_circle_of_4_15_puts_the_elbow_on_both_spheres() {
    let (lu, lf) = (0.325, 0.31);
    for d in [0.05, 0.2, 0.4, 0.55, 0.63] {
        let (a, r) = redundancy_circle(lu, lf, d);
        // Any elbow on the circle: distance lu from the shoulder, lf from the wrist.
        for k in 0..12 {
            let b = f64::from(k) * std::f64::consts::TAU / 12.0;
            let e = Vector3::new(a, r * b.cos(), r * b.sin());
            let w = Vector3::new(d, 0.0, 0.0);
            assert!((e.norm() - lu).abs() < 1e-12, "d {d}");
            assert!(((w - e).norm() - lf).abs() < 1e-12, "d {d}");
        }
        // The form as printed (‖r_wst‖² in the denominator of 4.15) misses both.
        let printed = (lu * lu - lf * lf + d * d) / (2.0 * d * d);
        let r_printed = (lu * lu - printed * printed).max(0.0).sqrt();
        let e = Vector3::new(a, r_printed, 0.0);
        assert!((e.norm() - lu).abs() > 1e-3 || d > 0.62, "d {d}");
    }
}

#[test]
fn the_elbow_sits_at_beta_on_its_circle() {
    let mut k = cora();
    let t = TaskPose {
        x: 0.1,
        y: -0.08,
        phi: 95f64.to_radians(),
    };
    let q = k.ik(t, None).unwrap();
    let e1 = k.fk(&q).elbow;
    k.beta = 80f64.to_radians();
    let q2 = k.ik(t, None).unwrap();
    let p2 = k.fk(&q2);
    // Same wrist, another elbow; the racket does not move.
    assert!((k.fk(&q).wrist - p2.wrist).norm() < 1e-9);
    assert!((e1 - p2.elbow).norm() > 0.02);
    let (b, _) = k.task_pose(&q2);
    assert!((b.x - t.x).abs() < 1e-9 && (b.y - t.y).abs() < 1e-9);
}

#[test]
fn a_target_beyond_a_limit_is_refused_naming_the_joint() {
    let mut k = cora();
    let t = TaskPose {
        x: 0.2,
        y: -0.1,
        phi: 100f64.to_radians(),
    };
    let q = k.ik(t, None).unwrap();
    k.check_ranges(&q).unwrap();
    // Narrow the elbow's range around 0: the solution needs more.
    k.ranges[4].min = -0.5;
    k.ranges[4].max = 0.5;
    let e = k.ik(t, None).unwrap_err();
    assert_eq!(e.joint(), Some(4), "{e}");
    assert!(e.to_string().starts_with("joint 4 (module 15):"), "{e}");
    // And out of reach is its own error.
    let far = TaskPose {
        x: 0.0,
        y: 0.9,
        phi: 90f64.to_radians(),
    };
    assert!(matches!(
        cora().ik(far, None),
        Err(IkError::OutOfReach { .. })
    ));
    let nan = TaskPose {
        x: f64::NAN,
        y: 0.0,
        phi: 0.0,
    };
    assert!(matches!(
        cora().ik(nan, None),
        Err(IkError::NotFinite { .. })
    ));
}

/// Task-space motions like the plane world's racket: along the base line, out to
/// the hitting line and back, and the φ swing of a hit, at 50 Hz at the racket's
/// speed limits (1.5 m/s, 360°/s).
pub(crate) fn hitting_motions() -> Vec<Vec<TaskPose>> {
    let dt = 0.02;
    let mut paths = Vec::new();
    let seg = |a: TaskPose, b: TaskPose| {
        let d = (b.x - a.x).hypot(b.y - a.y);
        let n = ((d / (1.5 * dt)).max((b.phi - a.phi).abs() / (std::f64::consts::TAU * dt)))
            .ceil()
            .max(1.0) as usize;
        (0..=n)
            .map(|i| {
                let s = i as f64 / n as f64;
                TaskPose {
                    x: a.x + s * (b.x - a.x),
                    y: a.y + s * (b.y - a.y),
                    phi: a.phi + s * (b.phi - a.phi),
                }
            })
            .collect::<Vec<_>>()
    };
    let p = |x: f64, y: f64, deg: f64| TaskPose {
        x,
        y,
        phi: deg.to_radians(),
    };
    paths.push(seg(p(-0.38, -0.08, 95.0), p(0.38, -0.08, 95.0)));
    for x in [-0.3, 0.0, 0.25, 0.38] {
        let mut v = seg(p(0.0, -0.08, 95.0), p(x, 0.0, 95.0));
        v.extend(seg(p(x, 0.0, 95.0), p(x, 0.0, 75.0)));
        v.extend(seg(p(x, 0.0, 75.0), p(x, 0.0, 112.0)));
        v.extend(seg(p(x, 0.0, 112.0), p(0.0, -0.08, 95.0)));
        paths.push(v);
    }
    // A sinusoidal sweep over the whole region.
    paths.push(
        (0..500)
            .map(|i| {
                let t = f64::from(i) * dt;
                p(
                    0.36 * (0.9 * t).sin(),
                    -0.075 + 0.07 * (1.7 * t).sin(),
                    90.0 + 22.0 * (2.3 * t).sin(),
                )
            })
            .collect(),
    );
    paths
}

/// The largest joint step along `path`, solving with the previous solution, and
/// the same on the path sampled `refine` times finer.
fn max_steps(k: &Kinematics, path: &[TaskPose], refine: usize) -> [f64; JOINTS] {
    let mut fine = vec![path[0]];
    for w in path.windows(2) {
        for j in 1..=refine {
            let s = j as f64 / refine as f64;
            fine.push(TaskPose {
                x: w[0].x + s * (w[1].x - w[0].x),
                y: w[0].y + s * (w[1].y - w[0].y),
                phi: w[0].phi + s * (w[1].phi - w[0].phi),
            });
        }
    }
    let mut max = [0.0f64; JOINTS];
    let mut prev: Option<Joints> = None;
    for t in fine {
        let q = k
            .ik(t, prev.as_ref())
            .unwrap_or_else(|e| panic!("{t:?}: {e}"));
        if let Some(p) = prev {
            for i in 0..JOINTS {
                max[i] = max[i].max((q[i] - p[i]).abs());
            }
        }
        // Without the previous solution the same branch comes out (no flip that
        // only the continuity rule hides).
        let fresh = k.ik(t, None).unwrap();
        for i in 0..JOINTS {
            assert!(
                (fresh[i] - q[i]).abs() < 1e-6,
                "joint {i}: branch differs at {t:?}"
            );
        }
        prev = Some(q);
    }
    max
}

#[test]
fn joint_solutions_are_continuous_along_hitting_motions() {
    let k = cora();
    let mut max_rate = [0.0f64; JOINTS];
    for path in hitting_motions() {
        // Continuous: sampled 4× finer, the largest joint step shrinks about 4×; a
        // jump (branch flip, 2π wrap) would not shrink at all.
        let coarse = max_steps(&k, &path, 1);
        let fine = max_steps(&k, &path, 4);
        for i in 0..JOINTS {
            assert!(coarse[i] < 0.3, "joint {i} steps {} rad", coarse[i]);
            assert!(
                fine[i] <= 0.4 * coarse[i] + 1e-4,
                "joint {i}: step {} rad at 4× finer sampling vs {} rad",
                fine[i],
                coarse[i]
            );
            max_rate[i] = max_rate[i].max(coarse[i] / 0.02);
        }
    }
    eprintln!(
        "largest joint rates along the hitting motions (rad/s): {:?}",
        max_rate.map(|r| (r * 100.0).round() / 100.0)
    );
}

/// The robot-only world's IK (grip point and hand angles in Σ_b): FK returns the
/// grip point and the hand angles over a grid in front of the robot, and the
/// angles of a gripper frame invert [`hand_frame`].
#[test]
fn fk_of_ik_grip_is_the_grip_pose_in_front_of_the_robot() {
    let k = cora();
    let (mut n, mut worst, mut worst_angle) = (0, 0.0f64, 0.0f64);
    let mut refused = Vec::new();
    for x in [0.45, 0.6, 0.75, 0.9] {
        for y in [-0.3, -0.15, 0.0, 0.15, 0.3] {
            for z in [0.15, 0.3, 0.45] {
                for (phi, theta, roll) in [(0.0, 0.5, 0.0), (-0.3, 0.8, 0.2), (0.3, 0.2, -0.4)] {
                    let tool = hand_frame(phi, theta, roll).unwrap();
                    let grip = Vector3::new(x, y, z);
                    match k.ik_grip(grip, tool, None) {
                        Ok(q) => {
                            let p = k.fk(&q);
                            worst = worst.max((p.grip - grip).norm());
                            let (a, b, c) = hand_angles(&p.rotation);
                            worst_angle = worst_angle
                                .max(wrap(a - phi).abs())
                                .max((b - theta).abs())
                                .max(wrap(c - roll).abs());
                            n += 1;
                        }
                        Err(e) => refused.push(format!("({x}, {y}, {z}): {e}")),
                    }
                }
            }
        }
    }
    println!("{n} grip poses, worst {worst:.2e} m, {worst_angle:.2e} rad; refused {refused:?}");
    assert!(n >= 150, "{n} reached; refused {refused:?}");
    assert!(
        worst < 1e-9 && worst_angle < 1e-9,
        "{worst} m, {worst_angle} rad"
    );
    // Out of reach and singular hands are errors, not panics.
    let tool = hand_frame(0.0, 0.5, 0.0).unwrap();
    assert!(matches!(
        k.ik_grip(Vector3::new(3.0, 0.0, 0.4), tool, None),
        Err(IkError::OutOfReach { .. })
    ));
    assert!(matches!(
        k.ik_grip(Vector3::new(f64::NAN, 0.0, 0.4), tool, None),
        Err(IkError::NotFiniteGrip)
    ));
    assert!(matches!(
        hand_frame(0.0, std::f64::consts::FRAC_PI_2, 0.0),
        Err(IkError::Singular(_))
    ));
}
