//! The explorer's JSON API over plain HTTP: every endpoint against the
//! dataset it serves and against `flapscape simulate`, bad input, path
//! traversal, request bounds and concurrent requests.

mod explore_support;

use std::process::Command;

use explore_support::{get, query_of, raw, start};
use flapscape::dataset::Coord;
use serde_json::{json, Value};

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn sweep_describes_axes_fields_and_counts() {
    let (e, srv) = start();
    let r = get(srv.addr(), "/api/sweep");
    assert_eq!(r.status, 200);
    assert!(r
        .header("content-type")
        .unwrap()
        .starts_with("application/json"));
    let v = r.json();
    let sweep = &e.groups[0].data;
    let axes = v["axes"].as_array().unwrap();
    assert_eq!(axes.len(), 3);
    for (a, d) in axes.iter().zip(&sweep.dims) {
        assert_eq!(a["name"], json!(d.name));
        assert_eq!(a["units"], json!(d.units));
        let Coord::Number(vals) = &d.coord else {
            panic!()
        };
        let got: Vec<f64> = a["values"].as_array().unwrap().iter().map(f).collect();
        assert_eq!(&got, vals, "{}", d.name);
    }
    assert_eq!(axes[1]["spacing"], json!("logspace"));
    assert_eq!(axes[0]["units"], json!("Hz"));
    // UDUNITS in data, the readable spelling beside it for display.
    assert_eq!(axes[1]["units"], json!("uN m rad-1"));
    assert_eq!(axes[1]["unit_text"], json!("µN·m/rad"));
    let names: Vec<&str> = v["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    for n in [
        "yaw",
        "lift",
        "status",
        "rigid/yaw",
        "rigid/status",
        "reduced/authority",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    let counts = v["status_counts"].as_object().unwrap();
    let total: u64 = counts.values().map(|c| c.as_u64().unwrap()).sum();
    assert_eq!(total, 390);
    let ok = sweep.status.iter().filter(|&&s| s == 0).count() as u64;
    assert_eq!(counts["ok"], json!(ok));
    assert_eq!(v["default_field"], json!("reduced/authority"));
    assert_eq!(v["simulate"]["base"], json!({"hinge": "linear"}));
    srv.stop();
}

#[test]
fn field_slices_are_the_dataset_values() {
    let (e, srv) = start();
    let sweep = &e.groups[0].data;
    let yaw = &sweep.vars["yaw"].data;
    // x = k0 (10), y = freq (13), kappa fixed at the value nearest 0.56.
    let v = get(srv.addr(), "/api/field?name=yaw&x=k0&y=freq&at=kappa=0.56").json();
    assert_eq!(v["at"]["kappa"]["index"], json!(2));
    assert_eq!(v["at"]["kappa"]["value"], json!(0.55));
    let rows = v["values"].as_array().unwrap();
    assert_eq!(rows.len(), 13);
    for (j, row) in rows.iter().enumerate() {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), 10);
        for (i, z) in row.iter().enumerate() {
            let want = yaw[[j, i, 2]];
            if want.is_finite() {
                assert_eq!(f(z), want, "cell freq {j}, k0 {i}");
            } else {
                assert!(z.is_null());
            }
            assert_eq!(v["status"][j][i], json!(sweep.status[[j, i, 2]]));
        }
    }
    assert_eq!(v["units"], json!("uN m"));
    assert_eq!(v["unit_text"], json!("µN·m"));
    assert_eq!(v["x"]["name"], json!("k0"));
    assert_eq!(v["zero_contour"], json!(true));
    // Defaults: the first two axes, the third at its middle value.
    let d = get(srv.addr(), "/api/field?name=lift").json();
    assert_eq!(d["x"]["name"], json!("freq"));
    assert_eq!(d["y"]["name"], json!("k0"));
    assert_eq!(d["at"]["kappa"]["index"], json!(1));
    assert_eq!(f(&d["values"][4][7]), sweep.vars["lift"].data[[7, 4, 1]]);
    // A reduction and a status field.
    let red = &e.groups[2].data;
    let a = get(srv.addr(), "/api/field?name=reduced/authority&x=freq&y=k0").json();
    assert_eq!(a["group"], json!("reduced"));
    assert_eq!(f(&a["values"][3][5]), red.vars["authority"].data[[5, 3]]);
    let lim = f(&a["limit"]);
    assert!(lim > 0.0 && lim.is_finite());
    let s = get(srv.addr(), "/api/field?name=rigid/status&x=freq&y=kappa").json();
    assert_eq!(s["values"][0][0], json!(0.0));
    srv.stop();
}

