//! Trace recording and reading: round trips, encodings, selection, files cut short.

use std::path::PathBuf;

use dfc::trace::{ChannelSpec, Compression, Encoding, Group, Metadata, Options, Recorder, Trace};

fn tmp(name: &str) -> PathBuf {
    crate::common::scratch_path("trace", name)
}

fn meta() -> Metadata {
    Metadata {
        dfc_version: "0.1.0".into(),
        architecture: "catch".into(),
        sources: vec![
            ("arch/catch.toml".into(), "[node.a]\ntau = 0.1\n".into()),
            ("arch/mod.toml".into(), "# module\n".into()),
        ],
        source_hash: 0xdead_beef_0123_4567,
        seed: Some(42),
        dt: 0.02,
        world: "catching".into(),
        scenario: "reflect".into(),
        command_line: vec!["dfc".into(), "run".into(), "arch/catch.toml".into()],
    }
}

fn specs() -> Vec<ChannelSpec> {
    vec![
        ChannelSpec::scalar("mtc.int", "1", Group::NODE),
        ChannelSpec::scalar("mtc.cos", "1", Group::NODE),
        ChannelSpec::vector("perc.field", 5, -1.0, 1.0),
        ChannelSpec::scalar(
            "ball.x",
            "m",
            Group::Element(dfc::plan::ElementKind::Sensor),
        ),
    ]
}

/// Record `steps` steps of a deterministic signal; returns the values written.
fn write(path: &std::path::Path, options: Options, steps: usize) -> Vec<[f64; 8]> {
    let mut rec = Recorder::create(path, &meta(), specs(), options).unwrap();
    let mut all = Vec::new();
    for k in 0..steps {
        let t = k as f64 * 0.02;
        let s: [f64; 8] = [
            (t * 3.0).sin(),
            -1.0 + t,
            0.1 * k as f64,
            -0.5,
            f64::NAN,
            2.0,
            1e-3 * k as f64,
            1.0 / (1.0 + t),
        ];
        rec.record(t, |i| match i {
            0 => &s[0..1],
            1 => &s[1..2],
            2 => &s[2..7],
            _ => &s[7..8],
        })
        .unwrap();
        if k == 10 {
            rec.world_event(&dfc::world::WorldEvent::new(
                t,
                dfc::world::EventKind::Other {
                    name: "launched".into(),
                    detail: "v = 3 m/s".into(),
                },
            ))
            .unwrap();
        }
        all.push(s);
    }
    rec.finish().unwrap();
    all
}

#[test]
fn json_round_trip_keeps_values_metadata_and_events() {
    let p = tmp("rt.mcap");
    let written = write(&p, Options::default(), 100);
    let tr = Trace::open(&p).unwrap();
    assert!(tr.truncated().is_none());
    assert_eq!(tr.metadata, meta());
    let names: Vec<&str> = tr.channels.iter().map(|c| c.spec.name.as_str()).collect();
    assert_eq!(names, ["mtc.int", "mtc.cos", "perc.field", "ball.x"]);
    assert_eq!(tr.channels[2].spec, specs()[2]);
    assert_eq!(tr.channels[3].spec.unit, "m");
    for c in &tr.channels {
        assert_eq!(c.len(), 100);
    }
    let f = tr.channel("perc.field").unwrap();
    for (k, s) in written.iter().enumerate() {
        assert_eq!(tr.channels[0].sample(k), &s[0..1]);
        assert_eq!(f.times[k], k as f64 * 0.02);
        let v = f.sample(k);
        assert_eq!(v[0], s[2]);
        assert!(v[2].is_nan(), "NaN is written as null and read back as NaN");
        assert_eq!(v[4], s[6]);
    }
    assert_eq!(tr.events.len(), 1);
    assert_eq!(tr.events[0].name, "launched");
    assert_eq!(tr.events[0].source, "world");
    assert_eq!(tr.events[0].detail, "v = 3 m/s");
    assert!((tr.events[0].t - 0.2).abs() < 1e-12);
}

#[test]
fn json_messages_are_what_foxglove_reads() {
    let p = tmp("fox.mcap");
    write(&p, Options::default(), 3);
    let bytes = std::fs::read(&p).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let mut seen = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let schema = m.channel.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(m.channel.message_encoding, "json");
        match m.channel.topic.as_str() {
            "perc.field" => {
                assert_eq!(v["values"].as_array().unwrap().len(), 5);
                assert_eq!(v["min"], -1.0);
                assert_eq!(v["max"], 1.0);
            }
            "events" => {}
            _ => assert!(v["value"].is_number(), "{v}"),
        }
        assert!(v["t"].is_number());
        seen += 1;
    }
    assert_eq!(seen, 12);
    assert!(!summary.chunk_indexes.is_empty(), "chunked");
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
}

