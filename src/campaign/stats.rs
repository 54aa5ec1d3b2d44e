//! Table 4.1's statistics over a campaign's sequences, with 95 % confidence
//! intervals.
//!
//! **Definitions.** Failed sequences (the run stopped: a bug, not a result) are
//! left out of every statistic and counted apart. Over the others:
//! - *success rate* = total hits / (total hits + misses), where each sequence that
//!   ended with the ball gone (`miss`, `lost`) counts one miss and a sequence
//!   still in play at the time cap none. When every sequence ends with a miss — the
//!   thesis's campaigns — this is hits / (hits + sequences), the relation the
//!   thesis's numbers satisfy (20.938 hits per sequence → 95.442 %, 12.214 → 92.432 %);
//! - *mean hits* per sequence;
//! - *average deviation*: mean |offset of the ball centre from the racket centre
//!   along the racket face| over all hits, mm;
//! - *mean b_tim at the hit* over every hit with a prediction since its launch or
//!   the hit before: the world's last time-to-impact carried to the hit, signed
//!   (negative: the racket was late, the ball centre had passed s_d); a hit with
//!   none is counted apart;
//! - *median |v_out|/|v_in|* (the speed the hit gives back) and *median face
//!   speed* (the racket face's speed along its normal at the contact) over all
//!   hits: medians, no interval.
//!
//! **Confidence intervals.** Each statistic is a ratio `R = Σ a_i / Σ b_i` of
//! per-sequence sums (hits / attempts, hits / 1, deviations / hits, ...). The
//! sequences are independent but the hits within one are not, so the variance is
//! taken over sequences (the linearisation or delta method for a ratio estimator,
//! i.e. a cluster-robust standard error): `Var R ≈ n/(n−1) · Σ (a_i − R b_i)² / (Σ b_i)²`,
//! and the interval is `R ± 1.96 √Var R` (normal approximation; n is the number
//! of sequences). For the mean hits this is the familiar `s/√n`. No resampling,
//! so the summary is a pure function of the sequences, identical however they
//! were computed.

use serde::{Deserialize, Serialize};

use super::results::{End, Sequence};

/// z for a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// A point estimate with its 95 % confidence interval (`null` in JSON when
/// undefined).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The estimate.
    pub value: Option<f64>,
    /// Lower end of the 95 % interval.
    pub lo: Option<f64>,
    /// Upper end of the 95 % interval.
    pub hi: Option<f64>,
}

impl Estimate {
    const NONE: Estimate = Estimate {
        value: None,
        lo: None,
        hi: None,
    };

    /// The ratio estimator `Σa / Σb` over clusters `(a_i, b_i)`, scaled by `scale`.
    pub fn ratio(pairs: &[(f64, f64)], scale: f64) -> Estimate {
        let sa: f64 = pairs.iter().map(|p| p.0).sum();
        let sb: f64 = pairs.iter().map(|p| p.1).sum();
        if pairs.is_empty() || sb <= 0.0 {
            return Estimate::NONE;
        }
        let r = sa / sb;
        let n = pairs.len() as f64;
        if pairs.len() < 2 {
            return Estimate {
                value: Some(r * scale),
                lo: None,
                hi: None,
            };
        }
        let ss: f64 = pairs.iter().map(|(a, b)| (a - r * b).powi(2)).sum();
        let se = (n / (n - 1.0) * ss).sqrt() / sb;
        Estimate {
            value: Some(r * scale),
            lo: Some((r - Z95 * se) * scale),
            hi: Some((r + Z95 * se) * scale),
        }
    }
}