#[test]
fn field_and_cell_errors_name_the_key() {
    let (_e, srv) = start();
    for (path, field) in [
        ("/api/field?name=nonsense", "name"),
        ("/api/field?name=yaw&x=k1", "x"),
        ("/api/field?name=yaw&x=freq&y=freq", "y"),
        ("/api/field?name=yaw&at=kappa", "at"),
        ("/api/field?name=yaw&at=kappa=abc", "at"),
        ("/api/field?name=yaw&x=freq&y=k0&at=freq=100", "at"),
        ("/api/field?name=yaw&colour=red", "colour"),
        ("/api/field?name=yaw&name=lift", "name"),
        ("/api/cell?group=rigid&index=1,2,3", "index"),
        ("/api/cell?group=&index=13,0,0", "index"),
        ("/api/cell?group=&index=a,b,c", "index"),
        ("/api/cell?group=nope&index=0", "group"),
        ("/api/cell?group=", "index"),
        ("/api/sweep?x=1", "x"),
    ] {
        let r = get(srv.addr(), path);
        assert_eq!(r.status, 400, "{path}: {}", r.body);
        let v = r.json();
        assert_eq!(v["field"], json!(field), "{path}: {v}");
        assert!(v["error"].as_str().unwrap().contains(field), "{path}: {v}");
    }
    srv.stop();
}

#[test]
fn cells_have_params_values_and_their_simulation() {
    let (e, srv) = start();
    let sweep = &e.groups[0].data;
    let v = get(srv.addr(), "/api/cell?group=&index=4,6,0").json();
    assert_eq!(v["params"]["freq"], json!(120.0));
    assert_eq!(v["params"]["kappa"], json!(0.45));
    assert_eq!(f(&v["values"]["yaw"]), sweep.vars["yaw"].data[[4, 6, 0]]);
    assert_eq!(v["status"], json!("ok"));
    let q = v["simulate"].as_object().unwrap();
    assert_eq!(q["hinge"], json!("linear"));
    assert_eq!(q["k0"], v["params"]["k0"]);
    // The cell's simulation reproduces the stored summary exactly (both are
    // the f64 reference), and its κ scan brackets it.
    let s = get(srv.addr(), &format!("/api/simulate?{}", query_of(q))).json();
    for name in ["yaw", "lift", "drag_abs", "phi_pp", "psi_max", "power"] {
        assert_eq!(
            f(&s["summary"][name]),
            sweep.vars[name].data[[4, 6, 0]],
            "{name}"
        );
    }
    assert_eq!(
        f(&s["kappa_scan"]["yaw"][1]),
        sweep.vars["yaw"].data[[4, 6, 0]]
    );
    // A rigid twin's cell simulates a rigid wing; a reduced cell (no κ) takes κ = 0.5.
    let r = get(srv.addr(), "/api/cell?group=rigid&index=4,2").json();
    assert_eq!(r["simulate"]["hinge"], json!("rigid"));
    let rs = get(
        srv.addr(),
        &format!(
            "/api/simulate?{}",
            query_of(r["simulate"].as_object().unwrap())
        ),
    )
    .json();
    assert_eq!(
        f(&rs["summary"]["yaw"]),
        e.groups[1].data.vars["yaw"].data[[4, 2]]
    );
    let red = get(srv.addr(), "/api/cell?group=reduced&index=4,6").json();
    assert!(red["simulate"].get("kappa").is_none());
    let rd = get(
        srv.addr(),
        &format!(
            "/api/simulate?{}",
            query_of(red["simulate"].as_object().unwrap())
        ),
    )
    .json();
    assert_eq!(f(&rd["summary"]["yaw"]), sweep.vars["yaw"].data[[4, 6, 1]]);
    assert_eq!(
        f(&rd["kappa_scan"]["d_yaw_d_kappa"]),
        e.groups[2].data.vars["authority"].data[[4, 6]]
    );
    srv.stop();
}