#[test]
fn binary_encoding_is_f32_and_smaller() {
    let pj = tmp("enc.json.mcap");
    let pb = tmp("enc.bin.mcap");
    let written = write(&pj, Options::default(), 400);
    // The encodings compared under the same compression (JSON's default, zstd).
    write(
        &pb,
        Options {
            encoding: Encoding::Binary,
            compression: Some(Compression::Zstd),
            ..Options::default()
        },
        400,
    );
    let tb = Trace::open(&pb).unwrap();
    assert!(tb.truncated().is_none());
    for (k, s) in written.iter().enumerate() {
        let v = tb.channels[2].sample(k);
        assert_eq!(v[0], s[2] as f32 as f64);
        assert!(v[2].is_nan());
        assert_eq!(tb.channels[2].times[k], k as f64 * 0.02, "time kept as f64");
    }
    let sj = std::fs::metadata(&pj).unwrap().len();
    let sb = std::fs::metadata(&pb).unwrap().len();
    assert!(sb < sj, "binary {sb} B, json {sj} B");
}

/// Every compression reads back to the same values; the compact encoding's
/// default is no compression; on this smooth (compressible) signal zstd beats
/// LZ4 beats none.
#[test]
fn every_compression_reads_back_the_same() {
    let size = |name: &str, encoding, compression| {
        let p = tmp(name);
        write(
            &p,
            Options {
                encoding,
                compression,
                ..Options::default()
            },
            400,
        );
        (
            Trace::open(&p).unwrap(),
            std::fs::metadata(&p).unwrap().len(),
        )
    };
    for encoding in [Encoding::Binary, Encoding::Json] {
        let (reference, _) = size("c-ref.mcap", encoding, Some(Compression::Uncompressed));
        let mut sizes = Vec::new();
        for c in [
            Compression::Uncompressed,
            Compression::Lz4,
            Compression::Zstd,
        ] {
            let (t, n) = size(&format!("c-{c:?}.mcap"), encoding, Some(c));
            assert!(t.truncated().is_none());
            for (a, b) in t.channels.iter().zip(&reference.channels) {
                assert_eq!(a.times, b.times, "{encoding:?} {c:?} {}", a.spec.name);
                let same = a.values.iter().zip(&b.values);
                assert!(
                    same.clone()
                        .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
                );
                assert_eq!(a.values.len(), b.values.len());
            }
            assert_eq!(t.events, reference.events);
            sizes.push(n);
        }
        assert!(
            sizes[2] < sizes[1] && sizes[1] < sizes[0],
            "{encoding:?}: {sizes:?}"
        );
        let (_, default) = size("c-default.mcap", encoding, None);
        let expected = match encoding {
            Encoding::Binary => sizes[0],
            Encoding::Json => sizes[2],
        };
        assert_eq!(default, expected, "{encoding:?}: the default compression");
    }
}

#[test]
fn select_and_every() {
    let p = tmp("sel.mcap");
    write(
        &p,
        Options {
            select: vec!["mtc.*".into()],
            every: 4,
            ..Options::default()
        },
        100,
    );
    let tr = Trace::open(&p).unwrap();
    let names: Vec<&str> = tr.channels.iter().map(|c| c.spec.name.as_str()).collect();
    assert_eq!(names, ["mtc.int", "mtc.cos"]);
    assert_eq!(tr.channels[0].len(), 25);
    assert!((tr.channels[0].times[1] - 0.08).abs() < 1e-12);
    assert_eq!(tr.events.len(), 1, "events are always recorded");
}

#[test]
fn wrong_length_is_an_error_not_a_panic() {
    let p = tmp("len.mcap");
    let mut rec = Recorder::create(&p, &meta(), specs(), Options::default()).unwrap();
    let short = [0.0; 2];
    let e = rec.record(0.0, |_| &short[..]).unwrap_err();
    assert!(e.to_string().contains("expected 1 values, got 2"), "{e}");
}

