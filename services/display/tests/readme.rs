//! The README is the operator's manual: every key the console publishes, and every mode, is in
//! its table of keys; and every word the console can show is in the glossary it links
//! (docs/glossary.md).
#![allow(clippy::unwrap_used)] // a test: a panic is the test failing

use hexapod_display::keys::OPERATOR_KEYS;
use hexapod_ipc_types::Warnings;

fn section(readme: &str, heading: &str) -> String {
    let start = readme
        .find(&format!("\n## {heading}\n"))
        .unwrap_or_else(|| panic!("the README has no \"## {heading}\" heading"));
    let rest = &readme[start + heading.len() + 4..];
    rest[..rest.find("\n## ").unwrap_or(rest.len())].to_owned()
}

fn readme() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap()
}

fn glossary() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/glossary.md"
    ))
    .unwrap()
}

#[test]
fn every_warning_and_state_the_console_shows_is_in_the_glossary() {
    assert!(
        readme().contains("(docs/glossary.md)"),
        "the README links the glossary"
    );
    let glossary = section(&glossary(), "Glossary");
    let mut words = Warnings::every_word();
    words.extend([
        "LIMITED",
        "NO FEEDBACK FROM THE VEHICLE",
        "ESM",
        "static margin",
        "critical feet",
        "OSP",
        "energy-level segments",
        "predicted polygon",
        "reach circle",
        "deadman",
        "stick drives",
        "plan u v r",
        "frames dropped",
        "bytes skipped",
        "watchdog stops",
    ]);
    for w in words {
        assert!(
            glossary.contains(&format!("**{w}")),
            "{w:?} is not explained in the glossary"
        );
    }
}

#[test]
fn every_key_and_mode_is_in_the_key_table() {
    let table = section(&readme(), "Keys and buttons by mode");
    for k in OPERATOR_KEYS.chars() {
        let shown = match k {
            ' ' => "space".to_owned(),
            '1'..='6' => "`1`-`6`".to_owned(),
            c => format!("`{c}`"),
        };
        assert!(table.contains(&shown), "key {k:?} is not in the table");
    }
    for mode in "NIDOMFLAH".chars() {
        let name = hexapod_display::top_view::mode_name(mode);
        assert!(
            table.contains(&format!("| `{mode}` |")) && table.contains(name),
            "mode {mode} ({name}) is not in the table"
        );
    }
    for heading in [
        "Operator quick start",
        "The console",
        "The two commands",
        "Driving a real robot",
    ] {
        section(&readme(), heading);
    }
    // An operator's ten minutes: the README is short, the rest is in docs/.
    let lines = readme().lines().count();
    assert!(lines <= 300, "the README is {lines} lines");
}