/// The summary of a campaign (the results file's last line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Sequences in the file(s).
    pub sequences: u64,
    /// Sequences the campaign asked for (the file's shard) that are missing.
    pub missing: u64,
    /// Sequences that failed (left out of the statistics).
    pub failed: u64,
    /// Sequences still in play at the time cap.
    pub time_capped: u64,
    /// Sequences that ended with the ball gone.
    pub misses: u64,
    /// Hits over the counted sequences.
    pub hits: u64,
    /// Re-injections after a ball was lost in a safety margin.
    pub reinjections: u64,
    /// Success rate, %.
    pub success_rate_pct: Estimate,
    /// Mean hits per sequence.
    pub mean_hits: Estimate,
    /// Average |deviation| ball ↔ racket at the hit, mm.
    pub mean_deviation_mm: Estimate,
    /// Mean signed b_tim at the hit (hits with a prediction), s.
    pub mean_b_tim_s: Estimate,
    /// Hits without a prediction since the launch or the hit before.
    pub hits_without_b_tim: u64,
    /// Median over the hits of |v_out| / |v_in|.
    #[serde(default)]
    pub median_speed_ratio: Option<f64>,
    /// Median over the hits of the racket face's speed along its normal at the
    /// contact, m/s.
    #[serde(default)]
    pub median_face_speed: Option<f64>,
    /// Median over the hits of |φ̇| at the hit / the swing's peak |φ̇| (1: at
    /// peak speed, Fig. 4.19).
    #[serde(default)]
    pub median_turn_fraction: Option<f64>,
    /// Share of the hits made while the racket turned at ≥ 90 % of its swing's
    /// peak rate, %.
    #[serde(default)]
    pub near_peak_pct: Option<f64>,
    /// Mean hit position along the line, m.
    pub mean_hit_x_m: Option<f64>,
    /// Standard deviation of the hit positions, m.
    pub sd_hit_x_m: Option<f64>,
    /// Simulated seconds over all sequences.
    pub simulated_s: f64,
    /// Plan steps over all sequences.
    pub steps: u64,
}

/// The summary of `sequences` (any order; sorted by index here, so the sums
/// are the same however the sequences were produced), `expected` being the
/// number the campaign or shard asked for.
pub fn summarize<'a>(sequences: impl IntoIterator<Item = &'a Sequence>, expected: u64) -> Summary {
    let mut seqs: Vec<&Sequence> = sequences.into_iter().collect();
    seqs.sort_by_key(|s| s.index);
    let ok: Vec<&Sequence> = seqs
        .iter()
        .copied()
        .filter(|s| s.end != End::Failed)
        .collect();
    let count = |e: End| seqs.iter().filter(|s| s.end == e).count() as u64;
    let misses = ok.iter().filter(|s| s.end.is_miss()).count() as u64;
    let hits: u64 = ok.iter().map(|s| s.hits).sum();
    let attempts: Vec<(f64, f64)> = ok
        .iter()
        .map(|s| {
            let h = s.hits as f64;
            (h, h + if s.end.is_miss() { 1.0 } else { 0.0 })
        })
        .collect();
    let per_seq: Vec<(f64, f64)> = ok.iter().map(|s| (s.hits as f64, 1.0)).collect();
    let dev: Vec<(f64, f64)> = ok
        .iter()
        .map(|s| {
            (
                s.hit.iter().map(|h| h.deviation_mm.abs()).sum(),
                s.hit.len() as f64,
            )
        })
        .collect();
    let btim: Vec<(f64, f64)> = ok
        .iter()
        .map(|s| {
            let with: Vec<f64> = s.hit.iter().filter_map(|h| h.b_tim).collect();
            (with.iter().sum(), with.len() as f64)
        })
        .collect();
    let xs: Vec<f64> = ok.iter().flat_map(|s| s.hit.iter().map(|h| h.x)).collect();
    let (mean_x, sd_x) = if xs.is_empty() {
        (None, None)
    } else {
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let sd = if xs.len() > 1 {
            Some((xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() as f64 - 1.0)).sqrt())
        } else {
            None
        };
        (Some(m), sd)
    };
    Summary {
        sequences: seqs.len() as u64,
        missing: expected.saturating_sub(seqs.len() as u64),
        failed: count(End::Failed),
        time_capped: count(End::TimeCap),
        misses,
        hits,
        reinjections: ok.iter().map(|s| s.reinjections).sum(),
        success_rate_pct: Estimate::ratio(&attempts, 100.0),
        mean_hits: Estimate::ratio(&per_seq, 1.0),
        mean_deviation_mm: Estimate::ratio(&dev, 1.0),
        mean_b_tim_s: Estimate::ratio(&btim, 1.0),
        hits_without_b_tim: ok
            .iter()
            .flat_map(|s| &s.hit)
            .filter(|h| h.b_tim.is_none())
            .count() as u64,
        median_speed_ratio: median(
            ok.iter()
                .flat_map(|s| &s.hit)
                .filter(|h| h.speed_in > 0.0)
                .map(|h| h.speed_out / h.speed_in)
                .collect(),
        ),
        median_face_speed: median(
            ok.iter()
                .flat_map(|s| &s.hit)
                .map(|h| h.face_speed)
                .collect(),
        ),
        median_turn_fraction: median(
            ok.iter()
                .flat_map(|s| &s.hit)
                .map(|h| h.turn_fraction)
                .collect(),
        ),
        near_peak_pct: {
            let all: Vec<f64> = ok
                .iter()
                .flat_map(|s| &s.hit)
                .map(|h| h.turn_fraction)
                .collect();
            (!all.is_empty()).then(|| {
                100.0 * all.iter().filter(|&&f| f >= 0.9).count() as f64 / all.len() as f64
            })
        },
        mean_hit_x_m: mean_x,
        sd_hit_x_m: sd_x,
        simulated_s: seqs.iter().map(|s| s.t_end).sum(),
        steps: seqs.iter().map(|s| s.steps).sum(),
    }
}