fn cli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flapscape"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn simulate_equals_the_cli_summary_and_trace() {
    let (_e, srv) = start();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("trace.csv");
    let out = cli(&[
        "simulate",
        "--backend",
        "cpu",
        "--json",
        "--freq",
        "140",
        "--kappa",
        "0.45",
        "--stop",
        "35",
        "--k0",
        "2",
        "--steps",
        "128",
        "--average",
        "3",
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want: Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = get(
        srv.addr(),
        "/api/simulate?freq=140&kappa=0.45&stop=35&k0=2&steps=128&average=3",
    );
    assert_eq!(r.status, 200, "{}", r.body);
    let v = r.json();
    assert_eq!(v["summary"], want);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let cols = [
        ("t_ms", "t"),
        ("phi_rad", "phi"),
        ("psi_rad", "psi"),
        ("dphi_rad_per_ms", "dphi"),
        ("dpsi_rad_per_ms", "dpsi"),
        ("m_act_uNm", "m_act"),
        ("lift_mN", "lift"),
        ("drag_mN", "drag"),
        ("yaw_moment_uNm", "yaw_moment"),
    ];
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 128 * 3);
    for (col, key) in cols {
        let c = header.iter().position(|h| *h == col).unwrap();
        let series = v["trace"][key].as_array().unwrap();
        assert_eq!(series.len(), rows.len(), "{key}");
        for (k, row) in rows.iter().enumerate() {
            assert_eq!(f(&series[k]), row[c], "{key}[{k}]");
        }
    }
    assert_eq!(v["kappa_scan"]["kappa"], json!([0.4, 0.45, 0.5, 0.55, 0.6]));
    // MODEL.md §9: yaw(κ) + yaw(1 − κ) = 0 for a symmetric wing.
    let ys = v["kappa_scan"]["yaw"].as_array().unwrap();
    let scale = f(&v["summary"]["drag_abs"]) * 15.0;
    assert!((f(&ys[1]) + f(&ys[3])).abs() < 1e-6 * scale, "{ys:?}");
    assert!(f(&ys[2]).abs() < 1e-6 * scale);
    // A plausible wing carries no unit-slip warning.
    assert_eq!(v["warnings"], json!([]));
    srv.stop();
}

/// Issue 22: a likely unit slip (a stop angle typed in radians) is warned
/// with the CLI's own stderr words, for the page to show.
#[test]
fn a_unit_slip_is_warned_with_the_cli_s_words() {
    let (_e, srv) = start();
    let out = cli(&[
        "simulate",
        "--backend",
        "cpu",
        "--stop",
        "0.7",
        "--steps",
        "64",
        "--average",
        "2",
    ]);
    let cli_err = String::from_utf8_lossy(&out.stderr).to_string();
    let r = get(srv.addr(), "/api/simulate?stop=0.7&steps=64&average=2");
    assert_eq!(r.status, 200, "{}", r.body);
    let w = r.json()["warnings"].as_array().unwrap().clone();
    assert_eq!(w.len(), 1, "{w:?}");
    let w = w[0].as_str().unwrap();
    assert!(w.contains("did you mean 40.11°"), "{w}");
    assert!(
        cli_err.contains(&format!("warning: {w}")),
        "{cli_err} vs {w}"
    );
    srv.stop();
}

