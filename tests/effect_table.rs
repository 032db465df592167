//! The effect table of docs/MODEL.md §12 is the registry's: every effect's name, parameters
//! (symbol, unit, typical size, admissible range), equation and touched signals are written once,
//! in its file `model/effects/<name>.rs`, and the table between the two markers in MODEL.md is
//! rendered from `REGISTRY`. This test fails when they differ; run it with
//! `STEERTUNE_WRITE_DOCS=1` to rewrite the table from the registry.

use std::path::Path;

use steertune::model::effects::{EffectDef, Signal, REGISTRY};

const BEGIN: &str = "<!-- effect table: rendered from the registry by tests/effect_table.rs; edit the effect's file -->";
const END: &str = "<!-- end of the effect table -->";

fn signal(s: Signal) -> &'static str {
    match s {
        Signal::LatAcc => "ay",
        Signal::Torque => "Td",
        Signal::Angle => "angle",
    }
}

fn row(e: &EffectDef) -> String {
    let params: Vec<String> = e
        .params
        .iter()
        .zip(e.typical)
        .map(|(p, t)| {
            let d = p.def();
            format!("`{}` {} ({}), {t}, from {} to {}", d.name, d.symbol, d.unit, d.min, d.max)
        })
        .collect();
    let touches: Vec<&str> = e.touches.iter().map(|&s| signal(s)).collect();
    let kind = if e.calibration { "calibration" } else { "effect" };
    // A `|` inside a cell would split it.
    format!("| `{}` | {kind} | {} | {} | {} |", e.name, params.join("; "), e.physics.replace('|', "\\|"), touches.join(", "))
}

fn table() -> String {
    let mut out = vec![
        "| name | kind | parameter symbol (unit), typical, admissible range | equation | touches |".to_string(),
        "|---|---|---|---|---|".to_string(),
    ];
    out.extend(REGISTRY.iter().map(|e| row(e)));
    out.join("\n")
}

#[test]
fn model_md_effect_table_is_the_registry() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/MODEL.md");
    let text = std::fs::read_to_string(&path).expect("docs/MODEL.md is readable");
    let (Some(a), Some(b)) = (text.find(BEGIN), text.find(END)) else {
        panic!("docs/MODEL.md §12 lacks the effect table's markers:\n{BEGIN}\n...\n{END}");
    };
    assert!(a < b, "the effect table's end marker comes before its start");
    let inside = text[a + BEGIN.len()..b].trim();
    let want = table();
    if inside != want {
        if std::env::var_os("STEERTUNE_WRITE_DOCS").is_some() {
            let new = format!("{}{BEGIN}\n{want}\n{}", &text[..a], &text[b..]);
            std::fs::write(&path, new).expect("docs/MODEL.md is writable");
            return;
        }
        let diff: Vec<String> = want
            .lines()
            .zip(inside.lines().chain(std::iter::repeat("(missing)")))
            .filter(|(w, h)| w != h)
            .map(|(w, h)| format!("registry: {w}\nMODEL.md: {h}"))
            .collect();
        panic!(
            "docs/MODEL.md §12's effect table differs from the registry (rows {} vs {}); run `STEERTUNE_WRITE_DOCS=1 cargo test --test effect_table` after editing the effect's file:\n{}",
            want.lines().count(),
            inside.lines().count(),
            diff.join("\n")
        );
    }
}

/// The test reads what it claims to: every registry name and parameter is in the rendered table.
#[test]
fn the_rendered_table_names_every_effect_and_parameter() {
    let t = table();
    for e in REGISTRY {
        assert!(t.contains(&format!("| `{}` |", e.name)), "{}", e.name);
        for p in e.params {
            assert!(t.contains(&format!("`{}` {} ({})", p.name(), p.def().symbol, p.def().unit)), "{}", p.name());
        }
    }
    assert_eq!(t.lines().count(), 2 + REGISTRY.len());
}