/// The median of `v` (the mean of the middle two for an even count); `None` when
/// empty. NaNs sort last.
fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

fn est(e: &Estimate, digits: usize) -> String {
    match (e.value, e.lo, e.hi) {
        (Some(v), Some(lo), Some(hi)) => format!("{v:.digits$} [{lo:.digits$}, {hi:.digits$}]"),
        (Some(v), ..) => format!("{v:.digits$}"),
        _ => "–".to_owned(),
    }
}

impl Summary {
    /// One line: Table 4.1's columns and the mean b_tim, with 95 % intervals.
    pub fn line(&self, inclination_deg: f64) -> String {
        format!(
            "{inclination_deg}°: success {} %, {} hits/sequence, deviation {} mm, b_tim at hit {} s, median |v_out|/|v_in| {}, median face speed {} m/s, hits near peak turn {} %",
            est(&self.success_rate_pct, 2),
            est(&self.mean_hits, 2),
            est(&self.mean_deviation_mm, 1),
            est(&self.mean_b_tim_s, 4),
            self.median_speed_ratio
                .map_or("–".to_owned(), |r| format!("{r:.3}")),
            self.median_face_speed
                .map_or("–".to_owned(), |r| format!("{r:.3}")),
            self.near_peak_pct
                .map_or("–".to_owned(), |r| format!("{r:.1}")),
        )
    }