#[test]
fn bad_simulate_parameters_are_400_with_the_cli_s_field_and_range() {
    let (_e, srv) = start();
    // The CLI's own message for the same value names the same range.
    let out = cli(&["simulate", "--backend", "cpu", "--kappa", "1.5"]);
    assert_eq!(out.status.code(), Some(2));
    let cli_err = String::from_utf8_lossy(&out.stderr).to_string();
    let r = get(srv.addr(), "/api/simulate?kappa=1.5");
    assert_eq!(r.status, 400);
    let v = r.json();
    assert_eq!(v["field"], json!("kappa"));
    assert_eq!(v["value"], json!("1.5"));
    let allowed = v["allowed"].as_str().unwrap();
    assert!(cli_err.contains(allowed), "{cli_err} vs {allowed}");
    for (q, field) in [
        ("freq=-5", "freq"),
        ("freq=nan", "freq"),
        ("freq=1e999", "freq"),
        ("freq=fast", "freq"),
        ("stop=200", "stop"),
        ("hinge=soft", "hinge"),
        ("inertia_cross=10", "inertia_cross"),
        ("crd=-1", "crd"),
        ("steps=4", "steps"),
        ("steps=1.5", "steps"),
        ("average=0", "average"),
        ("steps=65536", "steps"),
        ("transient=100000", "transient"),
        ("steps=8192&average=8&transient=0", "average"),
        ("transient=4294967295", "transient"),
        ("average=4294967295", "average"),
        ("backend=gpu", "backend"),
        ("aero=magic", "aero"),
        ("kt=1&kt=2", "kt"),
        ("freq", "freq"),
    ] {
        let r = get(srv.addr(), &format!("/api/simulate?{q}"));
        assert_eq!(r.status, 400, "{q}: {}", r.body);
        let v = r.json();
        assert_eq!(v["field"], json!(field), "{q}: {v}");
        assert!(!v["error"].as_str().unwrap().is_empty());
    }
    let v = get(srv.addr(), "/api/simulate?freq=fast").json();
    assert!(v["allowed"].as_str().unwrap().contains("Hz"), "{v}");
    let v = get(srv.addr(), "/api/simulate?stop=200").json();
    assert_eq!(v["value"], json!("200°"));
    assert!(v["allowed"].as_str().unwrap().contains("180°"), "{v}");
    srv.stop();
}

#[test]
fn unknown_paths_are_404_and_nothing_outside_is_served() {
    let (_e, srv) = start();
    for path in [
        "/nope",
        "/api",
        "/api/",
        "/api/sweep/extra",
        "/../Cargo.toml",
        "/../../../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/..%2f..%2fCargo.toml",
        "/api/../../Cargo.toml",
        "/assets/explore/explore.js",
        "/src/lib.rs",
        "//etc/passwd",
        "/index.html/../../Cargo.toml",
        "/Cargo.toml",
        "/.git/config",
        "/%00",
    ] {
        let r = get(srv.addr(), path);
        assert!(
            r.status == 404 || r.status == 400,
            "{path}: {} {}",
            r.status,
            r.body
        );
        for secret in ["[package]", "root:", "repositoryformatversion", "pub mod"] {
            assert!(!r.body.contains(secret), "{path} leaked {secret}");
        }
        if r.status == 404 {
            assert!(r.json()["error"].as_str().unwrap().contains("no such path"));
        }
    }
    // Absolute-form targets go through the same router.
    let r = raw(
        srv.addr(),
        "GET http://localhost/../Cargo.toml HTTP/1.1",
        "",
    );
    assert!(r.status == 404 || r.status == 400, "{}", r.status);
    assert!(!r.body.contains("[package]"));
    // Only GET.
    let r = raw(
        srv.addr(),
        "POST /api/simulate HTTP/1.1",
        "Content-Length: 0\r\n",
    );
    assert_eq!(r.status, 405);
    srv.stop();
}

#[test]
fn the_page_is_self_contained() {
    let (_e, srv) = start();
    let r = get(srv.addr(), "/");
    assert_eq!(r.status, 200);
    assert!(r.header("content-type").unwrap().starts_with("text/html"));
    let csp = r.header("content-security-policy").unwrap();
    assert!(csp.contains("default-src 'none'") && csp.contains("connect-src 'self'"));
    let page = &r.body;
    assert!(page.contains("<canvas id=\"map\""));
    assert!(page.contains("window.FLAPSCAPE_DATA = null;"));
    // No external script, style, image or font: every src/href is local data.
    for attr in [
        "src=\"http",
        "href=\"http",
        "src='http",
        "url(http",
        "@import",
    ] {
        assert!(!page.contains(attr), "page refers outside: {attr}");
    }
    assert_eq!(get(srv.addr(), "/index.html").body, *page);
    srv.stop();
}