#[test]
fn a_file_cut_short_reads_up_to_the_cut() {
    let p = tmp("cut.mcap");
    write(
        &p,
        Options {
            flush_every: 10,
            ..Options::default()
        },
        200,
    );
    let bytes = std::fs::read(&p).unwrap();
    let full = Trace::from_bytes(&bytes, "full").unwrap();
    let total: usize = full.channels.iter().map(|c| c.len()).sum();
    assert_eq!(total, 800);
    let mut last_count = 0;
    let mut partial_seen = false;
    for frac in [0.02, 0.1, 0.3, 0.5, 0.7, 0.9, 0.97] {
        let cut = (bytes.len() as f64 * frac) as usize;
        let tr = Trace::from_bytes(&bytes[..cut], "cut").expect("a cut file still opens");
        let info = tr.truncated().expect("reported as cut short");
        let n: usize = tr.channels.iter().map(|c| c.len()).sum();
        assert_eq!(info.messages, n);
        assert!(n >= last_count, "more bytes never read fewer messages");
        assert!(n <= total);
        if n > 0 && n < total {
            partial_seen = true;
            // What was read is exactly the beginning of the full trace.
            let c = &tr.channels[0];
            assert_eq!(c.times[..], full.channels[0].times[..c.len()]);
            assert!(info.last_time > 0.0);
            assert!(info.to_string().contains("read"), "{info}");
        }
        last_count = n;
    }
    assert!(partial_seen, "some cut keeps part of the data");
    // A cut after the last chunk (inside the summary) keeps everything.
    let tail_cut = Trace::from_bytes(&bytes[..bytes.len() - 10], "tail").unwrap();
    assert!(tail_cut.truncated().is_some());
    assert_eq!(
        tail_cut.channels.iter().map(|c| c.len()).sum::<usize>(),
        total
    );
    assert_eq!(tail_cut.metadata, meta());
    // An empty file is an empty, truncated trace; a non-MCAP file is an error.
    assert!(
        Trace::from_bytes(&bytes[..3], "x")
            .unwrap()
            .truncated()
            .is_some()
    );
    assert!(Trace::from_bytes(b"hello world", "x").is_err());
}

#[test]
fn a_recorder_dropped_mid_run_leaves_a_readable_file() {
    let p = tmp("drop.mcap");
    {
        let mut rec = Recorder::create(&p, &meta(), specs(), Options::default()).unwrap();
        let s = [0.5; 5];
        for k in 0..30 {
            rec.record(k as f64 * 0.02, |i| if i == 2 { &s[..] } else { &s[..1] })
                .unwrap();
        }
        // Dropped without finish (an error path returned early).
    }
    let tr = Trace::open(&p).unwrap();
    assert_eq!(tr.channels[0].len(), 30);
}

#[test]
fn the_catching_plan_gives_one_channel_per_element() {
    let plan = dfc::compile(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/architectures/catching.toml"
    ))
    .expect("catching architecture compiles");
    let chans = ChannelSpec::for_plan(&plan);
    let n = plan.nodes.len()
        + plan.fields.len()
        + plan.readouts.len()
        + 6 * plan.timings.len()
        + plan.sensors.len()
        + plan.motors.len();
    assert_eq!(chans.len(), n);
    let (spec, src) = &chans[0];
    assert_eq!(spec.name, plan.nodes[0].name);
    assert_eq!(
        *src,
        dfc::trace::ChannelSource::Node(dfc::plan::NodeId::new(0))
    );
    let f = &plan.fields[1];
    let (spec, src) = &chans[plan.nodes.len() + 1];
    assert_eq!(spec.name, f.name);
    assert_eq!(spec.kind.len(), f.len());
    assert_eq!(
        *src,
        dfc::trace::ChannelSource::Field {
            index: dfc::plan::FieldId::new(1),
            offset: f.offset,
            len: f.len()
        }
    );
    let names: Vec<&str> = chans.iter().map(|(s, _)| s.name.as_str()).collect();
    let t = &plan.timings[0].name;
    assert!(names.contains(&format!("{t}.half_cycle").as_str()));
    assert!(names.contains(&plan.sensors[0].name.as_str()));
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), names.len(), "channel names are unique");
    let meta = Metadata::for_plan(&plan);
    assert_eq!(meta.source_hash, plan.source_hash());
    assert!(meta.sources.len() > 1, "modules included");
}

