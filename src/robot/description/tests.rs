use super::*;

fn shipped() -> String {
    CORA.to_owned()
}

fn check(text: &str) -> Diagnostics {
    check_source("t.toml", text.to_string()).1
}

#[test]
fn the_shipped_cora_file_is_clean() {
    let (r, d) = check_source("robots/cora.toml", CORA.to_owned());
    assert!(d.items.is_empty(), "{}", d.render());
    let r = r.expect("robot");
    assert_eq!(r.name, "cora");
    assert_eq!(r.bitrate, 1_000_000);
    let ids: Vec<u8> = r.joints.iter().map(|j| j.module.get()).collect();
    assert_eq!(ids, [3, 4, 5, 6, 15, 21, 7, 8]);
    assert!((r.racket_diameter - 0.105).abs() < 1e-12);
    assert!((r.kinematics.beta.to_degrees() - 102.5).abs() < 1e-9);
    assert!(is_robot_text(&shipped()));
    assert!(!is_robot_text("[architecture]\nname = \"x\"\n"));
}

#[test]
fn mistakes_are_located_with_a_code_and_a_hint() {
    let base = shipped();
    let cases: Vec<(String, Code, &str)> = vec![
        (
            base.replacen("module = 15", "module = 5", 1),
            Code::RobotDuplicateModule,
            "5",
        ),
        (
            base.replacen("module = 15", "module = 40", 1),
            Code::RobotModuleId,
            "40",
        ),
        (
            base.replacen("bitrate = 1000000", "bitrate = 450000", 1),
            Code::RobotBitrate,
            "450000",
        ),
        (
            base.replacen("min = -3.14159", "min = 4.0", 1),
            Code::RobotLimits,
            "4.0",
        ),
        (
            base.replacen("velocity = 5.0 ", "velocity = -5.0", 1),
            Code::RobotValue,
            "-5.0",
        ),
        (
            base.replacen("velocity = 5.0 ", "velocty = 5.0 ", 1),
            Code::UnknownKey,
            "velocty",
        ),
        (
            base.replacen(
                "position = [0.225, 0.0, 0.4205]",
                "position = [0.225, 0.1, 0.4205]",
                1,
            ),
            Code::RobotStructure,
            "[0.225, 0.1, 0.4205]",
        ),
        (
            base.replacen("axis = [1.0, 0.0, 0.0]", "axis = [0.0, 1.0, 0.0]", 1),
            Code::RobotStructure,
            "[0.0, 1.0, 0.0]",
        ),
        (
            base.replacen("[ik]", "[ikk]", 1),
            Code::UnknownSection,
            "ikk",
        ),
        (
            base.replacen("origin = [0.8, 0.0, 0.0]", "origin = [1.6, 0.0, 0.0]", 1),
            Code::RobotWorkspace,
            "{ x = [-0.38, 0.38], y = [-0.15, 0.0], phi_deg = [65.0, 115.0] }",
        ),
        (
            base.replacen("acceleration = 10.0 ", "acceleration = 1e39 ", 1),
            Code::RobotValue,
            "1e39",
        ),
        (
            base.replacen("velocity = 5.0 ", "velocity = 1e-50", 1),
            Code::RobotValue,
            "1e-50",
        ),
        (
            base.replacen("following_error = 0.1 ", "following_error = 0.0 ", 1),
            Code::RobotValue,
            "0.0",
        ),
        (
            base.replacen("following_error = 0.1 ", "following_error = 0.01", 1),
            Code::RobotLimits,
            "0.01",
        ),
        (
            base.replacen("servo_lag = 0.004 ", "servo_lag = -0.004", 1),
            Code::RobotValue,
            "-0.004",
        ),
        (
            base.replacen("encoder = 1e-4 ", "encoder = 0.2  ", 1),
            Code::RobotLimits,
            "0.2",
        ),
        (
            base.replacen("encoder = 1e-4 ", "encoder = 1e-12", 1),
            Code::RobotLimits,
            "1e-12",
        ),
        (
            base.replacen("encoder = 1e-4 ", "encodr = 1e-4  ", 1),
            Code::UnknownKey,
            "encodr",
        ),
        (
            base.replacen("beta_deg = 102.5", "beta_deg = \"wide\"", 1),
            Code::TypeMismatch,
            "\"wide\"",
        ),
    ];
    for (text, code, covers) in cases {
        let d = check(&text);
        assert!(d.has_errors(), "{code}: no error");
        let x = d
            .items
            .iter()
            .find(|x| x.code == code)
            .unwrap_or_else(|| panic!("no {code}: {}", d.render()));
        let span = x.primary.as_ref().map_or(0..0, |l| l.span.clone());
        assert_eq!(&text[span], covers, "{}", d.render());
        assert!(x.hint.is_some(), "{code} has no hint");
        // Rendered with file:line:col like architecture diagnostics.
        assert!(d.render().contains("--> t.toml:"), "{}", d.render());
    }
}

#[test]
fn a_joint_too_few_and_several_errors_at_once() {
    let base = shipped();
    let cut = base.rfind("[[joint]]").unwrap();
    let end = base.find("[tool]").unwrap();
    let text = format!("{}{}", &base[..cut], &base[end..]);
    let d = check(&text);
    assert_eq!(d.items[0].code, Code::RobotJointCount, "{}", d.render());
    let text = base.replacen("module = 15", "module = 0", 1).replacen(
        "bitrate = 1000000",
        "bitrate = 7",
        1,
    );
    assert_eq!(check(&text).error_count(), 2);
    assert_eq!(check("").items[0].code, Code::EmptyFile);
    assert_eq!(check("[robot\nname=1").items[0].code, Code::TomlSyntax);
    let d = check("[robot]\nname = \"x\"\n");
    assert!(d.items.iter().any(|x| x.code == Code::MissingSection));
}