#[test]
fn requests_are_bounded() {
    let (_e, srv) = start();
    let long = format!("/api/field?name={}", "y".repeat(5000));
    let r = get(srv.addr(), &long);
    assert_eq!(r.status, 400);
    assert_eq!(r.json()["field"], json!("query"));
    // An oversized header block is refused (hyper's limit), not buffered forever.
    let huge = format!("X-Big: {}\r\n", "a".repeat(1 << 20));
    let mut s = std::net::TcpStream::connect(srv.addr()).unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(30)))
        .unwrap();
    use std::io::{Read, Write};
    let _ = write!(s, "GET /api/sweep HTTP/1.1\r\nHost: x\r\n{huge}\r\n");
    let mut buf = Vec::new();
    let _ = s.read_to_end(&mut buf);
    let head = String::from_utf8_lossy(&buf);
    assert!(!head.contains(" 200 "), "{}", &head[..head.len().min(200)]);
    // The server still answers.
    assert_eq!(get(srv.addr(), "/api/sweep").status, 200);
    srv.stop();
}

#[test]
fn concurrent_requests_are_served() {
    let (_e, srv) = start();
    let addr = srv.addr();
    let handles: Vec<_> = (0..8)
        .map(|k| {
            std::thread::spawn(move || {
                if k % 2 == 0 {
                    let r = get(
                        addr,
                        "/api/simulate?freq=130&k0=1&steps=512&transient=40&average=8",
                    );
                    assert_eq!(r.status, 200, "{}", r.body);
                    r.json()["summary"].clone()
                } else {
                    let r = get(addr, "/api/field?name=yaw");
                    assert_eq!(r.status, 200);
                    r.json()["values"][0][0].clone()
                }
            })
        })
        .collect();
    let out: Vec<Value> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    for k in (2..8).step_by(2) {
        assert_eq!(out[k], out[0], "same design, same numbers");
    }
    srv.stop();
}

#[test]
fn static_page_inlines_every_array() {
    let e = explore_support::explorer();
    let page = flapscape::explore::page::static_page(&e);
    let start = page.find("window.FLAPSCAPE_DATA = ").unwrap() + "window.FLAPSCAPE_DATA = ".len();
    let end = start + page[start..].find(";</script>").unwrap();
    let data: Value = serde_json::from_str(&page[start..end]).unwrap();
    assert_eq!(data["sweep"]["simulate"]["enabled"], json!(false));
    let yaw = data["groups"][""]["vars"]["yaw"].as_array().unwrap();
    let want = &e.groups[0].data.vars["yaw"].data;
    assert_eq!(yaw.len(), want.len());
    for (got, w) in yaw.iter().zip(want.iter()) {
        // f32 rounding: 7 significant digits.
        assert!(
            (f(got) - w).abs() <= 1e-7 * w.abs().max(1e-30),
            "{got} vs {w}"
        );
    }
    assert_eq!(
        data["groups"]["reduced"]["status"]
            .as_array()
            .unwrap()
            .len(),
        130
    );
}

/// A server over the test sweep whose spec says `"transient": "auto"`.
fn start_auto() -> flapscape::explore::Running {
    let mut groups = explore_support::groups();
    let mut spec: Value = serde_json::from_str(explore_support::SPEC).unwrap();
    spec["transient"] = json!("auto");
    spec["max_transient"] = json!(60);
    spec["steps"] = json!(96);
    for g in &mut groups {
        g.data.attrs.insert("spec".into(), spec.clone());
    }
    let e = flapscape::explore::Explorer::new("auto sweep", groups).unwrap();
    flapscape::explore::server::start(
        e,
        "127.0.0.1:0".parse().unwrap(),
        flapscape::explore::server::Options::default(),
    )
    .unwrap()
}

