//! What a new user meets first (issue 13): the checks that need more than one
//! diagnostic or none to show, beside the one-diagnostic cases of the bad corpus.

use std::path::Path;

use dfc::compile::{Diagnostics, check_source};
use dfc::diag::Code;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Check `text` as if it were `tests/bad/NAME`.
fn check(name: &str, text: &str) -> Diagnostics {
    let path = Path::new(ROOT).join("tests/bad").join(name);
    check_source(&path, text.to_string(), None).1
}

fn codes(d: &Diagnostics) -> Vec<Code> {
    d.items.iter().map(|d| d.code).collect()
}

const HEAD: &str = "[architecture]\nname = \"u\"\ndt = 0.02\n";

#[test]
fn a_self_sustained_node_started_above_threshold_is_not_never_active() {
    // The case: input 3 + h −5 = −2, self 4, init 1: −u − 2 + 4 f(u) > 0
    // at u = 1, so the node holds itself near 2.
    let d = check(
        "inline.toml",
        &format!("{HEAD}[node.task]\ninput = 3.0\nself = 4.0\ninit = 1.0\n"),
    );
    assert!(d.items.is_empty(), "{}", d.render());
    // Started at rest it cannot ignite (f(0) = 1/2: 4 · 1/2 − 2 = 0), and the
    // message says why with numbers a person writes.
    let d = check(
        "inline.toml",
        &format!(
            "{HEAD}[node.task]\ninput = 3.2\nself = 3.0\nh = -5.0\n[node.other]\ninput = 3.0\nh = -4.8\n"
        ),
    );
    let r = d.render();
    assert_eq!(codes(&d), [Code::NeverActive, Code::NeverActive], "{r}");
    assert!(r.contains("its largest possible input is -1.8"), "{r}");
    assert!(!r.contains("99999"), "{r}");
    assert!(
        r.contains("started above threshold (init > 0) it would sustain itself"),
        "{r}"
    );
    // A field's lateral excitation counts too: h −5 + 4.5 = −0.5 with c_exc 5
    // ignites (−u − 0.5 + 5 f(u) > 0 all the way up); without it, it would not.
    let d = check(
        "inline.toml",
        &format!(
            "{HEAD}[dimension.x]\nrange = [0.0, 1.0]\nsamples = 21\n[field.f]\nover = \"x\"\nkernel = {{ c_exc = 5.0, sigma = 2.0 }}\ninputs = [{{ constant = 4.5 }}]\n"
        ),
    );
    assert!(d.items.is_empty(), "{}", d.render());
}

#[test]
fn units_follow_selects_readouts_and_timing_systems() {
    // The select's unit comes from its readout (over a dimension in m); the
    // timing system's from its target (the select); its x then feeds a motor in rad.
    let text = format!(
        "{HEAD}[sensor.\"arm.x\"]\nunit = \"m\"\n[dimension.x]\nrange = [0.0, 1.0]\nsamples = 11\nunit = \"m\"\n\
         [field.f]\nover = \"x\"\ninputs = [{{ constant = 6.0 }}]\n[readout.at]\nfield = \"f\"\n\
         [node.go]\ninput = 6.0\n[select.target]\ncases = [{{ when = \"go\", value = \"at\" }}]\ndefault = \"t.x\"\n\
         [timing.t]\nrule = \"fixed\"\nc_post = 0.0\nc_hopf = \"go\"\ntarget = \"target\"\ncurrent = \"arm.x\"\npost = 0.25\nhalf_cycle = 1.0\n\
         [motor.\"arm.phi\"]\nunit = \"rad\"\nfrom = \"t.x\"\n"
    );
    let d = check("inline.toml", &text);
    let r = d.render();
    assert_eq!(codes(&d), [Code::UnitMismatch], "{r}");
    assert!(
        r.contains("motor 'arm.phi' takes 'rad' but is sent a signal in 'm'"),
        "{r}"
    );
    // In m, it checks clean; without units nothing is checked.
    let d = check("inline.toml", &text.replace("\"rad\"", "\"m\""));
    assert!(d.items.is_empty(), "{}", d.render());
    let d = check("inline.toml", &text.replace("unit = \"rad\"\n", ""));
    assert!(d.items.is_empty(), "{}", d.render());
}

#[test]
fn near_compares_one_unit() {
    let d = check(
        "inline.toml",
        &format!(
            "{HEAD}[sensor.a]\nunit = \"m\"\n[sensor.b]\nunit = \"s\"\n[node.n]\ninput = 6.0\ninputs = [{{ near = \"a\", to = \"b\", within = 0.1, weight = 1.0 }}]\n"
        ),
    );
    let r = d.render();
    assert_eq!(codes(&d), [Code::UnitMismatch], "{r}");
    assert!(
        r.contains("'near' compares a signal in 'm' with one in 's'"),
        "{r}"
    );
}

#[test]
fn unknown_units_list_the_known_ones() {
    let d = check(
        "inline.toml",
        &format!("{HEAD}[dimension.x]\nrange = [0.0, 1.0]\nsamples = 11\nunit = \"furlong\"\n"),
    );
    let r = d.render();
    assert_eq!(codes(&d), [Code::UnknownUnit], "{r}");
    assert!(r.contains("known units: 1, m, cm"), "{r}");
}

