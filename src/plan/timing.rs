//! The timing systems' part of the contract (sec. 3.1–3.2): their constant
//! parameters (Table A.2), the movement-time rule, the variables they expose as
//! signals, and what each reads. The dynamics themselves are `runtime::timing`.

use super::Signal;

/// Which rule keeps the movement time (sec. 3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeRule {
    /// `T_hcycle` is the `half_cycle` input, unmodulated (Fig. 3.2).
    Fixed,
    /// Frequency update, eq. 3.3: `T_hcycle = 2 |r| b_tim / d(t)`.
    Frequency,
    /// The frequency rule aimed at a point the movement passes rather than its
    /// end (eq. 4.21: the swing passes φ_des as `b_tim` runs out), kept to that
    /// aim along the cycle (`runtime::timing::passing_rule`; `rule = "passing"`).
    Passing,
    /// Coupling to the analytic solution, eqs. 3.4–3.6, at the fixed `half_cycle`.
    Coupling,
}

/// Constant parameters of one timing system (Table A.2).
#[derive(Debug, Clone, PartialEq)]
pub struct TimingParams {
    /// Time scale τ, s.
    pub tau: f64,
    /// Fixation strength `a` of the postural regime (eq. 3.1).
    pub a: f64,
    /// Rate of the initial-state update, eq. 3.8 (the thesis's form uses `a`).
    /// `x_init` is internal, so nothing physical bounds it: at `a = 3 /s` a
    /// 0.2 m update takes a second, where the thesis's return update took 0.2 s
    /// ("the update duration can be tuned", sec. 3.5.1).
    pub update_rate: f64,
    /// Noise standard deviation on `x` and `y`.
    pub noise: f64,
    /// Movement-time rule.
    pub rule: TimeRule,
    /// Coupling strength `c_w` of eq. 3.6 (only for [`TimeRule::Coupling`]).
    pub coupling: f64,
    /// Distance to the target under which the oscillation is switched off
    /// (only with `arrival_guard`).
    pub arrive: f64,
    /// Whether the timing system itself ends a movement at its target (the
    /// guard latches `c_hopf = 0` on arrival). Without it the movement is ended
    /// by the dynamics alone, as sec. 3.2.1 has it: the 'move' CoS switches the
    /// 'move' intention off and 'fix' takes over.
    pub arrival_guard: bool,
    /// Lower bound on `T_hcycle`, s.
    pub min_half_cycle: f64,
    /// Euler sub-steps per plan step.
    pub substeps: u32,
    /// Length unit `L` in which eq. 3.2 is evaluated (1: the thesis's form).
    /// `λ = r²` makes the oscillator's radial stiffness `2 r² / L²`: in metres a
    /// 0.2 m catch (`r = 0.1`) recovers its amplitude at 0.02 /s, i.e. not at all
    /// within the movement. Non-positive or non-finite values count as 1.
    pub length_scale: f64,
}

impl Default for TimingParams {
    /// Table A.2 (`a = 3`, `τ = 1 s`, noise 0) with the frequency rule.
    fn default() -> Self {
        Self {
            tau: 1.0,
            a: 3.0,
            update_rate: 3.0,
            noise: 0.0,
            rule: TimeRule::Frequency,
            coupling: 3.0,
            arrive: 1e-3,
            arrival_guard: true,
            min_half_cycle: 0.05,
            substeps: 10,
            length_scale: 1.0,
        }
    }
}

/// The variables a timing system exposes as signals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TimingVar {
    /// Timing variable `x` (the effector command).
    X,
    /// Auxiliary oscillator variable `y`.
    Y,
    /// Initial state `x_init`.
    XInit,
    /// Target `x_target` as the timing system last read it.
    XTarget,
    /// Postural fixed point `x_post` as last read.
    XPost,
    /// Half-cycle time `T_hcycle`, s.
    HalfCycle,
}

impl TimingVar {
    /// All variables, in the order of their names.
    pub const ALL: [TimingVar; 6] = [
        TimingVar::X,
        TimingVar::Y,
        TimingVar::XInit,
        TimingVar::XTarget,
        TimingVar::XPost,
        TimingVar::HalfCycle,
    ];

