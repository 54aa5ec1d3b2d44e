//! Timing dynamics of a timed movement (thesis sec. 3.1–3.2).
//!
//! A pair of timing variables `(x, y)` switches between a postural regime (a fixed
//! point at `x_post`) and a Hopf oscillator whose half cycle carries `x` from
//! `x_init` to `x_target` (eqs. 3.1, 3.2). The gates `c_post` and `c_hopf` are the
//! outputs of the 'fix' and 'move' intention nodes; `c_up` (the 'update' intention
//! node) drives the initial-state update of eq. 3.8. The movement time is kept
//! either by re-setting the oscillator frequency on-line (eq. 3.3) or by coupling
//! the oscillator to its analytic solution (eqs. 3.4–3.6).
//!
//! Choices where the thesis is silent, each tested below:
//! - **Time scale.** `ω = π τ / T_hcycle`, so a half cycle lasts `T_hcycle` seconds
//!   whatever `τ` is (the thesis uses `τ = 1 s`, where this is its `ω = π / T_hcycle`).
//! - **Guard of eq. 3.3.** While the oscillator runs and `d(t) = |x_target − x|`
//!   falls below `arrive`, or `x` crosses the target, the Hopf term is switched off
//!   ("arrived", `x` holds) until `c_hopf` drops below ½. It is checked on every
//!   sub-step, not once per plan step: near the end of a movement eq. 3.3 can make
//!   `ω` large enough (up to `π / min_half_cycle`) to step over the target between
//!   two plan steps, which left Fig. 3.5's decelerated run 0.009 short (now 0.0002).
//!   Arrival counts only once the oscillator has turned a quarter cycle: when a
//!   movement starts, the target readout may still hold the last target, on which
//!   the effector sits. `T_hcycle` is never computed from `d < arrive`, so the
//!   rule never divides by zero. A non-positive or non-finite `b_tim` keeps the
//!   last frequency — except without the guard (below), where a `b_tim` that has
//!   run out (≤ 0) while the rule is in force and the oscillator turns stops it
//!   turning (ω = 0: the landing time has come, x holds on its cycle until 'move'
//!   ends). `T_hcycle` is bounded below by `min_half_cycle`.
//!   The guard is a timing key (`arrival_guard`, default on): switched off, the
//!   oscillation runs until `c_hopf` falls, i.e. until the 'move' CoS ends the
//!   movement (sec. 3.2.1); under eq. 3.3 the oscillator slows by itself near the
//!   target (`T_hcycle` grows as `d(t)` shrinks faster than `b_tim`).
//! - **Analytic solution (3.4, 3.5)** is taken relative to `x_init`,
//!   `x' = x_init + r (1 − cos φ)`, `y' = −r sin φ`, with the phase `φ` integrated
//!   as `φ̇ = ω/τ` from the moment `c_hopf` rises above ½ (the thesis's timer).
//! - **Coupling strength** `c_w = 3 /s` (the thesis gives none): the coupling
//!   term of eq. 3.6 answers an instantaneous target move `Δx'` with a velocity
//!   jump of about `c_w Δx'`. With `c_w = 10` the 2 → 3 move of Fig. 3.6 peaks at
//!   ẋ ≈ 7.9 /s, five times the unperturbed 0 → 3 peak (1.57 /s); with `c_w = 3`
//!   it peaks at 3.2 /s and still arrives within 10⁻³ of the target at `MT`
//!   (tested in `tests/it/timing.rs`). `c_w` is a rate: scale it with `1 / MT` for
//!   movements much shorter than a few seconds.
//! - **Length scale.** With `λ = r²` (eq. 3.2) the radial stiffness of the cycle,
//!   `2 r²`, depends on the length unit: the thesis's figures move by 2–3 units
//!   (stiffness 2–4.5 /s), a catch in metres by 0.2 m (0.02 /s), so a target
//!   moved during the catch no longer grows the amplitude and the basket ends
//!   short (2 cm in the `deviate` scenario). `length_scale` evaluates eq. 3.2 in a
//!   chosen unit ([`hopf_in`]): the cycle is unchanged, the stiffness becomes
//!   `2 (r/L)²`. The default 1 is the thesis's form; `tests/it/catching_with_timing.rs`
//!   uses 0.05 m for the catching movements.
//! - **Sub-steps.** One plan step of `dt` is integrated as `substeps` Euler steps:
//!   at `dt = 0.02 s` a fast catch (`ω ≈ 10 rad/s`) inflates the cycle radius by
//!   about 2 % per single Euler step.