#[test]
fn a_syntax_error_does_not_hide_the_other_tables() {
    let d = check(
        "inline.toml",
        &format!("{HEAD}[node.a]\ntau = = 1\n[node.b]\ntua = 1.0\nhh = 2\n[node.c]\nbeta = true\n"),
    );
    let r = d.render();
    let c = codes(&d);
    assert!(c.contains(&Code::TomlSyntax), "{r}");
    assert_eq!(
        c.iter().filter(|&&c| c == Code::UnknownKey).count(),
        2,
        "{r}"
    );
    assert!(c.contains(&Code::TypeMismatch), "{r}");
    assert!(
        r.contains("did you mean 'tau'?") && r.contains("did you mean 'h'?"),
        "{r}"
    );
}

#[test]
fn every_unknown_key_is_reported_and_the_rest_still_checked() {
    let d = check(
        "inline.toml",
        &format!("{HEAD}[node.a]\ntua = 1.0\nhh = 2\nslef = 4.0\ntau = -1.0\n"),
    );
    let r = d.render();
    assert_eq!(
        codes(&d),
        [
            Code::BadTau,
            Code::UnknownKey,
            Code::UnknownKey,
            Code::UnknownKey
        ],
        "{r}"
    );
}

#[test]
fn a_table_written_twice_names_both_places() {
    let d = check(
        "inline.toml",
        &format!("{HEAD}[node.task]\ninput = 6.0\n[node.task]\nself = 4.0\n"),
    );
    let r = d.render();
    assert_eq!(codes(&d), [Code::DuplicateName], "{r}");
    assert!(
        r.contains("inline.toml:6:7") && r.contains("inline.toml:4:1"),
        "{r}"
    );
    assert!(r.contains("first defined here"), "{r}");
}

#[test]
fn an_unbound_parameter_does_not_mask_the_rest() {
    // The unbound parameter, and a mistake elsewhere in the entry file that only
    // the checker sees: both, and nothing about the elements that used it.
    let text = format!(
        "{HEAD}[use.m]\nmodule = \"modules/good.toml\"\nbind = {{ src = \"c\" }}\n[node.b]\ntau = -1.0\ninput = 6.0\n[node.c]\ninput = 6.0\n[[couple]]\nfrom = \"c\"\nto = \"bb\"\nweight = 1.0\n"
    );
    let d = check("inline.toml", &text);
    let r = d.render();
    assert_eq!(
        codes(&d),
        [Code::UnboundParam, Code::BadTau, Code::UnknownElement],
        "{r}"
    );
    assert!(r.contains("did you mean 'b'?"), "{r}");
}

#[test]
fn warnings_are_shown_beside_errors() {
    let d = check(
        "inline.toml",
        &format!("{HEAD}[node.a]\nself = 4.0\n[node.b]\ntau = -1.0\ninput = 6.0\n"),
    );
    let r = d.render();
    assert_eq!(codes(&d), [Code::NeverActive, Code::BadTau], "{r}");
    assert!(r.contains("1 error, 1 warning"), "{r}");
}

#[test]
fn module_files_check_as_modules() {
    for m in [
        "eb.toml",
        "higher_eb.toml",
        "movement_module.toml",
        "drive.toml",
    ] {
        let path = Path::new(ROOT).join("architectures/lib").join(m);
        let (compiled, d) = dfc::compile::check_file(&path, None);
        assert!(d.items.is_empty(), "{m}:\n{}", d.render());
        assert!(compiled.is_none(), "a module has no plan");
        let e = dfc::compile::compile(&path).expect_err("nothing to run");
        assert_eq!(codes(&e), [Code::MissingHeader], "{}", e.render());
    }
}

#[test]
fn a_sensor_drives_a_cos_through_the_use_site_inputs() {
    // tests/arch/reach_grasp.toml: the touch sensor enters grasp's CoS field from
    // the use site, sub-threshold alone; the scenario's duration ends the run.
    let _turn = crate::common::wall_clock_turn();
    let (code, _, err) = crate::common::dfc(&["check", "tests/arch/reach_grasp.toml"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "{err}");
    let out = crate::common::scratch_path("usability", "reach_grasp.mcap");
    let (code, stdout, err) = crate::common::dfc(&[
        "run",
        "tests/arch/reach_grasp.toml",
        "--world",
        "null",
        "--scenario",
        "tests/arch/reach_grasp/touch.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(
        format!("{stdout}{err}").contains("125 steps"),
        "{stdout}{err}"
    );
    let (code, events, err) = crate::common::dfc(&["events", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let on = |what: &str| -> f64 {
        let line = events
            .lines()
            .find(|l| l.ends_with(&format!("  {what}  on")))
            .unwrap_or_else(|| panic!("{what} never on:\n{events}"));
        line.trim_start_matches("t = ")
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (reach, grasp_int, grasp) = (on("reach.cos"), on("grasp.int"), on("grasp.cos"));
    assert!(
        reach > 0.5 && reach < 1.2,
        "reach done at {reach}\n{events}"
    );
    assert!(grasp_int > reach, "grasp starts after the reach\n{events}");
    // The touch arrives at 1.5 s: the CoS waits for it, then fires within 0.1 s.
    assert!(
        grasp > 1.5 && grasp < 1.6,
        "grasp done at {grasp}\n{events}"
    );
}