#[test]
fn clicking_a_cell_of_an_auto_transient_sweep_simulates_it() {
    let srv = start_auto();
    let v = get(srv.addr(), "/api/cell?group=&index=4,6,0").json();
    let q = v["simulate"].as_object().unwrap();
    assert_eq!(q["transient"], json!("auto"), "{v}");
    let r = get(srv.addr(), &format!("/api/simulate?{}", query_of(q)));
    assert_eq!(r.status, 200, "{}", r.body);
    let s = r.json();
    // The CLI with the same flags gives the same summary.
    let mut args = vec![
        "simulate".to_string(),
        "--backend".into(),
        "cpu".into(),
        "--json".into(),
    ];
    for (k, x) in q {
        args.push(format!("--{}", k.replace('_', "-")));
        args.push(match x {
            Value::String(t) => t.clone(),
            other => other.to_string(),
        });
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = cli(&args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["summary"], want);
    // Every other word the spec format takes for transient, and a bad one.
    assert_eq!(
        get(
            srv.addr(),
            "/api/simulate?transient=auto&max_transient=30&steps=64"
        )
        .status,
        200
    );
    assert_eq!(
        get(srv.addr(), "/api/simulate?transient=12&steps=64").status,
        200
    );
    let bad = get(srv.addr(), "/api/simulate?transient=soon").json();
    assert_eq!(bad["field"], json!("transient"), "{bad}");
    assert!(bad["allowed"].as_str().unwrap().contains("auto"), "{bad}");
    // `steps` takes "auto" (issue 20) or a count, and nothing else.
    assert_eq!(get(srv.addr(), "/api/simulate?steps=auto").status, 200);
    let bad = get(srv.addr(), "/api/simulate?steps=soon").json();
    assert_eq!(bad["field"], json!("steps"), "{bad}");
    srv.stop();
}

/// Send `head` (request line and headers, without the final blank line)
/// and return the response's status line.
fn status_line(addr: std::net::SocketAddr, head: &str) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(20)))
        .unwrap();
    // A server at its connection bound may answer and close before the
    // request is written: the answer is what counts.
    let _ = write!(s, "{head}\r\nConnection: close\r\n\r\n");
    let mut buf = Vec::new();
    let _ = s.read_to_end(&mut buf);
    String::from_utf8_lossy(&buf)
        .lines()
        .next()
        .unwrap_or("")
        .to_string()
}

#[test]
fn requests_for_another_host_are_refused() {
    let (_e, srv) = start();
    let addr = srv.addr();
    let port = addr.port();
    for host in [
        format!("evil.example:{port}"),
        "evil.example".to_string(),
        format!("127.0.0.1.evil.example:{port}"),
        format!("10.1.2.3:{port}"),
        String::new(),
    ] {
        let line = status_line(addr, &format!("GET /api/sweep HTTP/1.1\r\nHost: {host}"));
        assert!(line.contains(" 403 "), "Host {host:?}: {line}");
        let line = status_line(
            addr,
            &format!("GET /api/simulate?freq=100 HTTP/1.1\r\nHost: {host}"),
        );
        assert!(line.contains(" 403 "), "Host {host:?}: {line}");
    }
    let line = status_line(addr, "GET /api/sweep HTTP/1.0");
    assert!(line.contains(" 403 "), "no Host: {line}");
    for host in [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        "localhost".into(),
    ] {
        let line = status_line(addr, &format!("GET /api/sweep HTTP/1.1\r\nHost: {host}"));
        assert!(line.contains(" 200 "), "Host {host:?}: {line}");
    }
    let r = raw(addr, "GET /api/sweep?x=1 HTTP/1.1", "");
    let v = r.json();
    assert_eq!(v["field"], json!("x"));
    let msg = v["error"].as_str().unwrap();
    assert!(!msg.trim_end().ends_with("one of"), "{msg}");
    assert!(msg.contains("takes no query"), "{msg}");
    srv.stop();
}