use crate::plan::TimingReads;
pub use crate::plan::{TimeRule, TimingParams};

/// The values a timing system reads each step (from nodes, readouts and ports).
pub type TimingInputs = TimingReads<f64>;

/// State of one timing system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingState {
    /// Timing variable `x` (the effector command).
    pub x: f64,
    /// Auxiliary oscillator variable `y`.
    pub y: f64,
    /// Initial state `x_init` of the current movement (eq. 3.8).
    pub x_init: f64,
    /// Current intrinsic frequency ω, rad/s (at τ = 1).
    pub omega: f64,
    /// Current half-cycle time `T_hcycle`, s.
    pub half_cycle: f64,
    /// Phase of the analytic solution since the oscillation started, rad.
    pub phase: f64,
    /// Whether the oscillation is running (`c_hopf > ½`).
    pub oscillating: bool,
    /// Whether the target was reached during this oscillation (guard latched).
    pub arrived: bool,
    /// Whether the oscillator has turned a quarter cycle (half the movement) since
    /// the oscillation started: only then can it arrive. At the start of a movement
    /// the target readout may still hold the last target, which `x` sits on or
    /// crosses.
    pub departed: bool,
}

impl TimingState {
    /// At rest at `x0`: `y = 0`, `x_init = x0`.
    pub fn at_rest(x0: f64) -> Self {
        Self {
            x: x0,
            y: 0.0,
            x_init: x0,
            omega: 0.0,
            half_cycle: f64::NAN,
            phase: 0.0,
            oscillating: false,
            arrived: false,
            departed: false,
        }
    }

    /// Radius `r = (x_target − x_init) / 2` of eq. 3.2 for a given target.
    pub fn radius(&self, target: f64) -> f64 {
        (target - self.x_init) / 2.0
    }
}

/// Hopf term `H(x, y)` of eq. 3.2 with `λ = r²`, in the shifted coordinate
/// `X = x − r − x_init`.
pub fn hopf(x: f64, y: f64, x_init: f64, r: f64, omega: f64) -> (f64, f64) {
    let lambda = r * r;
    let xs = x - r - x_init;
    let rho2 = xs * xs + y * y;
    (
        lambda * xs - omega * y - rho2 * xs,
        omega * xs + lambda * y - rho2 * y,
    )
}

/// Eq. 3.2 evaluated in length unit `len`: `len · H(x/len, y/len)` with the
/// radius `r/len`, so the cycle is the same but its radial stiffness is
/// `2 (r/len)²` (the thesis's form for `len = 1`).
pub fn hopf_in(len: f64, x: f64, y: f64, x_init: f64, r: f64, omega: f64) -> (f64, f64) {
    let (hx, hy) = hopf(x / len, y / len, x_init / len, r / len, omega);
    (len * hx, len * hy)
}

/// Half-cycle time by the frequency rule, eq. 3.3: `T = 2 |r| b_tim / d`.
/// `None` when it cannot be computed (`d` below `arrive`, `b_tim` not positive or
/// not finite): the caller keeps the last value.
pub fn frequency_rule(r: f64, time_to_impact: f64, distance: f64, arrive: f64) -> Option<f64> {
    if distance.is_nan()
        || distance < arrive
        || time_to_impact.is_nan()
        || time_to_impact <= 0.0
        || !time_to_impact.is_finite()
    {
        return None;
    }
    let t = 2.0 * r.abs() * time_to_impact / distance;
    t.is_finite().then_some(t)
}