    /// The name used in architecture files (`NAME.x`, `NAME.x_init`, ...).
    pub fn name(self) -> &'static str {
        match self {
            TimingVar::X => "x",
            TimingVar::Y => "y",
            TimingVar::XInit => "x_init",
            TimingVar::XTarget => "x_target",
            TimingVar::XPost => "x_post",
            TimingVar::HalfCycle => "half_cycle",
        }
    }
}

/// What a timing system reads each step, one entry per input of eqs. 3.1–3.8:
/// [`Signal`]s in a plan, values in the runtime (`runtime::timing::TimingInputs`).
///
/// Adding an input is adding a field here (and to [`TimingReads::NAMES`],
/// [`TimingReads::each`] and [`TimingReads::map`]): the spec, the compiler and the
/// runtime then fail to build until each handles it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingReads<S> {
    /// Postural gate `c_post ∈ [0, 1]` (the 'fix' intention node's output).
    pub c_post: S,
    /// Oscillatory gate `c_hopf ∈ [0, 1]` (the 'move' intention node's output).
    pub c_hopf: S,
    /// Update gate `c_up ∈ [0, 1]` of eq. 3.8 (the 'update' intention node's output).
    pub c_up: S,
    /// Movement target `x_target`.
    pub target: S,
    /// Current effector state `x_cur` (eq. 3.8).
    pub current: S,
    /// Postural fixed point `x_post` (eq. 3.1).
    pub post: S,
    /// Half-cycle time used when no rule is in force, s.
    pub half_cycle: S,
    /// Time-to-impact `b_tim` of eq. 3.3, s.
    pub time_to_impact: S,
    /// How much the update rule is in force, in [0, 1].
    pub rule_gate: S,
    /// What the rule's distance `d(t)` is measured to (eq. 3.3: the target;
    /// eq. 4.21: the desired racket orientation φ_des, which the swing passes at
    /// the hit on its way to its target).
    pub rule_target: S,
}

impl<S> TimingReads<S> {
    /// The keys of `[timing.NAME]` that give each input, in [`TimingReads::each`]'s order.
    pub const NAMES: [&'static str; 10] = [
        "c_post",
        "c_hopf",
        "c_up",
        "target",
        "current",
        "post",
        "half_cycle",
        "time_to_impact",
        "rule_gate",
        "rule_target",
    ];

    /// Every input, in the order of [`TimingReads::NAMES`].
    pub fn each(&self) -> [&S; 10] {
        [
            &self.c_post,
            &self.c_hopf,
            &self.c_up,
            &self.target,
            &self.current,
            &self.post,
            &self.half_cycle,
            &self.time_to_impact,
            &self.rule_gate,
            &self.rule_target,
        ]
    }

    /// The same reads with `f` applied to each.
    #[inline(always)]
    pub fn map<T>(&self, mut f: impl FnMut(&S) -> T) -> TimingReads<T> {
        TimingReads {
            c_post: f(&self.c_post),
            c_hopf: f(&self.c_hopf),
            c_up: f(&self.c_up),
            target: f(&self.target),
            current: f(&self.current),
            post: f(&self.post),
            half_cycle: f(&self.half_cycle),
            time_to_impact: f(&self.time_to_impact),
            rule_gate: f(&self.rule_gate),
            rule_target: f(&self.rule_target),
        }
    }
}

/// A timing system (sec. 3.1–3.2) and what it reads.
#[derive(Debug, Clone, PartialEq)]
pub struct TimingPlan {
    /// Full name.
    pub name: String,
    /// Constant parameters.
    pub params: TimingParams,
    /// Its inputs.
    pub reads: TimingReads<Signal>,
    /// Initial value of `x` and `x_init`.
    pub x0: f64,
}

impl TimingPlan {
    /// The movement-time rule.
    pub fn rule(&self) -> TimeRule {
        self.params.rule
    }
}