/// A recording process killed outright (no unwinding, no `finish`, as after
/// SIGKILL or a hard crash) leaves every flushed chunk readable. The test runs
/// itself as the child process.
#[test]
fn a_killed_recording_process_leaves_a_readable_file() {
    const CHILD: &str = "DFC_TRACE_KILL_CHILD";
    if let Ok(path) = std::env::var(CHILD) {
        let mut rec = Recorder::create(
            std::path::Path::new(&path),
            &meta(),
            specs(),
            Options {
                flush_every: 20,
                ..Options::default()
            },
        )
        .unwrap();
        let start = std::time::Instant::now();
        let mut k = 0u64;
        while start.elapsed().as_secs() < 60 {
            let t = k as f64 * 0.02;
            let s = [t.sin(), t.cos(), t, 0.5 * t, -t, 1.0, 2.0];
            rec.record(t, |i| if i == 2 { &s[..5] } else { &s[5..6] })
                .unwrap();
            k += 1;
        }
        return;
    }
    let path = tmp("killed.mcap");
    let _ = std::fs::remove_file(&path);
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "trace::a_killed_recording_process_leaves_a_readable_file",
            "--nocapture",
        ])
        .env(CHILD, &path)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while std::fs::metadata(&path).map_or(0, |m| m.len()) < 100_000 {
        assert!(start.elapsed().as_secs() < 30, "child recorded too little");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let tr = Trace::open(&path).unwrap();
    let info = tr.truncated().expect("a killed run has no footer");
    assert!(info.messages > 1000, "{info}");
    assert_eq!(tr.metadata, meta());
    let c = &tr.channels[0];
    // Every step that was read is complete and in order.
    assert!(c.times.windows(2).all(|w| w[1] > w[0]));
    for ch in &tr.channels[1..] {
        assert!(ch.len() + 1 >= c.len() && ch.len() <= c.len() + 1);
    }
}

/// A full disk is an error that names the cause (`/dev/full` refuses the first
/// write; the writer thread's own errors are tested in `trace::writer`).
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_is_an_error_that_says_so() {
    let p = std::path::Path::new("/dev/full");
    if !p.exists() {
        eprintln!("SKIPPED: no /dev/full");
        return;
    }
    for encoding in [Encoding::Binary, Encoding::Json] {
        let options = Options {
            encoding,
            ..Options::default()
        };
        let msg = match Recorder::create(p, &meta(), specs(), options) {
            Ok(mut rec) => {
                let s = [0.5; 5];
                let first = (0..10_000).find_map(|k| {
                    rec.record(k as f64 * 0.02, |i| if i == 2 { &s[..] } else { &s[..1] })
                        .err()
                });
                first.or(rec.finish().err()).expect("refused").to_string()
            }
            Err(e) => e.to_string(),
        };
        assert!(msg.starts_with("/dev/full:"), "{msg}");
        assert!(msg.contains("No space left on device"), "{msg}");
    }
}

#[test]
fn world_events_keep_their_typed_form_in_both_encodings() {
    use dfc::world::event::{Hit, PlaneEvent};
    use dfc::world::{EventKind, WorldEvent};
    let hit = Hit {
        x: 0.012345678,
        y: 0.03,
        racket_x: 0.01,
        racket_y: 0.002,
        racket_phi_deg: 88.5,
        placed_x: 0.011,
        placed_y: -0.001,
        deviation_mm: 2.3456789,
        b_tim: Some(-0.0123),
        face_speed: 0.21,
        speed_in: 0.7,
        speed_out: 0.61,
        v_in: [0.1, -0.69],
        v_out: [0.05, 0.6],
        turn_rate_deg: -21.5,
        peak_turn_rate_deg: 24.0,
    };
    let events = [
        WorldEvent::new(0.5, PlaneEvent::Hit(hit)),
        WorldEvent::new(
            0.9,
            PlaneEvent::Lost {
                x: 0.1,
                x_cross: None,
            },
        ),
    ];
    for encoding in [Encoding::Json, Encoding::Binary] {
        let p = tmp(&format!("typed-{encoding:?}.mcap"));
        let mut rec = Recorder::create(
            &p,
            &meta(),
            specs(),
            Options {
                encoding,
                ..Options::default()
            },
        )
        .unwrap();
        for e in &events {
            rec.world_event(e).unwrap();
        }
        rec.finish().unwrap();
        let tr = Trace::open(&p).unwrap();
        let read: Vec<Option<EventKind>> = tr.events.iter().map(|e| e.world.clone()).collect();
        let want: Vec<Option<EventKind>> = events.iter().map(|e| Some(e.kind.clone())).collect();
        assert_eq!(read, want, "{encoding:?}: full precision, not the text's");
        assert_eq!(tr.events[0].detail, events[0].detail(), "{encoding:?}");
        assert_eq!(tr.events[1].name, "lost");
    }
}