    /// The counts behind the statistics, one line.
    pub fn counts(&self) -> String {
        let mut s = format!(
            "{} sequences ({} lost, {} at the time cap, {} failed), {} hits, {} re-injections",
            self.sequences,
            self.misses,
            self.time_capped,
            self.failed,
            self.hits,
            self.reinjections
        );
        if self.missing > 0 {
            s += &format!(", {} missing", self.missing);
        }
        if self.hits_without_b_tim > 0 {
            s += &format!(", {} hits without b_tim", self.hits_without_b_tim);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::results::Hit;

    fn seq(index: u64, hits: u64, end: End) -> Sequence {
        Sequence {
            index,
            seed: 0,
            hits,
            end,
            t_end: 1.0,
            steps: 50,
            reinjections: 0,
            error: None,
            hit: (0..hits)
                .map(|k| Hit {
                    t: k as f64,
                    x: 0.01 * k as f64,
                    racket_x: 0.0,
                    racket_y: 0.0,
                    deviation_mm: if k % 2 == 0 { 10.0 } else { -20.0 },
                    b_tim: if k == 0 { None } else { Some(0.05) },
                    face_speed: 0.1 * k as f64,
                    speed_in: 0.5,
                    speed_out: 0.4 + 0.1 * k as f64,
                    racket_phi_deg: 90.0,
                    turn_fraction: if k % 2 == 0 { 1.0 } else { 0.5 },
                })
                .collect(),
        }
    }

    #[test]
    fn thesis_relation_when_every_sequence_ends_in_a_miss() {
        // 20.938 hits per sequence → 95.442 % (Table 4.1).
        let hits = [20u64, 22, 21, 20, 21];
        let seqs: Vec<Sequence> = hits
            .iter()
            .enumerate()
            .map(|(i, h)| seq(i as u64, *h, End::Miss))
            .collect();
        let s = summarize(&seqs, 5);
        let mean = 104.0 / 5.0;
        assert!((s.mean_hits.value.unwrap() - mean).abs() < 1e-12);
        let rate = s.success_rate_pct.value.unwrap();
        assert!((rate - 100.0 * mean / (mean + 1.0)).abs() < 1e-9);
        assert!(s.success_rate_pct.lo.unwrap() < rate && rate < s.success_rate_pct.hi.unwrap());
        // mean hits: the interval is mean ± 1.96 s/√n.
        let sd = (hits.iter().map(|h| (*h as f64 - mean).powi(2)).sum::<f64>() / 4.0).sqrt();
        let half = Z95 * sd / 5f64.sqrt();
        assert!((s.mean_hits.hi.unwrap() - mean - half).abs() < 1e-9);
        assert_eq!(s.misses, 5);
        assert_eq!(s.missing, 0);
    }

    #[test]
    fn failed_are_left_out_and_capped_count_no_miss() {
        let seqs = vec![
            seq(0, 3, End::Miss),
            seq(1, 5, End::TimeCap),
            seq(2, 9, End::Failed),
        ];
        let s = summarize(&seqs, 4);
        assert_eq!(
            (s.sequences, s.failed, s.time_capped, s.missing),
            (3, 1, 1, 1)
        );
        assert_eq!(s.hits, 8);
        assert!((s.success_rate_pct.value.unwrap() - 800.0 / 9.0).abs() < 1e-9);
        // |10|, |-20|, |10| and |10|, |-20|, |10|, |-20|, |10| → 110 / 8.
        assert!((s.mean_deviation_mm.value.unwrap() - 110.0 / 8.0).abs() < 1e-12);
        // No b_tim on each sequence's first hit: left out.
        assert_eq!(s.hits_without_b_tim, 2);
        assert!((s.mean_b_tim_s.value.unwrap() - 0.05).abs() < 1e-12);
        // Ratios 0.8, 1.0, 1.2 and 0.8 … 1.6 (failed left out): median of the
        // eight is (1.0 + 1.2) / 2.
        assert!((s.median_speed_ratio.unwrap() - 1.1).abs() < 1e-12);
        assert!((s.median_face_speed.unwrap() - 0.15).abs() < 1e-12);
        // Turn fractions 1, ½, 1 and 1, ½, 1, ½, 1: five of eight at the peak.
        assert_eq!(s.median_turn_fraction, Some(1.0));
        assert_eq!(s.near_peak_pct, Some(62.5));
    }

    #[test]
    fn order_does_not_matter() {
        let a: Vec<Sequence> = (0..7).map(|i| seq(i, i * 3 % 5, End::Miss)).collect();
        let mut b = a.clone();
        b.reverse();
        assert_eq!(summarize(&a, 7), summarize(&b, 7));
        assert_eq!(summarize(&[], 0).mean_hits, Estimate::NONE);
    }
}
