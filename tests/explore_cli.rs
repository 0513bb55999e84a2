//! `flapscape explore DIR` as a user runs it: on a sweep directory made by
//! `flapscape sweep` + `reduce`, port 0, the printed URL, the static page,
//! and bad input (exit status 2).

mod explore_support;

use explore_support::{bin, get, spawn_explore, sweep_dir};
use serde_json::json;

fn small_sweep(dir: &std::path::Path) -> std::path::PathBuf {
    sweep_dir(
        dir,
        r#"{"freq": {"linspace": [100, 160, 4]}, "k0": {"logspace": [0.8, 3, 3]}, "kappa": [0.45, 0.5, 0.55],
            "steps": 64, "transient": 8, "average": 2, "authority_ratio": true, "backend": "cpu"}"#,
    )
}

#[test]
fn explore_serves_a_finished_sweep_on_a_free_port() {
    let tmp = tempfile::tempdir().unwrap();
    let demo = small_sweep(tmp.path());
    let (server, addr) = spawn_explore(&demo);
    assert_ne!(addr.port(), 0);
    let v = get(addr, "/api/sweep").json();
    let groups: Vec<&str> = v["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["name"].as_str().unwrap())
        .collect();
    assert_eq!(groups, ["", "rigid", "reduced"]);
    assert_eq!(
        v["status_counts"]["ok"].as_u64().unwrap()
            + v["status_counts"]["not_periodic"].as_u64().unwrap()
            + v["status_counts"]["diverged"].as_u64().unwrap(),
        36
    );
    assert_eq!(v["default_field"], json!("reduced/authority_ratio"));
    assert_eq!(
        v["simulate"]["base"],
        json!({"steps": 64, "transient": 8, "average": 2})
    );
    // A stored cell's simulation is the stored result (both CPU f64).
    let c = get(addr, "/api/cell?group=&index=2,1,0").json();
    let q = explore_support::query_of(c["simulate"].as_object().unwrap());
    let s = get(addr, &format!("/api/simulate?{q}")).json();
    assert_eq!(s["summary"]["yaw"], c["values"]["yaw"]);
    assert_eq!(get(addr, "/").status, 200);
    drop(server);
}

#[test]
fn explore_html_writes_a_static_page() {
    let tmp = tempfile::tempdir().unwrap();
    let demo = small_sweep(tmp.path());
    let page = tmp.path().join("report.html");
    let out = bin()
        .args([
            "explore",
            demo.to_str().unwrap(),
            "--html",
            page.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&page).unwrap();
    assert!(text.contains("window.FLAPSCAPE_DATA = {"));
    assert!(text.contains("\"authority_ratio\""));
    assert!(!text.contains("window.FLAPSCAPE_DATA = null"));
}

#[test]
fn explore_refuses_bad_input_with_status_2() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nothing-here");
    let out = bin()
        .args(["explore", missing.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nothing-here"), "{err}");
    let out = bin()
        .args([
            "explore",
            tmp.path().to_str().unwrap(),
            "--bind",
            "localhost:80",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bind"));
}

#[test]
fn explore_reads_a_zarr_store() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("store");
    std::fs::create_dir(&dir).unwrap();
    let groups = explore_support::groups();
    for g in &groups {
        flapscape::store::write_group(&dir, &g.name, &g.data).unwrap();
    }
    let (server, addr) = spawn_explore(&dir);
    let v = get(addr, "/api/sweep").json();
    let mut names: Vec<&str> = v["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["name"].as_str().unwrap())
        .collect();
    assert_eq!(names.remove(0), "", "the sweep comes first");
    names.sort();
    assert_eq!(names, ["reduced", "rigid"]);
    let f = get(addr, "/api/field?name=yaw&x=freq&y=k0&at=kappa=0.45").json();
    assert_eq!(
        f["values"][3][5].as_f64().unwrap(),
        groups[0].data.vars["yaw"].data[[5, 3, 0]]
    );
    let c = get(addr, "/api/cell?group=&index=5,3,0").json();
    let q = explore_support::query_of(c["simulate"].as_object().unwrap());
    let s = get(addr, &format!("/api/simulate?{q}")).json();
    assert_eq!(s["summary"]["yaw"], c["values"]["yaw"]);
    drop(server);
}
