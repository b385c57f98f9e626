//! The ready deployments (`deploy/`, `.github/workflows/`) cannot run here; this checks what can
//! be checked of them: the YAML files parse (PyYAML, from the setup's runtime venv), their shard
//! counts agree with the merge that joins them, and every `hri-bench` command in them (and in
//! the container's entry point) names a real subcommand with flags its `--help` lists.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn package_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
        .into()
}

fn python() -> PathBuf {
    std::env::var_os("HRI_BENCH_CACHE")
        .map_or_else(
            || PathBuf::from(std::env::var_os("HOME").unwrap()).join(".cache/hri-bench"),
            PathBuf::from,
        )
        .join("runtime-venv/bin/python")
}

/// Every document of a YAML file, as JSON.
fn yaml(relative: &str) -> Value {
    let output = Command::new(python())
        .args([
            "-c",
            "import json, sys, yaml; print(json.dumps(list(yaml.safe_load_all(open(sys.argv[1])))))",
        ])
        .arg(package_dir().join(relative))
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{relative} does not parse: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

fn strings(value: &Value, out: &mut Vec<String>) {
    match value {
        Value::String(s) => out.push(s.clone()),
        Value::Array(items) => {
            // An argument list (a container's command and args): one command line too.
            if items.iter().all(Value::is_string) && !items.is_empty() {
                out.push(
                    items
                        .iter()
                        .filter_map(Value::as_str)
                        .collect::<Vec<_>>()
                        .join(" "),
                );
            }
            items.iter().for_each(|v| strings(v, out));
        }
        Value::Object(map) => {
            // A container's `command` and `args` make one command line.
            if let (Some(Value::Array(command)), Some(Value::Array(args))) =
                (map.get("command"), map.get("args"))
            {
                let words: Vec<&str> = command
                    .iter()
                    .chain(args)
                    .filter_map(Value::as_str)
                    .collect();
                out.push(words.join(" "));
            }
            map.values().for_each(|v| strings(v, out));
        }
        _ => {}
    }
}

/// Each `hri-bench SUBCOMMAND --flag …` in `text`: the subcommand and its flags.
fn commands(text: &str) -> Vec<(String, Vec<String>)> {
    let mut found = Vec::new();
    let tokens: Vec<&str> = text.split_whitespace().collect();
    for (i, token) in tokens.iter().enumerate() {
        if !(token.ends_with("/hri-bench") || *token == "hri-bench") {
            continue;
        }
        let Some(sub) = tokens.get(i + 1) else {
            continue;
        };
        // A subcommand is a lowercase word: not `/usr/local/bin/hri-bench`'s `&&`, nor the
        // `COPY` after `WORKDIR /opt/hri-bench`.
        if !sub.chars().all(|c| c.is_ascii_lowercase() || c == '-') || sub.starts_with('-') {
            continue;
        }
        let flags = tokens[i + 2..]
            .iter()
            .take_while(|t| !["||", "&&", ";", "|"].contains(t))
            .filter(|t| t.starts_with("--"))
            .map(|t| {
                t.trim_end_matches(';')
                    .split('=')
                    .next()
                    .unwrap()
                    .to_owned()
            })
            .collect();
        found.push(((*sub).to_owned(), flags));
    }
    found
}

fn help(sub: &str) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args([sub, "--help"])
        .output()
        .unwrap();
    assert!(output.status.success(), "hri-bench {sub}: no such command");
    String::from_utf8_lossy(&output.stdout).into_owned()
}

#[test]
fn the_deployments_parse_and_use_real_commands_and_flags() {
    let workflow = yaml(".github/workflows/suite.yml");
    let suite_job = yaml("deploy/kubernetes/suite-job.yaml");
    let merge_job = yaml("deploy/kubernetes/merge-job.yaml");
    // The workflow's matrix and the Job's completions match the shards each merge joins.
    let matrix = workflow[0]["jobs"]["shard"]["strategy"]["matrix"]["shard"]
        .as_array()
        .unwrap()
        .len();
    assert_eq!(workflow[0]["env"]["SHARDS"], matrix);
    assert_eq!(suite_job[0]["spec"]["completions"], 4);
    assert_eq!(suite_job[0]["spec"]["completionMode"], "Indexed");
    let mut texts = Vec::new();
    for document in [&workflow, &suite_job, &merge_job] {
        strings(document, &mut texts);
    }
    let merges: Vec<&String> = texts
        .iter()
        .filter(|t| t.contains("hri-bench merge"))
        .collect();
    assert!(merges.len() >= 2, "{merges:?}");
    for merge in &merges {
        let shards = merge.matches("shard-").count() + merge.matches("report-").count();
        assert_eq!(
            shards, matrix,
            "{merge}: joins {shards} shards, not {matrix}"
        );
    }
    // The container's entry point with its default arguments.
    let containerfile =
        std::fs::read_to_string(package_dir().join("deploy/Containerfile")).unwrap();
    let arguments = |directive: &str| -> Vec<String> {
        let line = containerfile
            .lines()
            .find(|l| l.starts_with(directive))
            .unwrap();
        serde_json::from_str(line.trim_start_matches(directive).trim()).unwrap()
    };
    assert_eq!(arguments("ENTRYPOINT"), vec!["hri-bench".to_owned()]);
    texts.push(format!("hri-bench {}", arguments("CMD").join(" ")));
    let instructions: String = containerfile
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n");
    texts.push(instructions.replace("\\\n", " "));
    let mut checked = 0;
    for text in &texts {
        for (sub, flags) in commands(text) {
            let help = help(&sub);
            for flag in flags {
                assert!(
                    help.contains(&flag),
                    "`hri-bench {sub}` has no {flag} (in: {text})"
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 8, "only {checked} flags found");
    // The scripts the container runs are the repository's.
    assert!(package_dir().join("scripts/setup").is_file());
}