#[test]
fn slow_and_idle_connections_are_closed_and_bounded() {
    use std::io::{Read, Write};
    use std::time::{Duration, Instant};
    let opts = flapscape::explore::server::Options {
        header_timeout: Duration::from_secs(1),
        max_connections: 3,
        ..Default::default()
    };
    let srv = flapscape::explore::server::start(
        explore_support::explorer(),
        "127.0.0.1:0".parse().unwrap(),
        opts,
    )
    .unwrap();
    let addr = srv.addr();
    // Half a header, then nothing: closed within the header timeout.
    let closed_within = |head: &str| {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(15))).unwrap();
        s.write_all(head.as_bytes()).unwrap();
        let t0 = Instant::now();
        let mut buf = Vec::new();
        let _ = s.read_to_end(&mut buf);
        (t0.elapsed(), String::from_utf8_lossy(&buf).into_owned())
    };
    let (t, _) = closed_within("GET /api/sweep HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: a");
    assert!(
        t < Duration::from_secs(5),
        "a slow header kept the connection {t:?}"
    );
    // A kept-alive connection that sends nothing more is closed too.
    let (t, body) = closed_within(&format!("GET /api/sweep HTTP/1.1\r\nHost: {addr}\r\n\r\n"));
    assert!(body.starts_with("HTTP/1.1 200"), "{body}");
    assert!(
        t < Duration::from_secs(5),
        "an idle connection stayed {t:?}"
    );
    // Three silent connections fill the server; a fourth is told so.
    let hold: Vec<_> = (0..3)
        .map(|_| std::net::TcpStream::connect(addr).unwrap())
        .collect();
    std::thread::sleep(Duration::from_millis(200));
    let line = status_line(addr, &format!("GET /api/sweep HTTP/1.1\r\nHost: {addr}"));
    assert!(line.contains(" 503 "), "{line}");
    drop(hold);
    // Once they time out or close, the server answers again.
    let t0 = Instant::now();
    loop {
        let line = status_line(addr, &format!("GET /api/sweep HTTP/1.1\r\nHost: {addr}"));
        if line.contains(" 200 ") {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(5), "{line}");
        std::thread::sleep(Duration::from_millis(100));
    }
    srv.stop();
}