/// Eq. 4.21 kept to its aim along the cycle: the half-cycle time that carries the
/// oscillator from its phase `p` (read off `(x, y)`: `x = x_init + r (1 − cos p)`,
/// `y = −r sin p`, eqs. 3.4–3.5) to the phase `p*` at which `x` passes `pass`,
/// just as `b_tim` runs out: `T = π b_tim / (p* − p)`.
///
/// (choice) Eq. 4.21, `T = 2 r b_tim / d(t)` with `d(t) = |φ_des − φ|`, is this rule
/// at the swing's start for φ_des at mid-swing or at its end (`p = 0`,
/// `p* = π/2` or `π`), and close to it between. Evaluated as written on every step,
/// it lengthens the half cycle as φ nears φ_des (`d` shrinks with the speed, `2r`
/// does not), and the swing slows before the hit: over 100 sequences at 5° the
/// hits came at a median 37 % of their swing's peak turn rate, where Fig. 4.19
/// shows them at the peak. This form keeps the sinusoid and its speed.
/// `None` (keep the last frequency) when `b_tim` is not positive and finite, the
/// radius is zero, or `x` is at or past `pass`.
pub fn passing_rule(
    x: f64,
    y: f64,
    x_init: f64,
    r: f64,
    pass: f64,
    time_to_impact: f64,
) -> Option<f64> {
    if !(time_to_impact.is_finite() && time_to_impact > 0.0 && r.is_finite() && r != 0.0) {
        return None;
    }
    let u = ((pass - x_init) / r).clamp(0.0, 2.0);
    let p_star = (1.0 - u).acos();
    let p = (-y / r).atan2(1.0 - (x - x_init) / r);
    let left = p_star - p;
    if left.is_nan() || left <= 1e-3 {
        return None;
    }
    let t = std::f64::consts::PI * time_to_impact / left;
    t.is_finite().then_some(t)
}

