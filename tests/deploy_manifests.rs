//! The Kubernetes manifests under `deploy/kubernetes/` agree with the service: the ConfigMaps
//! hold the shipped fleet and sites file for file, the probes ask routes the service answers,
//! and the container port is the configured one. (CI validates the manifests against the
//! Kubernetes schemas with kubernetes-validate; this checks what a schema cannot.)

use crate::common;

use gustlimit::service::config::Config;

const CONFIGMAPS: &str = include_str!("../deploy/kubernetes/configmaps.yaml");
const DEPLOYMENT: &str = include_str!("../deploy/kubernetes/deployment.yaml");
const TABLES_JOB: &str = include_str!("../deploy/kubernetes/job-tables.yaml");

/// The block `  name: |` of a ConfigMap's data, unindented by 4 spaces.
fn data_entry(yaml: &str, name: &str) -> Option<String> {
    let head = format!("  {name}: |\n");
    let start = yaml.find(&head)? + head.len();
    let mut out = String::new();
    for line in yaml[start..].lines() {
        if line.is_empty() {
            out.push('\n');
        } else if let Some(text) = line.strip_prefix("    ") {
            out.push_str(text);
            out.push('\n');
        } else {
            break;
        }
    }
    Some(out.trim_end_matches('\n').to_string() + "\n")
}

#[test]
fn the_configmaps_hold_the_shipped_fleet_and_sites() {
    for folder in ["config/vehicles", "config/sites"] {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(folder);
        let mut files = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            let name = path.file_name().unwrap().to_str().unwrap();
            let text = std::fs::read_to_string(&path).unwrap();
            let held = data_entry(CONFIGMAPS, name).unwrap_or_else(|| panic!("no ConfigMap entry {name}"));
            assert_eq!(held, text, "{folder}/{name} and its ConfigMap entry differ");
            files += 1;
        }
        assert!(files > 0, "{folder} holds no files");
    }
}

#[tokio::test]
async fn the_probes_ask_routes_the_service_answers_on_its_port() {
    // Ready once the sites' tables are computed (the service does it in the background).
    let state = common::router::ready_state();
    for path in ["/healthz", "/readyz"] {
        assert!(DEPLOYMENT.contains(&format!("path: {path}")), "no probe of {path}");
        let reply = common::router::send(&state, "GET", path, &[], "").await;
        assert!(reply.status.is_success(), "{path}: {}", reply.status);
    }
    let port = Config::default().server.port;
    assert!(DEPLOYMENT.contains(&format!("containerPort: {port}")));
    // The folders the container is pointed at are the ones the ConfigMaps are mounted on.
    for (variable, mount) in [
        ("GUSTLIMIT_FLEET__DIR", "/etc/gustlimit/vehicles"),
        ("GUSTLIMIT_SITES__DIR", "/etc/gustlimit/sites"),
    ] {
        assert!(DEPLOYMENT.contains(&format!("- name: {variable}\n              value: {mount}")));
        assert!(DEPLOYMENT.contains(&format!("mountPath: {mount}")));
    }
}

/// The value after `key: ` on the first line that has it.
fn value_of<'a>(yaml: &'a str, key: &str) -> Option<&'a str> {
    yaml.lines().find_map(|l| l.trim().strip_prefix(&format!("{key}: ")))
}

#[test]
fn the_tables_job_runs_the_deployment_s_image_on_its_files_and_database() {
    // The same image: what the Job keeps is under the executable's identity.
    assert_eq!(value_of(TABLES_JOB, "image"), value_of(DEPLOYMENT, "image"));
    assert_eq!(
        value_of(TABLES_JOB, "args"),
        Some(r#"["tables", "--config", "/etc/gustlimit/config.toml"]"#)
    );
    let help = std::process::Command::new(env!("CARGO_BIN_EXE_gustlimit"))
        .args(["tables", "--help"])
        .output()
        .unwrap();
    assert!(help.status.success(), "`gustlimit tables` is a subcommand");
    // The same files and the same database as the replicas.
    for (variable, value) in [
        ("GUSTLIMIT_FLEET__DIR", "/etc/gustlimit/vehicles"),
        ("GUSTLIMIT_SITES__DIR", "/etc/gustlimit/sites"),
    ] {
        let env = format!("- name: {variable}\n              value: {value}");
        assert!(TABLES_JOB.contains(&env) && DEPLOYMENT.contains(&env), "{variable}");
        assert!(TABLES_JOB.contains(&format!("mountPath: {value}")));
    }
    for configmap in [
        "name: gustlimit-vehicles",
        "name: gustlimit-sites",
        "name: gustlimit-store",
    ] {
        assert!(
            TABLES_JOB.contains(configmap) && DEPLOYMENT.contains(configmap),
            "{configmap}"
        );
    }
    // The database is required: the Job has nothing to compute into without it.
    let secret = &TABLES_JOB[TABLES_JOB.find("name: gustlimit-store").unwrap()..];
    assert!(!secret.lines().take(3).any(|l| l.contains("optional: true")));
}
