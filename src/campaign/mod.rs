//! Campaigns: many hitting sequences on the inclined plane, in parallel and in
//! shards, with Table 4.1's statistics (thesis sec. 4.3.1, "Results of
//! statistical tests"; `dfc campaign`, docs/campaign.md).
//!
//! - [`seed`]: sequence `i`'s seed from the campaign seed (SplitMix64);
//! - [`sequence`]: one sequence — a fresh world and simulation, until a miss, a
//!   failure or the time cap;
//! - [`run`](mod@run): sequences on several threads, results in index order;
//! - [`results`]: the JSON-lines results file (header, sequences, summary),
//!   resumable;
//! - [`stats`]: success rate, mean hits, deviation and b_tim at the hit with 95 %
//!   confidence intervals;
//! - [`figures`]: the histograms of Figs. 4.18, 4.31 and 4.32.

pub mod figures;
pub mod results;
pub mod run;
pub mod seed;
pub mod sequence;
pub mod stats;

use std::collections::BTreeMap;

use results::{Header, ResultsFile, Sequence, Shard};
use sequence::{Controller, Setup};

/// FNV-1a, 64 bit (the hash `Plan::source_hash` uses), of `bytes`.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The header of a campaign's results file: `controller` names the controller
/// (the architecture file's name), `sequences` the whole campaign's size.
pub fn header(setup: &Setup<'_>, controller: &str, sequences: u64, shard: Option<Shard>) -> Header {
    Header {
        dfc: env!("CARGO_PKG_VERSION").to_owned(),
        controller: controller.to_owned(),
        source_hash: match setup.controller {
            Controller::Plan(p) => Some(format!("{:016x}", p.source_hash())),
            Controller::Scripted => None,
        },
        world_hash: format!("{:016x}", fnv1a(format!("{:?}", setup.world).as_bytes())),
        inclination_deg: setup.world.plane.inclination_deg,
        line_half_width_m: setup.world.plane.width / 2.0,
        region_half_width_m: setup.world.plane.width / 2.0 - setup.world.plane.safety_margin,
        sequences,
        seed: setup.seed,
        max_seconds: setup.max_seconds,
        shard,
        // The robot's name and a hash of what moves the racket (not where the
        // file was read from).
        robot: setup.robot.as_ref().map(|r| {
            let what = format!(
                "{:?}",
                (&r.joints, &r.kinematics, r.bitrate, r.racket_diameter)
            );
            format!("{} {:016x}", r.name, fnv1a(what.as_bytes()))
        }),
    }
}

/// Merge the files of one campaign (its shards, in any order): the common header
/// (without a shard) and every sequence by index. Files of different campaigns,
/// or two different results for one index, are an error.
pub fn merge(files: &[ResultsFile]) -> Result<(Header, BTreeMap<u64, Sequence>), String> {
    let first = files
        .first()
        .ok_or("nothing to merge: give results files")?;
    let mut header = first.header.clone();
    header.shard = None;
    let mut all: BTreeMap<u64, (Sequence, &std::path::Path)> = BTreeMap::new();
    for f in files {
        if let Some(why) = header.mismatch(&f.header) {
            return Err(format!(
                "{} is not of the same campaign as {} ({why}; the first file's value first)",
                f.path.display(),
                first.path.display()
            ));
        }
        for (i, s) in &f.sequences {
            match all.get(i) {
                Some((other, p)) if other != s => {
                    return Err(format!(
                        "sequence {i} differs between {} and {}",
                        p.display(),
                        f.path.display()
                    ));
                }
                Some(_) => {}
                None => {
                    all.insert(*i, (s.clone(), &f.path));
                }
            }
        }
    }
    Ok((header, all.into_iter().map(|(i, (s, _))| (i, s)).collect()))
}