/// Advance one plan step of length `dt` (eqs. 3.1–3.6, 3.8).
///
/// `noise` holds one standard-normal draw for `x` and one for `y`; they are used on
/// the first sub-step only, so the noise variance per plan step is that of one
/// Euler–Maruyama step of length `dt`.
pub fn step(p: &TimingParams, s: &mut TimingState, inp: &TimingInputs, dt: f64, noise: [f64; 2]) {
    let n = p.substeps.max(1);
    let h = dt / f64::from(n);
    let r = s.radius(inp.target);

    // Oscillation on/off (edge of the c_hopf gate) resets the timer and the guard.
    let osc = inp.c_hopf > 0.5;
    if osc && !s.oscillating {
        s.phase = 0.0;
        s.arrived = false;
        s.departed = false;
    }
    if !osc {
        s.arrived = false;
    }
    s.oscillating = osc;

    // Movement time: fixed, or eq. 3.3 blended in by the rule gate.
    let fixed = inp.half_cycle;
    // d(t) of eq. 3.3, or of eq. 4.21 when the rule aims at another signal.
    let distance = (inp.rule_target - s.x).abs();
    let g = inp.rule_gate.clamp(0.0, 1.0);
    // Time is up: the rule is in force and b_tim has run out while the oscillator
    // turns. Eq. 3.3's `T = 2|r| b_tim / d` has no value at b_tim = 0 (it tends to
    // ∞ as the effector lands on time). Without the guard the rule's part of the
    // frequency is then 0, so x holds on its cycle where it landed until 'move'
    // ends (its CoS); with the guard the last frequency carries x onto the target,
    // where the guard stops it.
    let rule_on = matches!(p.rule, TimeRule::Frequency | TimeRule::Passing) && g > 0.0 && osc;
    let due =
        !p.arrival_guard && rule_on && inp.time_to_impact.is_finite() && inp.time_to_impact <= 0.0;
    // (choice) The rule aims at a signal of its own (eq. 4.21's φ_des) and the
    // movement has already passed it, or it lies behind the start (a φ_des clamped
    // to φ_init: no swing wanted), while the ball is still to come. Eq. 4.21's
    // `d(t) = |φ_des − φ|` then grows as the swing goes on and drives it on,
    // faster, away from its aim: `deviate`'s deflected ball, which needs no swing,
    // was met 10° past φ_des. Read with the sign of the movement, the same rule
    // turns the oscillator back along its cycle (ω < 0, the same |T| = 2|r| b_tim /
    // d), so φ comes back to its aim as b_tim runs out; within `arrive` of the aim
    // it holds. Once b_tim has run out (no prediction) the swing turns forward again.
    let r_sign = if r > 0.0 { 1.0 } else { -1.0 };
    // (`rule = "passing"` keeps its own answer: past its aim it keeps the last
    // frequency, the sinusoid it was built to keep.)
    let passed = p.rule == TimeRule::Frequency
        && inp.rule_target != inp.target
        && rule_on
        && (inp.rule_target - s.x) * r_sign <= 0.0
        && inp.time_to_impact.is_finite()
        && inp.time_to_impact > 0.0;
    let mut t_half = match p.rule {
        TimeRule::Fixed | TimeRule::Coupling => fixed,
        TimeRule::Frequency | TimeRule::Passing => {
            if g > 0.0 {
                let rule = if p.rule == TimeRule::Passing {
                    passing_rule(s.x, s.y, s.x_init, r, inp.rule_target, inp.time_to_impact)
                } else {
                    frequency_rule(r, inp.time_to_impact, distance, p.arrive)
                };
                match rule {
                    Some(t) => g * t + (1.0 - g) * fixed,
                    // Keep the last modulated value rather than jump to `fixed`.
                    None if s.half_cycle.is_finite() && osc => s.half_cycle,
                    None => fixed,
                }
            } else {
                fixed
            }
        }
    };
    if !t_half.is_finite() || t_half < p.min_half_cycle {
        t_half = if t_half.is_finite() {
            p.min_half_cycle
        } else {
            s.half_cycle.max(p.min_half_cycle)
        };
    }
    if t_half.is_finite() {
        s.half_cycle = t_half;
        s.omega = std::f64::consts::PI * p.tau / t_half;
    }
    if due {
        // Blended as frequencies: (1 − g) of the fixed half cycle's, 0 at g = 1.
        s.omega = if fixed.is_finite() && fixed > 0.0 {
            (1.0 - g) * std::f64::consts::PI * p.tau / fixed
        } else {
            0.0
        };
    }
    if passed {
        let back = frequency_rule(r, inp.time_to_impact, distance, p.arrive);
        s.omega = back.map_or(0.0, |t| {
            -std::f64::consts::PI * p.tau / t.max(p.min_half_cycle)
        });
    }
    let omega = if s.omega.is_finite() { s.omega } else { 0.0 };

    let len = if p.length_scale.is_finite() && p.length_scale > 0.0 {
        p.length_scale
    } else {
        1.0
    };
    let mut c_hopf = if s.arrived { 0.0 } else { inp.c_hopf };
    let sd = p.noise * dt.sqrt() / p.tau;
    let mut gap = inp.target - s.x;
    if osc && s.phase >= std::f64::consts::FRAC_PI_2 {
        s.departed = true;
    }
    if p.arrival_guard && osc && s.departed && gap.abs() < p.arrive {
        s.arrived = true;
        c_hopf = 0.0;
    }
    for k in 0..n {
        let (hx, hy) = hopf_in(len, s.x, s.y, s.x_init, r, omega);
        // Postural state, eq. 3.1.
        let mut dx = -inp.c_post * p.a * (s.x - inp.post) + c_hopf * hx;
        let mut dy = -inp.c_post * p.a * s.y + c_hopf * hy;
        if p.rule == TimeRule::Coupling {
            // Coupling to the analytic solution, eqs. 3.4–3.6.
            let xa = s.x_init + r * (1.0 - s.phase.cos());
            let ya = -r * s.phase.sin();
            dx += c_hopf * p.coupling * (xa - s.x);
            dy += c_hopf * p.coupling * (ya - s.y);
        }
        s.x += h / p.tau * dx;
        s.y += h / p.tau * dy;
        if k == 0 && sd > 0.0 {
            s.x += sd * noise[0];
            s.y += sd * noise[1];
        }
        if osc {
            s.phase += h * omega / p.tau;
            s.departed |= s.phase >= std::f64::consts::FRAC_PI_2;
        }
        // Initial-state update, eq. 3.8, at its own rate. The state a half
        // cycle starts from is (x_init, 0) (eqs. 3.4-3.5 at φ = 0): the update
        // also brings y to rest, which a movement aborted mid-cycle leaves
        // moving (the postural pull on y, eq. 3.1, is slow at a = 3 /s).
        let up = h * inp.c_up * p.update_rate;
        s.x_init += -up * (s.x_init - inp.current);
        s.y += -up * s.y;
        // The guard is checked after every sub-step, and crossing the target counts
        // as reaching it: under eq. 3.3 the oscillator may turn by more than a
        // radian in one plan step near the end of a movement.
        let now = inp.target - s.x;
        if p.arrival_guard
            && osc
            && !s.arrived
            && s.departed
            && (now.abs() < p.arrive || now * gap < 0.0)
        {
            s.arrived = true;
            c_hopf = 0.0;
        }
        gap = now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moving(target: f64, t_half: f64) -> TimingInputs {
        TimingInputs {
            c_post: 0.0,
            c_hopf: 1.0,
            c_up: 0.0,
            target,
            current: 0.0,
            post: 0.0,
            half_cycle: t_half,
            time_to_impact: t_half,
            rule_gate: 0.0,
            rule_target: target,
        }
    }

    #[test]
    fn eq_4_21_times_the_swing_to_pass_phi_des_at_the_hit() {
        // The hand swings from 95° toward 85°; the rule measures d(t) to φ_des =
        // 91° (eq. 4.21), so φ passes 91° as b_tim runs out, still moving.
        let p = TimingParams {
            length_scale: 0.05,
            ..TimingParams::default()
        };
        let (init, target, des) = (95f64.to_radians(), 85f64.to_radians(), 91f64.to_radians());
        let mut s = TimingState::at_rest(init);
        let dt = 0.02;
        let mut inp = TimingInputs {
            rule_gate: 1.0,
            rule_target: des,
            ..moving(target, 1.0)
        };
        let mut last = s.x;
        for k in 0..20 {
            inp.time_to_impact = 0.4 - f64::from(k) * dt;
            last = s.x;
            step(&p, &mut s, &inp, dt, [0.0; 2]);
        }
        let err = (s.x - des).to_degrees();
        assert!(err.abs() < 0.3, "φ at the hit: {:.2}°", s.x.to_degrees());
        assert!(s.x < last, "the hand must still be swinging at the hit");
    }

    /// A swing whose aim moves behind it (`deviate`: φ_des clamped to φ_init once
    /// the deflected ball needs no swing) turns back to its aim while the ball is
    /// still to come and turns forward again once b_tim has run out; before, eq.
    /// 4.21's growing `d(t)` drove it on, faster, to the end of its range.
    #[test]
    fn a_swing_whose_aim_falls_behind_it_comes_back_to_it_by_the_hit() {
        let p = TimingParams {
            length_scale: 0.05,
            arrival_guard: false,
            ..TimingParams::default()
        };
        let (init, target) = (95f64.to_radians(), 85f64.to_radians());
        let mut s = TimingState::at_rest(init);
        let dt = 0.02;
        let mut inp = TimingInputs {
            rule_gate: 1.0,
            rule_target: target,
            ..moving(target, 1.0)
        };
        // 0.2 s toward 85°, then φ_des jumps back to 94° for the 0.4 s to the hit.
        let des = 94f64.to_radians();
        for k in 0..30 {
            inp.time_to_impact = 0.6 - f64::from(k) * dt;
            if k == 10 {
                inp.rule_target = des;
                assert!(s.x < des - 1f64.to_radians(), "the swing had passed 94°");
            }
            step(&p, &mut s, &inp, dt, [0.0; 2]);
        }
        let at_hit = s.x;
        assert!(
            (at_hit - des).abs() < 0.3f64.to_radians(),
            "at the hit {:.2}°, aimed at 94°",
            at_hit.to_degrees()
        );
        // The ball is there (no prediction): the swing turns forward again.
        inp.time_to_impact = f64::NAN;
        for _ in 0..3 {
            step(&p, &mut s, &inp, dt, [0.0; 2]);
        }
        assert!(
            s.x < at_hit - 0.2f64.to_radians() && s.x > target - 0.01,
            "turns forward after the hit: {:.2}°",
            s.x.to_degrees()
        );
    }

    /// Swing from 95° toward 85° with b_tim counting down from `b0`, aimed to pass
    /// `des` at the hit: φ and |φ̇| at b_tim = 0, and the swing's peak |φ̇|.
    fn swing(rule: TimeRule, des_deg: f64, b0: f64) -> (f64, f64, f64) {
        let p = TimingParams {
            length_scale: 0.05,
            rule,
            arrival_guard: false,
            ..TimingParams::default()
        };
        let (init, target) = (95f64.to_radians(), 85f64.to_radians());
        let mut s = TimingState::at_rest(init);
        let dt = 0.02;
        let mut inp = TimingInputs {
            rule_gate: 1.0,
            rule_target: des_deg.to_radians(),
            ..moving(target, 1.0)
        };
        let (mut rate, mut peak) = (0.0f64, 0.0f64);
        let n = (b0 / dt).round() as usize;
        for k in 0..n {
            inp.time_to_impact = b0 - k as f64 * dt;
            let before = s.x;
            step(&p, &mut s, &inp, dt, [0.0; 2]);
            rate = ((s.x - before) / dt).abs();
            peak = peak.max(rate);
        }
        (s.x.to_degrees(), rate, peak)
    }

    #[test]
    fn the_passing_rule_hits_at_phi_des_at_the_swings_speed() {
        // φ_des at mid-swing: eq. 4.21 as written slows the swing before the hit;
        // the passing form (eq. 4.21 kept to its aim) passes φ_des at the peak.
        let (phi, rate, peak) = swing(TimeRule::Passing, 90.0, 0.3);
        assert!((phi - 90.0).abs() < 0.3, "φ at the hit {phi:.2}°");
        assert!(
            rate >= 0.97 * peak,
            "at the peak: {rate:.3} of {peak:.3} rad/s"
        );
        let (phi_lit, rate_lit, peak_lit) = swing(TimeRule::Frequency, 90.0, 0.3);
        assert!((phi_lit - 90.0).abs() < 0.5, "{phi_lit:.2}°");
        assert!(
            rate_lit < 0.8 * peak_lit,
            "eq. 4.21 as written has slowed: {rate_lit:.3} of {peak_lit:.3} rad/s"
        );
        // φ_des at 87° (past mid-swing): passed at sin(p*) of the peak speed.
        let (phi, rate, peak) = swing(TimeRule::Passing, 87.0, 0.3);
        assert!((phi - 87.0).abs() < 0.3, "φ at the hit {phi:.2}°");
        let p_star = (1.0f64 - 8.0 / 5.0).acos();
        assert!(
            (rate / peak - p_star.sin()).abs() < 0.1,
            "{:.3}",
            rate / peak
        );
    }

    #[test]
    fn the_passing_rule_is_eq_4_21_at_the_swings_start() {
        let (init, r) = (95f64.to_radians(), -5f64.to_radians());
        for des in [90.0f64, 85.0] {
            let pass = des.to_radians();
            let eq_4_21 = frequency_rule(r, 0.3, (pass - init).abs(), 1e-3).unwrap();
            let ours = passing_rule(init, 0.0, init, r, pass, 0.3).unwrap();
            assert!((ours - eq_4_21).abs() < 1e-9, "{des}°: {ours} vs {eq_4_21}");
        }
        assert_eq!(
            passing_rule(init, 0.0, init, r, init, 0.3),
            None,
            "nothing to pass"
        );
        assert_eq!(
            passing_rule(init, 0.0, init, r, 90f64.to_radians(), 0.0),
            None
        );
    }

    #[test]
    fn half_cycle_reaches_target_in_time() {
        let p = TimingParams {
            rule: TimeRule::Fixed,
            ..TimingParams::default()
        };
        let mut s = TimingState::at_rest(0.0);
        let dt = 0.01;
        let inp = moving(2.0, 3.0);
        let mut t = 0.0;
        while !s.arrived && t < 5.0 {
            step(&p, &mut s, &inp, dt, [0.0; 2]);
            t += dt;
        }
        assert!(s.arrived, "never arrived: x = {}", s.x);
        assert!((t - 3.0).abs() < 0.1, "arrived at {t} s");
        assert!((s.x - 2.0).abs() < 2e-3, "x = {}", s.x);
    }

    #[test]
    fn guard_stops_on_the_target_within_a_plan_step() {
        // A fast oscillator (T_hcycle = 0.05 s, 1.26 rad per 0.02 s step) 0.5 rad
        // before the top of its half cycle: one plan step passes the target.
        let p = TimingParams {
            rule: TimeRule::Fixed,
            ..TimingParams::default()
        };
        let mut s = TimingState::at_rest(0.0);
        let phi = std::f64::consts::PI - 0.5;
        s.x = 1.0 - phi.cos();
        s.y = -phi.sin();
        s.phase = phi;
        s.oscillating = true;
        let inp = moving(2.0, 0.05);
        step(&p, &mut s, &inp, 0.02, [0.0; 2]);
        assert!(s.arrived, "guard missed the target: x = {}", s.x);
        // Checked once per plan step, the guard let x end this step back at 1.79;
        // with it, x stops within one sub-step (0.13 rad at ω = 63 /s) of the top.
        assert!((s.x - 2.0).abs() < 0.02, "x = {}", s.x);
        let held = s.x;
        step(&p, &mut s, &inp, 0.02, [0.0; 2]);
        assert_eq!(s.x, held, "x must hold after arrival");
    }

    #[test]
    fn without_the_guard_only_c_hopf_ends_the_movement() {
        // Fixed rule: the half cycle tops out at the target and carries on back.
        let p = TimingParams {
            rule: TimeRule::Fixed,
            arrival_guard: false,
            ..TimingParams::default()
        };
        let mut s = TimingState::at_rest(0.0);
        let inp = moving(2.0, 1.0);
        let mut top = f64::MIN;
        for _ in 0..180 {
            step(&p, &mut s, &inp, 0.01, [0.0; 2]);
            top = top.max(s.x);
        }
        assert!(!s.arrived);
        assert!((top - 2.0).abs() < 0.01, "top {top}");
        assert!(s.x < 0.5, "x = {}: the oscillation must go on", s.x);
    }

    #[test]
    fn without_the_guard_eq_3_3_lands_on_time_and_fix_holds_it() {
        // A 0.2 m catch in 0.3 s with b_tim counting down to 0: eq. 3.3 lands x on
        // the target at b_tim = 0 with nothing switching the oscillation off; one
        // b_tim = 0 stops the oscillator turning, and when 'move' hands over to 'fix'
        // (c_hopf 0, c_post 1 at x_post = x, as the 'move' CoS and the 'fix' field
        // do) x stays there.
        let p = TimingParams {
            arrival_guard: false,
            length_scale: 0.05,
            ..TimingParams::default()
        };
        let mut s = TimingState::at_rest(0.25);
        let dt = 0.02;
        let mut inp = TimingInputs {
            rule_gate: 1.0,
            ..moving(0.45, 0.8)
        };
        for k in 1..=15 {
            inp.time_to_impact = 0.3 - f64::from(k - 1) * dt;
            step(&p, &mut s, &inp, dt, [0.0; 2]);
        }
        assert!(!s.arrived);
        let landed = s.x;
        assert!((landed - 0.45).abs() < 5e-3, "x at b_tim = 0: {landed}");
        // b_tim has run out: the oscillator stops turning and x holds.
        inp.time_to_impact = 0.0;
        for _ in 0..5 {
            step(&p, &mut s, &inp, dt, [0.0; 2]);
        }
        assert_eq!(s.omega, 0.0);
        assert!((s.x - landed).abs() < 1e-3, "x drifted to {}", s.x);
        inp.c_hopf = 0.0;
        inp.c_post = 1.0;
        inp.post = s.x;
        for _ in 0..10 {
            step(&p, &mut s, &inp, dt, [0.0; 2]);
        }
        assert!((s.x - 0.45).abs() < 5e-3, "x 0.2 s later: {}", s.x);
    }

    #[test]
    fn length_scale_sets_the_radial_stiffness_only() {
        // A 0.2 m movement (r = 0.1 m) started 30 % inside its cycle.
        let deficit_after = |len: f64| {
            let p = TimingParams {
                rule: TimeRule::Fixed,
                length_scale: len,
                ..TimingParams::default()
            };
            let mut s = TimingState::at_rest(0.0);
            s.x = 0.1 - 0.07;
            let inp = moving(0.2, 1.0);
            for _ in 0..15 {
                step(&p, &mut s, &inp, 0.02, [0.0; 2]);
            }
            let rho = ((s.x - 0.1).powi(2) + s.y.powi(2)).sqrt();
            1.0 - rho / 0.1
        };
        // Thesis form (L = 1 m): stiffness 2 r² = 0.02 /s, the deficit stays.
        assert!(deficit_after(1.0) > 0.29, "{}", deficit_after(1.0));
        // L = 0.05 m: stiffness 8 /s, the deficit shrinks sevenfold in 0.3 s.
        assert!(deficit_after(0.05) < 0.06, "{}", deficit_after(0.05));
        // Off the cycle the flow depends on L, on it (ρ = r) it does not.
        let (a, b) = hopf_in(0.05, 0.03, -0.04, 0.0, 0.1, 3.0);
        let (c, d) = hopf(0.03, -0.04, 0.0, 0.1, 3.0);
        assert!((a - c).abs() > 1e-3 && (b - d).abs() > 1e-3);
        let on = hopf_in(0.05, 0.1 + 0.1 * 0.6, -0.1 * 0.8, 0.0, 0.1, 3.0);
        let on1 = hopf(0.1 + 0.1 * 0.6, -0.1 * 0.8, 0.0, 0.1, 3.0);
        assert!((on.0 - on1.0).abs() < 1e-12 && (on.1 - on1.1).abs() < 1e-12);
    }

    #[test]
    fn a_stale_target_at_the_start_does_not_count_as_arrival() {
        // The movement starts while the target readout still holds x; the new
        // target arrives a few steps later and must still be reached.
        let p = TimingParams {
            rule: TimeRule::Fixed,
            ..TimingParams::default()
        };
        let mut s = TimingState::at_rest(0.25);
        let mut inp = moving(0.25, 0.3);
        for _ in 0..3 {
            step(&p, &mut s, &inp, 0.02, [0.0; 2]);
        }
        assert!(!s.arrived);
        inp.target = 0.45;
        for _ in 0..40 {
            step(&p, &mut s, &inp, 0.02, [0.0; 2]);
        }
        assert!(s.arrived, "x = {}", s.x);
        assert!((s.x - 0.45).abs() < 5e-3, "x = {}", s.x);
    }

    #[test]
    fn frequency_rule_never_divides_by_zero() {
        assert_eq!(frequency_rule(1.0, 1.0, 0.0, 1e-3), None);
        assert_eq!(frequency_rule(1.0, 0.0, 1.0, 1e-3), None);
        assert_eq!(frequency_rule(1.0, f64::NAN, 1.0, 1e-3), None);
        assert_eq!(frequency_rule(1.0, 1.5, 2.0, 1e-3), Some(1.5));
    }

    #[test]
    fn postural_regime_relaxes_to_x_post() {
        let p = TimingParams::default();
        let mut s = TimingState::at_rest(1.0);
        let inp = TimingInputs {
            c_post: 1.0,
            c_hopf: 0.0,
            post: 0.5,
            ..moving(2.0, 1.0)
        };
        for _ in 0..500 {
            step(&p, &mut s, &inp, 0.02, [0.0; 2]);
        }
        assert!((s.x - 0.5).abs() < 1e-6);
    }

    #[test]
    fn initial_state_follows_current() {
        let p = TimingParams::default();
        let mut s = TimingState::at_rest(0.0);
        let inp = TimingInputs {
            c_post: 1.0,
            c_hopf: 0.0,
            c_up: 1.0,
            current: 0.3,
            ..moving(2.0, 1.0)
        };
        for _ in 0..200 {
            step(&p, &mut s, &inp, 0.02, [0.0; 2]);
        }
        assert!((s.x_init - 0.3).abs() < 1e-4, "x_init = {}", s.x_init);
    }

    #[test]
    fn update_runs_at_its_own_rate_and_brings_y_to_rest() {
        // An update of 0.2 m: at `a = 3 /s` (the thesis's form) x_init is still
        // ~0.11 m short after 0.2 s; at `update_rate = 25 /s` it is within 2 mm.
        let run = |rate: f64| {
            let p = TimingParams {
                update_rate: rate,
                ..TimingParams::default()
            };
            let mut s = TimingState::at_rest(0.45);
            s.y = -0.07; // left moving by an aborted movement
            let inp = TimingInputs {
                c_post: 0.0,
                c_hopf: 0.0,
                c_up: 1.0,
                current: 0.25,
                ..moving(0.25, 0.8)
            };
            for _ in 0..10 {
                step(&p, &mut s, &inp, 0.02, [0.0; 2]);
            }
            s
        };
        let slow = run(3.0);
        let fast = run(25.0);
        assert!((slow.x_init - 0.25).abs() > 0.09, "a = 3: {}", slow.x_init);
        assert!((fast.x_init - 0.25).abs() < 2e-3, "25 /s: {}", fast.x_init);
        assert!(fast.y.abs() < 1e-3, "y = {}", fast.y);
        assert!(
            fast.y.abs() < slow.y.abs() / 50.0,
            "y: {} vs {}",
            fast.y,
            slow.y
        );
    }
}
