//! The graph file is the one wiring: its `[[service]]` entries are the processes `hexapod run`
//! starts, each handed its configuration file; a process whose task is wired other than its
//! entry declares fails at start, naming the topic, and the run says so and exits non-zero.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::{Path, PathBuf};

use common::{fresh_dir, lockstep_walk, workspace};

/// The bundled graph file with `edit` applied, written into `dir` (its paths made absolute).
fn graph_file(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(workspace().join("configs/graph.toml")).unwrap();
    let text = text.replace(
        "scenario = \"scenarios/demo.toml\"",
        &format!(
            "scenario = {:?}",
            workspace()
                .join("configs/scenarios/demo.toml")
                .display()
                .to_string()
        ),
    );
    let path = dir.join("graph.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn run_with(graph: &Path, tag: &str) -> std::process::Output {
    common::output_within(
        lockstep_walk(200)
            .args(["--no-record", "--headless", "--config"])
            .arg(graph)
            .args(["--prefix", &format!("hxgf{tag}{}_", std::process::id())]),
        common::HUNG_AFTER,
    )
}

#[test]
fn the_bundled_graph_file_runs_as_the_built_in_graph() {
    let d = fresh_dir("graph-file-bundled");
    let out = run_with(&graph_file(&d, |t| t), "ok");
    common::assert_success(&out);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_process_wired_other_than_declared_fails_at_start_naming_the_topic() {
    let d = fresh_dir("graph-file-miswired");
    // The planner's entry without its Plan.
    let no_plan = graph_file(&d, |t| {
        t.replace(
            "publishes = [\"plan\"]\nlistens = [\"feedback\", \"command\"]",
            "publishes = []\nlistens = [\"feedback\", \"command\"]",
        )
    });
    let out = run_with(&no_plan, "np");
    let text =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains(
            "task planner publishes \"plan\", which the graph file does not declare for it"
        ),
        "{text}"
    );
    // The servo's entry with a listener its task never opens (it would hold up the barrier).
    let extra = graph_file(&d, |t| {
        t.replace(
            "listens = [\"plan\", \"feedback\"]",
            "listens = [\"plan\", \"feedback\", \"key\"]",
        )
    });
    let out = run_with(&extra, "ex");
    let text =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("the graph file declares that servo listens to \"key\", which it does not"),
        "{text}"
    );
    // A graph without a control-path part is refused before anything starts.
    let no_servo = graph_file(&d, |t| {
        let at = t.find("[[service]]\ntask = \"servo\"").unwrap();
        let end = at + t[at..].find("\n\n").unwrap();
        format!("{}{}", &t[..at], &t[end + 2..])
    });
    let out = run_with(&no_servo, "ns");
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("the graph has no [[service]] task = \"servo\""),
        "{text}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
