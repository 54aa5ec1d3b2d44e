//! World and scenario files, for every world that reads them.
//!
//! The shipped files (`worlds/*.toml`, `worlds/<world>/*.toml`) are compiled into
//! the binary, so an installed `dfc` runs `--world catching --scenario success`
//! with no source tree; a scenario or world file of a user's own is a path. A
//! name (no `/`, no `.toml`) is a shipped scenario, or one beside a user's world
//! file (`my/plane.toml` → `my/plane/NAME.toml`); anything else is a path.

use std::path::{Path, PathBuf};

use super::WorldError;

/// A file's text and where it came from (a path, or `shipped:worlds/...`), for
/// messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Source {
    /// Where it came from.
    pub origin: String,
    /// Its text.
    pub text: String,
    /// Its stem: a scenario's name.
    pub name: String,
}

/// The files one world ships with.
#[derive(Debug, Clone, Copy)]
pub struct Shipped {
    /// World name (`catching`, `plane`): the world file is `worlds/NAME.toml`,
    /// its scenarios `worlds/NAME/*.toml`.
    pub world: &'static str,
    /// The world file's text.
    pub world_file: &'static str,
    /// The scenarios, `(name, text)`, sorted by name.
    pub scenarios: &'static [(&'static str, &'static str)],
}

/// The catching world's files (sec. 3.4).
pub const CATCHING: Shipped = Shipped {
    world: "catching",
    world_file: include_str!("../../worlds/catching.toml"),
    scenarios: &[
        (
            "deviate",
            include_str!("../../worlds/catching/deviate.toml"),
        ),
        (
            "reactivate",
            include_str!("../../worlds/catching/reactivate.toml"),
        ),
        (
            "reflect",
            include_str!("../../worlds/catching/reflect.toml"),
        ),
        (
            "success",
            include_str!("../../worlds/catching/success.toml"),
        ),
    ],
};

/// The inclined plane's files (ch. 4).
pub const PLANE: Shipped = Shipped {
    world: "plane",
    world_file: include_str!("../../worlds/plane.toml"),
    scenarios: &[
        (
            "campaign10",
            include_str!("../../worlds/plane/campaign10.toml"),
        ),
        ("deviate", include_str!("../../worlds/plane/deviate.toml")),
        ("multi", include_str!("../../worlds/plane/multi.toml")),
        (
            "reactivate",
            include_str!("../../worlds/plane/reactivate.toml"),
        ),
        ("reflect", include_str!("../../worlds/plane/reflect.toml")),
        ("side", include_str!("../../worlds/plane/side.toml")),
        ("success", include_str!("../../worlds/plane/success.toml")),
        ("throw", include_str!("../../worlds/plane/throw.toml")),
    ],
};

/// A TOML error of a world or scenario file in the file's terms: serde names the
/// Rust types it was reading into (`expected struct Reflect`, `expected f64`);
/// say what to write instead.
pub fn toml_message(e: &toml::de::Error) -> String {
    let mut m = e.to_string();
    for (rust, written) in [
        ("f64", "a number"),
        ("f32", "a number"),
        ("u64", "a whole number"),
        ("u32", "a whole number"),
        ("usize", "a whole number"),
        ("i64", "a whole number"),
        ("bool", "true or false"),
    ] {
        m = m.replace(&format!("expected {rust}"), &format!("expected {written}"));
    }
    // "expected struct Name" → "expected a table"
    while let Some(i) = m.find("expected struct ") {
        let rest = &m[i + "expected struct ".len()..];
        let end = rest
            .find(|c: char| !c.is_alphanumeric() && c != '_')
            .unwrap_or(rest.len());
        m = format!("{}expected a table{}", &m[..i], &rest[end..]);
    }
    m.trim_end().to_string()
}