/// `flapscape sweep SPEC --out DIR/store` with extra flags (no reduce).
fn sweep_store(dir: &std::path::Path, spec: &str, flags: &[&str]) -> std::path::PathBuf {
    let path = dir.join("spec.json");
    std::fs::write(&path, spec).unwrap();
    let out = dir.join("store");
    let mut args = vec![
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(flags);
    let s = cli(&args);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    out
}

fn explorer_of(dir: &std::path::Path) -> flapscape::explore::Explorer {
    let groups = flapscape::explore::load::load_dir(dir).unwrap();
    flapscape::explore::Explorer::new("t", groups).unwrap()
}

/// The yaw `flapscape <args> --json` prints.
fn cli_yaw(args: &[String]) -> f64 {
    let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
    a.push("--json");
    let out = cli(&a);
    assert!(
        out.status.success(),
        "{a:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    f(&v["yaw"])
}

#[test]
fn a_cell_s_simulate_line_reproduces_the_stored_cell() {
    // Two hinges (the stop angle only for the stop one), the SIMD lanes,
    // spec numerics, rigid twins: each cell's line, run by the CLI, gives
    // the stored yaw bit for bit.
    let spec = r#"{"hinge": ["linear", "stop"], "stop": 30, "freq": [100, 137.5],
        "kappa": [0.45, 0.5, 0.55], "k0": 1.2, "steps": 64, "transient": 6, "average": 3,
        "authority_ratio": true}"#;
    let tmp = tempfile::tempdir().unwrap();
    let dir = sweep_store(
        tmp.path(),
        spec,
        &["--backend", "cpu", "--precision", "f32-simd"],
    );
    let e = explorer_of(&dir);
    let arith = e.arithmetic.clone().unwrap();
    assert!(arith.starts_with("cpu_f32x8"), "{arith}");
    let mut checked = 0;
    for g in &e.groups {
        let yaw = &g.data.vars["yaw"].data;
        for (idx, &want) in yaw.indexed_iter() {
            let cell = e
                .cell_json(&g.name, ndarray::Dimension::slice(&idx))
                .unwrap();
            let c = &cell["command"];
            let args: Vec<String> = c["args"]
                .as_array()
                .unwrap()
                .iter()
                .map(|w| w.as_str().unwrap().to_string())
                .collect();
            let text = c["text"].as_str().unwrap();
            assert_eq!(text, format!("flapscape {}", args.join(" ")));
            assert!(
                text.contains("--backend cpu --precision f32-simd"),
                "{text}"
            );
            assert!(text.contains("--k0 1.2") == (g.name.is_empty()), "{text}");
            assert!(
                text.contains("--steps 64 --transient 6 --average 3"),
                "{text}"
            );
            let hinge = cell["simulate"]["hinge"].as_str().unwrap();
            assert!(text.contains(&format!("--hinge {hinge}")), "{text}");
            assert_eq!(text.contains("--stop 30"), hinge == "stop", "{text}");
            assert_eq!(cli_yaw(&args), want, "{text}");
            checked += 1;
        }
    }
    assert_eq!(checked, 12 + 6, "sweep cells and rigid twins");
}

#[test]
fn trace_csv_is_what_simulate_trace_writes() {
    let (e, srv) = start();
    let cell = e.cell_json("", &[4, 6, 0]).unwrap();
    let q = query_of(cell["simulate"].as_object().unwrap());
    let r = get(srv.addr(), &format!("/api/trace.csv?{q}"));
    assert_eq!(r.status, 200, "{}", r.body);
    assert!(r.header("content-type").unwrap().starts_with("text/csv"));
    assert!(r
        .header("content-disposition")
        .unwrap()
        .starts_with("attachment"));
    let header = r.body.lines().next().unwrap();
    assert_eq!(
        header,
        "t_ms,phi_rad,psi_rad,dphi_rad_per_ms,dpsi_rad_per_ms,m_act_uNm,lift_mN,drag_mN,yaw_moment_uNm"
    );
    // The cell's own simulate line (the f64 reference here) with --trace
    // writes the same bytes.
    let tmp = tempfile::tempdir().unwrap();
    let csv = tmp.path().join("trace.csv");
    let mut args: Vec<String> = cell["command"]["args"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect();
    assert!(args.join(" ").ends_with("--backend cpu --precision f64"));
    args.extend(["--trace".to_string(), csv.to_str().unwrap().to_string()]);
    let out = cli(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(r.body, std::fs::read_to_string(&csv).unwrap());
    let rows = r.body.lines().count() - 1;
    // steps × average samples, at the count auto chose.
    assert!(
        flapscape::steps::LADDER
            .iter()
            .any(|&n| rows == 4 * n as usize),
        "{rows} samples"
    );
    // Refused like /api/simulate, naming the field.
    let bad = get(srv.addr(), "/api/trace.csv?freq=abc");
    assert_eq!(bad.status, 400);
    assert_eq!(bad.json()["field"], json!("freq"));
    srv.stop();
}

/// A refined sweep (issue 19) of the linear hinge's freq × k₀ map, reduced.
const REFINED: &str = r#"{"freq": {"linspace": [80, 200, 9]}, "k0": {"logspace": [0.4, 4, 9]},
  "kappa": [0.45, 0.5, 0.55], "hinge": "linear", "steps": 64, "transient": 6, "average": 3,
  "authority_ratio": true, "refine": {"field": "authority_ratio", "level": 0, "start": 3}}"#;

#[test]
fn a_refined_store_says_which_cells_were_simulated() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = explore_support::sweep_dir(tmp.path(), REFINED);
    let e = explorer_of(&dir);
    let sweep = e.sweep_json(true);
    assert!(sweep["refine"]["simulations"].as_u64().unwrap() > 0);
    let sw = &e.groups[0].data;
    let v = e.field_json("yaw", Some("freq"), Some("k0"), &[]).unwrap();
    assert_eq!(v["at"]["kappa"]["index"], json!(1));
    let (mut run, mut total) = (0, 0);
    for j in 0..9 {
        for i in 0..9 {
            let s = sw.status[[i, j, 1]];
            assert_eq!(v["simulated"][j][i], json!(s != 255), "cell {i},{j}");
            run += usize::from(s != 255);
            total += 1;
        }
    }
    assert!(run > 0 && run < total, "{run} of {total} simulated");
    // A reduced cell was simulated when its design was (any κ); inferred
    // cells were not.
    let r = e
        .field_json("reduced/authority_ratio", Some("freq"), Some("k0"), &[])
        .unwrap();
    let mut inferred = 0;
    for j in 0..9 {
        for i in 0..9 {
            let any = (0..3).any(|k| sw.status[[i, j, k]] != 255);
            assert_eq!(r["simulated"][j][i], json!(any), "reduced cell {i},{j}");
            if r["status"][j][i] == json!(5) {
                assert!(!any);
                inferred += 1;
            }
        }
    }
    assert!(inferred > 0, "the reduction inferred cells");
    // A uniform store has no overlay.
    let (u, srv) = start();
    assert_eq!(u.sweep_json(true)["refine"], Value::Null);
    let s = get(srv.addr(), "/api/field?name=yaw").json();
    assert_eq!(s["simulated"], Value::Null);
    srv.stop();
}
