//! `dfc campaign` (issue 17): determinism over jobs and shards, merge, resume,
//! Ctrl-C, bad input; and the plane world's side of it (issue 12 item 3): hit
//! events, margin re-injection, scenario durations and the `success` /
//! `reactivate` scenarios.
//!
//! The stand-in controller is `tests/arch/plane_follow.toml` (racket at x_hp on the
//! hitting line) in a world whose racket is slow enough to miss; the scripted
//! hitter runs where only the file handling is under test (it needs no
//! simulation and is faster in a debug build).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;

use dfc::campaign::results::{End, ResultsFile};
use dfc::campaign::sequence::{Controller, Setup, campaign_world};
use dfc::runtime::Simulation;
use dfc::runtime::bind::bind;
use dfc::runtime::driver::{Observer, run_lockstep};
use dfc::thesis::scripted_hitter::play;
use dfc::world::event::PlaneEvent;
use dfc::world::plane::{PlaneConfig, PlaneWorld, open};
use dfc::world::{EventKind, World, WorldEvent};

use crate::common::{compile, dfc, repo, scratch};

const ARCH: &str = "tests/arch/plane_follow.toml";

/// The shipped world with a racket slow enough (0.3 m/s) for the stand-in to miss.
fn slow_world(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo("worlds/plane.toml")).unwrap();
    let slow = text.replace("max_speed = 1.5", "max_speed = 0.3");
    assert_ne!(slow, text);
    let p = dir.join("plane.toml");
    std::fs::write(&p, slow).unwrap();
    p
}