fn read(path: &Path) -> Result<String, WorldError> {
    crate::files::read_text(
        path,
        crate::files::MAX_TEXT_BYTES,
        "world and scenario files",
    )
    .map_err(|e| WorldError::config(e.to_string()).with_source(e))
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Whether `s` names a file rather than a shipped scenario.
fn is_path(s: &str) -> bool {
    s.ends_with(".toml") || s.contains('/') || s.contains('\\')
}

impl Shipped {
    /// The world file: a user's own at `path`, else the shipped one.
    pub fn world(&self, path: Option<&Path>) -> Result<Source, WorldError> {
        match path {
            Some(p) => Ok(Source {
                origin: p.display().to_string(),
                text: read(p)?,
                name: stem(p),
            }),
            None => Ok(Source {
                origin: format!("shipped:worlds/{}.toml", self.world),
                text: self.world_file.to_owned(),
                name: self.world.to_owned(),
            }),
        }
    }

    /// A scenario by name or path; `world_file` is the user's world file, beside
    /// which named scenarios are looked for first.
    pub fn scenario(&self, s: &str, world_file: Option<&Path>) -> Result<Source, WorldError> {
        if is_path(s) {
            let p = PathBuf::from(s);
            return Ok(Source {
                origin: s.to_owned(),
                text: read(&p)?,
                name: stem(&p),
            });
        }
        if let Some(w) = world_file {
            let beside = w.with_extension("").join(format!("{s}.toml"));
            if beside.is_file() {
                return Ok(Source {
                    origin: beside.display().to_string(),
                    text: read(&beside)?,
                    name: s.to_owned(),
                });
            }
        }
        match self.scenarios.iter().find(|(n, _)| *n == s) {
            Some((n, text)) => Ok(Source {
                origin: format!("shipped:worlds/{}/{n}.toml", self.world),
                text: (*text).to_owned(),
                name: (*n).to_owned(),
            }),
            None => Err(WorldError::unknown(format!(
                "unknown {} scenario '{s}'; known scenarios: {} (or give the path of a scenario file)",
                self.world,
                self.scenario_names().join(", ")
            ))),
        }
    }

    /// The shipped scenarios' names, sorted.
    pub fn scenario_names(&self) -> Vec<&'static str> {
        self.scenarios.iter().map(|(n, _)| *n).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped lists name every file in `worlds/` (a new scenario file
    /// without an entry here would silently not ship).
    #[test]
    fn every_world_file_ships() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds");
        for w in [CATCHING, PLANE] {
            let mut on_disk: Vec<String> = std::fs::read_dir(root.join(w.world))
                .unwrap()
                .map(|e| stem(&e.unwrap().path()))
                .collect();
            on_disk.sort();
            assert_eq!(on_disk, w.scenario_names(), "worlds/{}/", w.world);
            let mut sorted = w.scenario_names();
            sorted.sort();
            assert_eq!(sorted, w.scenario_names());
        }
    }

    #[test]
    fn toml_errors_name_no_rust_types() {
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Inner {
            at: f64,
        }
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Outer {
            reflect: Inner,
        }
        let e = toml::from_str::<Outer>("reflect = 3").unwrap_err();
        let m = toml_message(&e);
        assert!(
            m.contains("expected a table") && !m.contains("struct"),
            "{m}"
        );
        let e = toml::from_str::<Outer>("[reflect]\nat = \"x\"").unwrap_err();
        let m = toml_message(&e);
        assert!(m.contains("expected a number") && !m.contains("f64"), "{m}");
    }

    #[test]
    fn names_paths_and_unknown_names() {
        let s = CATCHING.scenario("success", None).unwrap();
        assert_eq!(s.origin, "shipped:worlds/catching/success.toml");
        assert_eq!(s.name, "success");
        let e = CATCHING.scenario("sucess", None).unwrap_err();
        assert!(
            e.message
                .contains("known scenarios: deviate, reactivate, reflect, success")
        );
        let e = CATCHING.scenario("/nonexistent/x.toml", None).unwrap_err();
        assert!(e.message.contains("cannot read /nonexistent/x.toml"), "{e}");
        let dir = std::env::temp_dir().join(format!("dfc-files-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("mine")).unwrap();
        std::fs::write(dir.join("mine.toml"), "x = 1").unwrap();
        std::fs::write(dir.join("mine/own.toml"), "y = 2").unwrap();
        let w = dir.join("mine.toml");
        assert_eq!(CATCHING.world(Some(&w)).unwrap().text, "x = 1");
        assert_eq!(CATCHING.scenario("own", Some(&w)).unwrap().text, "y = 2");
        // A shipped name not beside the user's world file is still the shipped one.
        assert!(CATCHING.scenario("reflect", Some(&w)).is_ok());
    }
}