fn ok(args: &[&str]) -> (String, String) {
    let (code, out, err) = dfc(args);
    assert_eq!(code, 0, "dfc {args:?}\nstdout: {out}\nstderr: {err}");
    (out, err)
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The lines of a results file that are not the header.
fn body(p: &Path) -> Vec<String> {
    read(p).lines().skip(1).map(str::to_owned).collect()
}

#[test]
fn jobs_and_shards_give_the_same_results_and_merge_gives_the_same_summary() {
    let dir = scratch("campaign-det");
    let world = slow_world(&dir);
    let w = world.to_str().unwrap();
    let out = |n: &str| dir.join(n).to_str().unwrap().to_owned();
    let common = [
        ARCH,
        "--world-file",
        w,
        "--inclination",
        "10",
        "--sequences",
        "5",
        "--seed",
        "7",
        "--max-seconds",
        "5",
    ];
    let run = |extra: &[&str]| {
        let mut a: Vec<&str> = vec!["campaign"];
        a.extend_from_slice(&common);
        a.extend_from_slice(extra);
        ok(&a)
    };
    let (sum1, _) = run(&["--jobs", "1", "--out", &out("j1.jsonl")]);
    let (sum2, _) = run(&["--jobs", "2", "--out", &out("j2.jsonl")]);
    // Written in index order whatever the threads: the same bytes.
    assert_eq!(read(&dir.join("j1.jsonl")), read(&dir.join("j2.jsonl")));
    assert_eq!(sum1, sum2);
    let f = ResultsFile::read(&dir.join("j1.jsonl"), false).unwrap();
    assert_eq!(f.sequences.len(), 5);
    assert!(f.has_summary);
    let ends: Vec<End> = f.sequences.values().map(|s| s.end).collect();
    assert!(
        ends.contains(&End::Miss) && ends.iter().any(|e| *e != End::Miss),
        "the stand-in should both miss and keep playing: {ends:?}"
    );
    // One shard of one: the same sequences and summary.
    run(&["--shard", "0/1", "--out", &out("s01.jsonl")]);
    assert_eq!(body(&dir.join("s01.jsonl")), body(&dir.join("j1.jsonl")));
    // Two shards, merged (given in either order): the unsplit run's file.
    run(&["--shard", "1/2", "--jobs", "1", "--out", &out("s12.jsonl")]);
    run(&["--shard", "0/2", "--jobs", "2", "--out", &out("s02.jsonl")]);
    assert_eq!(body(&dir.join("s02.jsonl")).len(), 3 + 1);
    assert_eq!(body(&dir.join("s12.jsonl")).len(), 2 + 1);
    let (merged, _) = ok(&[
        "campaign",
        "merge",
        &out("s12.jsonl"),
        &out("s02.jsonl"),
        "--out",
        &out("merged.jsonl"),
        "--figures",
        &out("fig"),
    ]);
    assert_eq!(merged, sum1);
    assert_eq!(read(&dir.join("merged.jsonl")), read(&dir.join("j1.jsonl")));
    for name in dfc::campaign::figures::FILES {
        let len = std::fs::metadata(dir.join("fig").join(name))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 2000, "{name}: {len} bytes");
    }
    // A merge missing a shard is an error that writes nothing, unless --partial.
    let half = out("half.jsonl");
    let (code, stdout, err) = dfc(&["campaign", "merge", &out("s02.jsonl"), "--out", &half]);
    assert_eq!(code, 1, "{err}");
    assert!(stdout.is_empty(), "no summary: {stdout}");
    assert!(!Path::new(&half).exists());
    assert!(
        err.contains("2 of the campaign's 5 sequences are in none of the files (the first: 1, 3)"),
        "{err}"
    );
    let (code, stdout, err) = dfc(&["campaign", "merge", &out("s02.jsonl"), "--partial"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning: 2 of the campaign's 5"), "{err}");
    assert!(!stdout.is_empty());
}

/// `--robot cora` (issue 25): every sequence through IK, the CAN link and the
/// simulated modules, as deterministic as without (jobs and shards), with the
/// robot in the header so that arm and no-arm files do not merge.
#[test]
fn campaigns_through_the_arm_are_deterministic_and_kept_apart() {
    let dir = scratch("campaign-arm");
    let out = |n: &str| dir.join(n).to_str().unwrap().to_owned();
    let common = [
        "campaign",
        "architectures/hitting.toml",
        "--sequences",
        "3",
        "--seed",
        "5",
        "--max-seconds",
        "8",
    ];
    let run = |extra: &[&str]| {
        let mut a: Vec<&str> = common.to_vec();
        a.extend_from_slice(extra);
        ok(&a)
    };
    let (arm1, _) = run(&["--robot", "cora", "--jobs", "1", "--out", &out("a1.jsonl")]);
    let (arm2, _) = run(&["--robot", "cora", "--jobs", "2", "--out", &out("a2.jsonl")]);
    assert_eq!(read(&dir.join("a1.jsonl")), read(&dir.join("a2.jsonl")));
    assert_eq!(arm1, arm2);
    run(&[
        "--robot",
        "cora",
        "--shard",
        "1/2",
        "--out",
        &out("s1.jsonl"),
    ]);
    run(&[
        "--robot",
        "cora",
        "--shard",
        "0/2",
        "--out",
        &out("s0.jsonl"),
    ]);
    let (merged, _) = ok(&["campaign", "merge", &out("s0.jsonl"), &out("s1.jsonl")]);
    assert_eq!(merged, arm1);
    let arm = ResultsFile::read(&dir.join("a1.jsonl"), false).unwrap();
    assert!(
        arm.header
            .robot
            .as_deref()
            .is_some_and(|r| r.starts_with("cora ")),
        "{:?}",
        arm.header.robot
    );
    assert!(
        arm.sequences.values().map(|s| s.hits).sum::<u64>() > 0,
        "{arm1}"
    );
    // Without the arm: other sequences (the racket follows at once), no robot in
    // the header, and the files are not one campaign.
    run(&["--jobs", "1", "--out", &out("n.jsonl")]);
    let none = ResultsFile::read(&dir.join("n.jsonl"), false).unwrap();
    assert_eq!(none.header.robot, None);
    assert_ne!(body(&dir.join("n.jsonl")), body(&dir.join("a1.jsonl")));
    let (code, _, err) = dfc(&["campaign", "merge", &out("n.jsonl"), &out("s1.jsonl")]);
    assert_ne!(code, 0);
    assert!(err.contains("robot"), "{err}");
    // The scripted hitter has no racket command to put through the arm, and a
    // campaign does not drive a real bus.
    let (code, _, err) = dfc(&[
        "campaign",
        "--scripted",
        "--robot",
        "cora",
        "--sequences",
        "1",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("--scripted"), "{err}");
    let (code, _, err) = dfc(&[
        "campaign",
        "architectures/hitting.toml",
        "--robot",
        "cora",
        "--can",
        "socketcan:can0",
        "--sequences",
        "1",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--can sim"), "{err}");
}

#[test]
fn resume_runs_only_the_missing_sequences_after_a_torn_line() {
    let dir = scratch("campaign-resume");
    let out = |n: &str| dir.join(n).to_str().unwrap().to_owned();
    let args = |o: &str| {
        vec![
            "campaign".to_owned(),
            "--scripted".into(),
            "--inclination".into(),
            "10".into(),
            "--sequences".into(),
            "5".into(),
            "--seed".into(),
            "3".into(),
            "--max-seconds".into(),
            "4".into(),
            "--out".into(),
            o.to_owned(),
        ]
    };
    let refs = |v: &[String]| {
        v.iter()
            .map(String::as_str)
            .collect::<Vec<_>>()
            .join("\u{1}")
    };
    let call = |v: Vec<String>| {
        let joined = refs(&v);
        let a: Vec<&str> = joined.split('\u{1}').collect();
        ok(&a)
    };
    let (full_summary, _) = call(args(&out("full.jsonl")));
    let full = read(&dir.join("full.jsonl"));
    let lines: Vec<&str> = full.lines().collect();
    assert_eq!(lines.len(), 1 + 5 + 1);
    // As a run killed while writing its fourth line would leave it.
    let cut = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        &lines[3][..lines[3].len() / 2]
    );
    std::fs::write(dir.join("cut.jsonl"), &cut).unwrap();
    let mut a = args(&out("cut.jsonl"));
    a.push("--resume".into());
    let (summary, err) = call(a.clone());
    assert!(err.contains("dropping an unfinished last line"), "{err}");
    assert!(err.contains("2 of 5 sequences done"), "{err}");
    assert_eq!(summary, full_summary);
    assert_eq!(read(&dir.join("cut.jsonl")), full);
    // Resuming a finished file runs nothing and writes the same file.
    let (again, err) = call(a);
    assert!(err.contains("5 of 5 sequences done"), "{err}");
    assert_eq!(again, full_summary);
    assert_eq!(read(&dir.join("cut.jsonl")), full);
    // Without --resume an existing file is not overwritten.
    let joined = refs(&args(&out("full.jsonl")));
    let v: Vec<&str> = joined.split('\u{1}').collect();
    let (code, _, err) = dfc(&v);
    assert_eq!(code, 2);
    assert!(err.contains("exists: --resume"), "{err}");
}

#[test]
fn ctrl_c_leaves_a_valid_resumable_file() {
    let dir = scratch("campaign-sigint");
    let path = dir.join("r.jsonl");
    let p = path.to_str().unwrap();
    let args = [
        "campaign",
        "--scripted",
        "--sequences",
        "40",
        "--seed",
        "5",
        "--jobs",
        "1",
        "--max-seconds",
        "20",
        "--out",
        p,
    ];
    let child = Command::new(env!("CARGO_BIN_EXE_dfc"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn dfc");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&path).map_or(0, |t| t.lines().count()) < 3 {
        assert!(
            t0.elapsed().as_secs() < 120,
            "no sequence finished in 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(kill.success());
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume runs the rest"), "{err}");
    let f = ResultsFile::read(&path, false).expect("a valid results file");
    assert!(!f.has_summary);
    let n = f.sequences.len();
    assert!((2..40).contains(&n), "{n} sequences");
    // The finished ones are exactly the first n (one thread, index order).
    assert!(f.sequences.keys().copied().eq(0..n as u64));
    assert_eq!(f.missing().len(), 40 - n);
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = scratch("campaign-bad");
    let s = |n: &str| dir.join(n).to_str().unwrap().to_owned();
    let good = s("good.jsonl");
    ok(&[
        "campaign",
        "--scripted",
        "--sequences",
        "2",
        "--max-seconds",
        "2",
        "--out",
        &good,
    ]);
    let text = read(Path::new(&good));
    let mut lines: Vec<&str> = text.lines().collect();
    lines[2] = "{\"index\": 1, \"seed\": oops}";
    std::fs::write(s("corrupt.jsonl"), lines.join("\n") + "\n").unwrap();
    std::fs::write(s("empty.jsonl"), "").unwrap();
    let other = s("other.jsonl");
    ok(&[
        "campaign",
        "--scripted",
        "--sequences",
        "2",
        "--seed",
        "9",
        "--max-seconds",
        "2",
        "--out",
        &other,
    ]);
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--scripted", "--sequences", "2", "--shard", "2/2"],
            "--shard must be K/M",
        ),
        (
            vec!["--scripted", "--sequences", "2", "--shard", "x"],
            "--shard must be K/M",
        ),
        (vec!["--scripted"], "--sequences N"),
        (vec!["--scripted", "--sequences", "0"], "at least 1"),
        (vec!["--sequences", "2"], "give an architecture file"),
        (
            vec!["--scripted", "--sequences", "2", "--world", "catching"],
            "plane world",
        ),
        (
            vec!["--scripted", "--sequences", "2", "--inclination", "75"],
            "inclination_deg",
        ),
        (
            vec!["--scripted", "--sequences", "2", "--max-seconds", "0"],
            "--max-seconds",
        ),
        (
            vec!["tests/arch/none.toml", "--sequences", "2"],
            "none.toml",
        ),
        (
            vec!["--scripted", "--sequences", "2", "--out", &good],
            "exists",
        ),
        (
            vec![
                "--scripted",
                "--sequences",
                "2",
                "--seed",
                "1",
                "--max-seconds",
                "2",
                "--resume",
                "--out",
                &good,
            ],
            "another campaign (this run vs the file: seed 1 vs 0)",
        ),
        (
            vec![
                "--scripted",
                "--sequences",
                "2",
                "--shard",
                "0/2",
                "--resume",
                "--out",
                &good,
            ],
            "holds shard all, not 0/2",
        ),
        (
            vec![
                "--scripted",
                "--sequences",
                "2",
                "--resume",
                "--out",
                &s("corrupt.jsonl"),
            ],
            "corrupt.jsonl: line 3: not a results line",
        ),
        (vec!["merge", &s("missing.jsonl")], "cannot read"),
        (vec!["merge", &s("corrupt.jsonl")], "line 3"),
        (vec!["merge", &s("empty.jsonl")], "no header line"),
        (vec!["merge", &good, &other], "not of the same campaign"),
        (
            vec!["--scripted", "--sequences", "10000000000"],
            "--sequences 10000000000: a campaign has at most 10000000 sequences",
        ),
        (
            vec!["--scripted", "--sequences", "2", "--jobs", "100000"],
            "at most 1024 threads",
        ),
        (
            vec![
                "--scripted",
                "--sequences",
                "2",
                "--resume",
                "--out",
                "/dev/full",
            ],
            "/dev/full is a character device, not a regular file",
        ),
        (
            vec!["merge", "/dev/zero"],
            "/dev/zero is a character device, not a regular file",
        ),
    ]
    .into_iter()
    .map(|(a, m)| (a.into_iter().map(str::to_owned).collect(), m))
    .collect();
    for (a, want) in cases {
        let mut v = vec!["campaign"];
        v.extend(a.iter().map(String::as_str));
        let (code, _, err) = dfc(&v);
        assert_eq!(code, 2, "{v:?}: {err}");
        assert!(err.contains(want), "{v:?}: expected `{want}` in\n{err}");
        assert!(!err.contains("panicked"), "{v:?}: {err}");
    }
}

#[test]
fn a_resumed_file_ends_in_index_order_and_a_failed_start_leaves_nothing() {
    let dir = scratch("campaign-order");
    let s = |n: &str| dir.join(n).to_str().unwrap().to_owned();
    let args = |out: &str| -> Vec<String> {
        [
            "campaign",
            "--scripted",
            "--sequences",
            "4",
            "--jobs",
            "2",
            "--max-seconds",
            "2",
            "--out",
            out,
        ]
        .map(str::to_owned)
        .to_vec()
    };
    let whole = s("whole.jsonl");
    let v = args(&whole);
    ok(&v.iter().map(String::as_str).collect::<Vec<_>>());
    // What an interrupted run with two threads can leave: a sequence past a gap
    // (3 before 1 and 2 are in).
    let text = read(Path::new(&whole));
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 6, "header, 4 sequences, summary");
    let cut = s("cut.jsonl");
    std::fs::write(&cut, format!("{}\n{}\n{}\n", lines[0], lines[1], lines[4])).unwrap();
    let mut v = args(&cut);
    v.push("--resume".into());
    ok(&v.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(
        read(Path::new(&cut)),
        text,
        "the resumed file is the uninterrupted one"
    );
    // A start that cannot write leaves no file behind to block the rerun.
    let nowhere = s("no-such-dir/r.jsonl");
    let (code, _, err) = dfc(&args(&nowhere)
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot create"), "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// Collects a run's events and counts its steps.
#[derive(Default)]
struct Events(Vec<WorldEvent>, u64);

impl Observer for Events {
    fn on_step(&mut self, _: &Simulation, _: &dyn World) {
        self.1 += 1;
    }
    fn on_events(&mut self, e: &[WorldEvent]) {
        self.0.extend_from_slice(e);
    }
}

#[test]
fn a_sequence_steps_exactly_as_the_lockstep_driver() {
    let plan = compile(ARCH);
    let cfg = campaign_world(None, None, Some(10.0)).unwrap();
    let setup = Setup::new(cfg.clone(), Controller::Plan(&plan), 4.0, 11).unwrap();
    let mut seen = Events::default();
    let s = setup
        .run_observed(2, &AtomicBool::new(false), &mut seen)
        .unwrap();
    assert_eq!(seen.1, s.steps);
    assert!(s.hits >= 1, "{s:?}");
    let mut world = PlaneWorld::new(cfg, s.seed).unwrap();
    let b = bind(&plan, &world).unwrap();
    let mut sim = Simulation::new(&plan, s.seed).unwrap();
    let mut driven = Events::default();
    run_lockstep(&mut sim, &mut world, &b, s.steps, &mut driven).unwrap();
    assert_eq!(seen.0, driven.0);
}

#[test]
fn hit_events_carry_the_racket_the_deviation_and_b_tim() {
    let mut w = open(Some("success"), 1).unwrap();
    // 3.5 s, the scenario's duration: the lossy hit's ball is back at ~3.8 s.
    let p = play(&mut w, 0.02, 3.5, true).unwrap();
    let hits: Vec<&WorldEvent> = p.hits().collect();
    assert_eq!(hits.len(), 1, "{:?}", p.events);
    let h = hits[0].hit().unwrap();
    let dev = h.deviation_mm;
    // The deviation is the ball's offset from the racket centre along the face.
    let t = h.racket_phi_deg.to_radians();
    let along = (h.x - h.racket_x) * -t.sin() + (h.y - h.racket_y) * t.cos();
    assert!((dev - along * 1000.0).abs() < 1e-9, "{h:?}");
    assert!(dev.abs() < 55.0, "within the racket: {dev} mm");
    let b = h.b_tim.expect("a prediction before the hit");
    assert!((0.0..0.1).contains(&b), "b_tim at the hit {b}");
    assert!(h.v_in[1] < 0.0 && h.v_out[1] > 0.0);
    assert_eq!(w.duration(), Some(3.5));
}

#[test]
fn a_ball_lost_in_a_safety_margin_is_reinjected() {
    let mut cfg = PlaneConfig::load(None, Some("throw")).unwrap();
    cfg.launch.x = dfc::world::plane::config::Draw::Fixed(0.44);
    cfg.launch.angle_deg = dfc::world::plane::config::Draw::Fixed(90.0);
    cfg.launch.speed = dfc::world::plane::config::Draw::Fixed(0.5);
    cfg.launch.margin_reinject = true;
    let mut w = PlaneWorld::new(cfg.clone(), 1).unwrap();
    let park = [-0.38, -0.15, 1.66];
    let mut ev = Vec::new();
    while w.time() < 8.0 {
        w.act(&park);
        w.advance(0.02).unwrap();
        w.drain_events(&mut ev);
    }
    let names: Vec<&str> = ev.iter().map(|e| e.name()).collect();
    assert_eq!(
        &names[..4],
        ["launched", "reinjected", "launched", "reinjected"],
        "{ev:?}"
    );
    assert!(!names.contains(&"lost"));
    assert!(w.reinjections() >= 2);
    let EventKind::Plane(PlaneEvent::Reinjected { x_cross: x, .. }) = ev[1].kind else {
        panic!("a re-injection: {:?}", ev[1]);
    };
    assert!(x > 0.38, "{x}");
    // The same ball lost in the hitting region is a loss, and without
    // re-injection a margin loss is one too.
    cfg.launch.margin_reinject = false;
    let mut w = PlaneWorld::new(cfg, 1).unwrap();
    let mut ev = Vec::new();
    while w.time() < 4.0 {
        w.act(&park);
        w.advance(0.02).unwrap();
        w.drain_events(&mut ev);
    }
    assert!(ev.iter().any(|e| e.name() == "lost"), "{ev:?}");
}

#[test]
fn plane_scenarios_tell_their_story_with_the_scripted_hitter() {
    let story = |name: &str| {
        let mut w = open(Some(name), 1).unwrap();
        let d = w
            .duration()
            .unwrap_or_else(|| panic!("{name}: no duration"));
        let p = play(&mut w, 0.02, d, false).unwrap();
        let ev: Vec<(f64, String)> = p
            .events
            .iter()
            .map(|e| (e.t, e.name().to_owned()))
            .collect();
        eprintln!("{name} ({d} s): {ev:?}");
        ev
    };
    let names = |ev: &[(f64, String)]| ev.iter().map(|e| e.1.clone()).collect::<Vec<_>>();
    // side: the stroke rule brings the ball to the middle in a few hits.
    let side = story("side");
    assert!(
        side.iter().filter(|e| e.1 == "hit").count() >= 4,
        "{side:?}"
    );
    // success: one hit, and the run ends before the ball comes back.
    assert_eq!(names(&story("success")), ["launched", "hit"]);
    // reactivate: a weak hit, the ball is back within 2 s and hit again.
    let ev = story("reactivate");
    let hits: Vec<f64> = ev.iter().filter(|e| e.1 == "hit").map(|e| e.0).collect();
    assert!(hits.len() >= 2, "{ev:?}");
    assert!(hits[1] - hits[0] < 2.0, "{hits:?}");
    // The first hit returns less than half the speed of a success hit.
    for name in ["reflect", "deviate", "multi"] {
        let ev = story(name);
        let first = ev
            .iter()
            .position(|e| e.1 == "reflected" || e.1 == "deviated");
        let hit = ev.iter().position(|e| e.1 == "hit");
        assert!(first.is_some(), "{name}: {ev:?}");
        if let Some(h) = hit {
            assert!(first < Some(h), "{name}: perturbed before the hit: {ev:?}");
        }
    }
}

#[test]
fn free_flight_agrees_with_rapier_stepping() {
    // Closed-form sub-steps between contacts move the ball as rapier does to its
    // f32 precision (0.2 mm over 1.5 s at 600 Hz, docs/plane.md): the first hit
    // comes within a sub-step or two. A rally then diverges as any perturbation
    // makes it (the swing's timing shifts by a sub-step, the hit's outgoing
    // velocity by a few mm/s), so only its length is compared.
    for (incl, seed) in [(5.0, 1), (10.0, 2)] {
        let run = |free: bool| {
            let mut cfg = PlaneConfig::load(None, None).unwrap();
            cfg.plane.inclination_deg = incl;
            cfg.physics.free_flight = free;
            // The lossless world the comparison was made in (docs/plane.md, "Speed"):
            // with lossy contacts a rally diverges sooner after the first hit.
            cfg.ball.restitution = 1.0;
            cfg.plane.border_restitution = 1.0;
            cfg.racket.restitution = 1.0;
            cfg.ball.rolling_resistance = 0.0;
            let mut w = PlaneWorld::new(cfg, seed).unwrap();
            let p = play(&mut w, 0.02, 20.0, true).unwrap();
            (p.events, w.physics_step_counts())
        };
        let (fast, counts) = run(true);
        let (exact, rapier_only) = run(false);
        eprintln!(
            "{incl}°: free flight on {} of {} sub-steps (rapier {} vs {})",
            counts[1],
            counts[0] + counts[1],
            counts[0],
            rapier_only[0]
        );
        assert!(counts[1] > 20 * counts[0], "{counts:?}");
        let hit = |e: &[WorldEvent]| e.iter().find(|e| e.hit().is_some()).cloned().unwrap();
        let (a, b) = (hit(&fast), hit(&exact));
        let dx = (a.hit().unwrap().x - b.hit().unwrap().x).abs();
        eprintln!(
            "{incl}°: first hit {:.4} s vs {:.4} s, x differs by {dx:.4} m",
            a.t, b.t
        );
        assert!((a.t - b.t).abs() < 0.004 && dx < 0.001, "{a:?} vs {b:?}");
        let n = |e: &[WorldEvent]| e.iter().filter(|e| e.hit().is_some()).count() as i64;
        assert!(
            (n(&fast) - n(&exact)).abs() <= 1,
            "{} vs {} hits",
            n(&fast),
            n(&exact)
        );
    }
}

#[test]
fn bad_scenario_durations_and_restitutions_are_named() {
    let dir = scratch("campaign-bad-scenario");
    for (text, key) in [
        ("duration = -1.0\n", "`duration`"),
        ("duration = nan\n", "`duration`"),
        ("duration = \"long\"\n", "duration"),
        ("racket_restitution = 2.0\n", "`racket.restitution`"),
    ] {
        let p = dir.join("s.toml");
        std::fs::write(&p, text).unwrap();
        let e = PlaneConfig::load(None, p.to_str()).expect_err(text);
        assert!(e.message().contains(key), "{text}: {}", e.message());
        assert!(e.message().contains("s.toml"), "{text}: {}", e.message());
    }
}

#[test]
fn a_failing_sequence_is_recorded_and_the_campaign_goes_on() {
    // `ball.x` is NaN while the ball is not tracked (the first 0.3 s): with a hold
    // of 2 steps the stale-sensor policy stops every sequence.
    let dir = scratch("campaign-fail");
    let text = std::fs::read_to_string(repo(ARCH)).unwrap()
        + "\n[sensor.\"ball.x\"]\nunit = \"m\"\nhold = 2\n";
    let arch = dir.join("stale.toml");
    std::fs::write(&arch, text).unwrap();
    let out = dir.join("r.jsonl");
    let (code, stdout, err) = dfc(&[
        "campaign",
        arch.to_str().unwrap(),
        "--sequences",
        "3",
        "--max-seconds",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("3 failed"), "{stdout}");
    assert!(err.contains("failed: sensor `ball.x`"), "{err}");
    let f = ResultsFile::read(&out, false).unwrap();
    for s in f.sequences.values() {
        assert_eq!(s.end, End::Failed);
        assert!(s.error.as_deref().unwrap().contains("ball.x"), "{s:?}");
        assert_eq!(s.seed, dfc::campaign::seed::sequence_seed(0, s.index));
    }
}
