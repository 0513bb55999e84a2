//! The explorer's page in a real headless Chromium, driven over the Chrome
//! DevTools Protocol (a websocket, `tungstenite`): the page loads without
//! console errors, the heatmap's pixels follow the data's signs and mask, a
//! synthetic hover shows the right cell, a click draws the simulation whose
//! numbers are `/api/simulate`'s, the selectors and the map work from the
//! keyboard, the static page works from a file, and `flapscape explore` on
//! the README's demo sweep leads to its reversed island. A screenshot of
//! that goes to `results/explore/screenshot.png` (the README shows it).
//!
//! Without a browser the tests are skipped, unless FLAPSCAPE_REQUIRE_BROWSER=1
//! (CI sets it after `.ci/browser.sh`) makes them fail.

mod explore_support;

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use base64::Engine;
use explore_support::{assert_same, get, query_of, spawn_explore, start, sweep_dir};
use flapscape::dataset::Coord;
use serde_json::{json, Value};
use tungstenite::{Message, WebSocket};

fn find_browser() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("FLAPSCAPE_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in [
            "chromium",
            "chromium-browser",
            "google-chrome",
            "google-chrome-stable",
        ] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// The browser, or None (skip) when there is none and none is required.
fn browser_or_skip() -> Option<PathBuf> {
    match find_browser() {
        Some(p) => Some(p),
        None if std::env::var("FLAPSCAPE_REQUIRE_BROWSER").as_deref() == Ok("1") => {
            panic!("FLAPSCAPE_REQUIRE_BROWSER=1 but no chromium found on PATH (run .ci/browser.sh)")
        }
        None => {
            eprintln!(
                "skipping: no chromium on PATH (set FLAPSCAPE_REQUIRE_BROWSER=1 to fail instead)"
            );
            None
        }
    }
}

/// A headless Chromium and one page of it, attached over CDP.
struct Browser {
    child: Child,
    ws: WebSocket<TcpStream>,
    session: String,
    next_id: u64,
    events: Vec<Value>,
    _profile: tempfile::TempDir,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.ws.send(Message::text(
            json!({"id": 0, "method": "Browser.close"}).to_string(),
        ));
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Browser {
    fn launch(exe: &Path) -> Browser {
        let profile = tempfile::tempdir().unwrap();
        let mut child = Command::new(exe)
            .args([
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-dev-shm-usage",
                "--no-first-run",
                "--no-default-browser-check",
                "--disable-extensions",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
                "--mute-audio",
                "--remote-debugging-port=0",
                "--window-size=1400,900",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", exe.display()));
        // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/ID"
        let stderr = child.stderr.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut tx = Some(tx);
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(at) = line.find("ws://") {
                    if let Some(t) = tx.take() {
                        let _ = t.send(line[at..].trim().to_string());
                    }
                }
            }
        });
        let url = match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(u) => u,
            Err(_) => {
                let _ = child.kill();
                panic!("chromium printed no DevTools URL within 60 s");
            }
        };
        let hostport = url
            .trim_start_matches("ws://")
            .split('/')
            .next()
            .unwrap()
            .to_string();
        let stream = TcpStream::connect(&hostport).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        let (ws, _) = tungstenite::client(url.as_str(), stream).unwrap();
        let mut b = Browser {
            child,
            ws,
            session: String::new(),
            next_id: 1,
            events: Vec::new(),
            _profile: profile,
        };
        let target = b.call_browser("Target.createTarget", json!({"url": "about:blank"}));
        let id = target["targetId"].as_str().unwrap().to_string();
        let att = b.call_browser(
            "Target.attachToTarget",
            json!({"targetId": id, "flatten": true}),
        );
        b.session = att["sessionId"].as_str().unwrap().to_string();
        for m in ["Runtime.enable", "Log.enable", "Page.enable"] {
            b.call(m, json!({}));
        }
        b.call(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": 1400, "height": 900, "deviceScaleFactor": 1, "mobile": false}),
        );
        b
    }

    fn send(&mut self, method: &str, params: Value, session: bool) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let mut msg = json!({"id": id, "method": method, "params": params});
        if session {
            msg["sessionId"] = json!(self.session);
        }
        self.ws.send(Message::text(msg.to_string())).unwrap();
        loop {
            let m = self
                .ws
                .read()
                .unwrap_or_else(|e| panic!("CDP {method}: {e}"));
            let Message::Text(t) = m else { continue };
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            if v["id"] == json!(id) {
                if let Some(e) = v.get("error") {
                    panic!("CDP {method} failed: {e}");
                }
                return v["result"].clone();
            }
            if v.get("method").is_some() {
                self.events.push(v);
            }
        }
    }

    fn call_browser(&mut self, method: &str, params: Value) -> Value {
        self.send(method, params, false)
    }

    fn call(&mut self, method: &str, params: Value) -> Value {
        self.send(method, params, true)
    }

    /// Evaluate `expr` in the page (awaiting promises) and return its value.
    fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "returnByValue": true, "awaitPromise": true}),
        );
        if let Some(e) = r.get("exceptionDetails") {
            panic!("{expr}: {e}");
        }
        r["result"].get("value").cloned().unwrap_or(Value::Null)
    }

    /// Wait until `expr` is truthy (at most 60 s).
    fn wait_for(&mut self, expr: &str) {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let v = self.eval(&format!("!!({expr})"));
            if v == json!(true) {
                return;
            }
            assert!(Instant::now() < deadline, "timed out waiting for {expr}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn navigate(&mut self, url: &str) {
        self.call("Page.navigate", json!({"url": url}));
        self.wait_for("window.flapscape && window.flapscape.state.drawn");
    }

    fn mouse(&mut self, kind: &str, x: f64, y: f64) {
        let mut p = json!({"type": kind, "x": x, "y": y, "button": "none"});
        if kind != "mouseMoved" {
            p["button"] = json!("left");
            p["clickCount"] = json!(1);
        }
        self.call("Input.dispatchMouseEvent", p);
    }

    fn key(&mut self, key: &str, code: u32) {
        for kind in ["keyDown", "keyUp"] {
            self.call(
                "Input.dispatchKeyEvent",
                json!({"type": kind, "key": key, "code": key, "windowsVirtualKeyCode": code}),
            );
        }
    }

    /// Client coordinates of the centre of cell (i, j).
    fn cell_centre(&mut self, i: usize, j: usize) -> (f64, f64) {
        let p = self.eval(&format!("flapscape.cellCenter({i}, {j})"));
        (p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap())
    }

    /// Console errors, uncaught exceptions and failed loads so far.
    fn errors(&mut self) -> Vec<Value> {
        self.eval("1"); // drain pending events
        self.events
            .iter()
            .filter(|e| match e["method"].as_str() {
                Some("Runtime.exceptionThrown") => true,
                Some("Runtime.consoleAPICalled") => {
                    matches!(e["params"]["type"].as_str(), Some("error" | "assert"))
                }
                Some("Log.entryAdded") => e["params"]["entry"]["level"] == json!("error"),
                _ => false,
            })
            .cloned()
            .collect()
    }

    fn screenshot(&mut self, path: &Path) {
        let r = self.call("Page.captureScreenshot", json!({"format": "png"}));
        let png = base64::engine::general_purpose::STANDARD
            .decode(r["data"].as_str().unwrap())
            .unwrap();
        assert_eq!(&png[1..4], b"PNG");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, png).unwrap();
    }
}

/// JS's `Number(x.toPrecision(digits))` as text, for 1e-3 ≤ |x| < 1e5.
fn sig(x: f64, digits: i32) -> String {
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// What the tooltip shows for a coordinate: 4 significant digits.
fn sig4(x: f64) -> String {
    sig(x, 4)
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::NAN))
        .collect()
}

fn coord(c: &Coord) -> &[f64] {
    c.numbers().unwrap()
}

#[test]
fn the_page_draws_hovers_and_simulates_in_chromium() {
    let Some(exe) = browser_or_skip() else { return };
    let (e, srv) = start();
    let mut b = Browser::launch(&exe);
    b.navigate(&srv.url());
    assert_eq!(b.eval("flapscape.state.mode"), json!("server"));
    assert_eq!(
        b.eval("flapscape.state.slice.name"),
        json!("reduced/authority")
    );

    // --- the heatmap: every cell drawn, colours follow the data ----------
    let red = &e.groups[2].data;
    let auth = &red.vars["authority"].data;
    let (nf, nk) = (red.dims[0].len(), red.dims[1].len());
    let drawn = b.eval("flapscape.state.drawnSummary");
    assert_eq!(drawn["cells"], json!(nf * nk));
    assert_eq!(drawn["colourMap"], json!("diverging"));
    assert_eq!(drawn["logY"], json!(true), "k0 was log-spaced");
    assert_eq!(drawn["logX"], json!(false));
    let masked = red.status.iter().filter(|&&s| s != 0).count();
    assert_eq!(drawn["masked"], json!(masked));
    assert!(
        drawn["contourSegments"].as_u64().unwrap() > 0,
        "the reversed island has a zero contour"
    );
    let lim = b.eval("flapscape.state.slice.limit").as_f64().unwrap();
    let px = b.eval(
        "(() => { const g = flapscape.state.geometry, c = document.getElementById('map');
           const k = c.getContext('2d'), dpr = c.width / c.getBoundingClientRect().width, out = [];
           for (let j = 0; j < g.ny; j++) for (let i = 0; i < g.nx; i++) {
             const p = g.centre(i, j), d = k.getImageData(Math.round(p.x * dpr), Math.round(p.y * dpr), 1, 1).data;
             out.push([i, j, d[0], d[1], d[2]]); }
           return out; })()",
    );
    let (mut checked, mut on_line) = (0, 0);
    for p in px.as_array().unwrap() {
        let v: Vec<i64> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_i64().unwrap())
            .collect();
        let (i, j, r, g, bl) = (v[0] as usize, v[1] as usize, v[2], v[3], v[4]);
        let (z, st) = (auth[[i, j]], red.status[[i, j]]);
        if st != 0 {
            assert_eq!((r, g, bl), (165, 165, 165), "masked cell {i},{j}");
            continue;
        }
        if r < 60 && g < 60 && bl < 60 {
            on_line += 1; // the zero contour crosses this centre
            continue;
        }
        if z > 0.2 * lim {
            assert!(
                r > bl + 20,
                "cell {i},{j} z={z} should be red: {r},{g},{bl}"
            );
            checked += 1;
        } else if z < -0.2 * lim {
            assert!(
                bl > r + 20,
                "cell {i},{j} z={z} should be blue: {r},{g},{bl}"
            );
            checked += 1;
        }
    }
    assert!(checked > nf * nk / 2, "{checked} cells checked");
    assert!(
        on_line < nf * nk / 20,
        "{on_line} centres under the contour"
    );

    // --- hover: the right cell's parameters, values and status ------------
    let (i, j) = (5, 3);
    let (x, y) = b.cell_centre(i, j);
    b.mouse("mouseMoved", x, y);
    b.wait_for(&format!(
        "flapscape.state.hover && flapscape.state.hover.cell && flapscape.state.hover.i === {i} && flapscape.state.hover.j === {j}"
    ));
    let cell = b.eval("flapscape.state.hover.cell");
    let freq = coord(&red.dims[0].coord)[i];
    let k0 = coord(&red.dims[1].coord)[j];
    assert_same(&cell["params"], &json!({"freq": freq, "k0": k0}), "params");
    assert_eq!(cell["values"]["authority"].as_f64().unwrap(), auth[[i, j]]);
    let tip = b.eval("document.getElementById('tooltip').hidden ? '' : document.getElementById('tooltip').innerText");
    let tip = tip.as_str().unwrap();
    for want in [
        "freq",
        &sig4(freq),
        "k0",
        &sig4(k0),
        // The API's readable unit (`unit_text`), not the UDUNITS "uN m rad-1".
        "µN·m/rad",
        "authority",
        "status: ok",
    ] {
        assert!(tip.contains(want), "tooltip lacks {want:?}: {tip}");
    }

    // --- click: the trace plot holds /api/simulate's numbers -------------
    b.mouse("mousePressed", x, y);
    b.mouse("mouseReleased", x, y);
    b.wait_for("flapscape.state.sim && !flapscape.state.simulating");
    let sim = b.eval("flapscape.state.sim");
    assert_same(&sim["index"], &json!([i, j]), "index");
    let api = get(
        srv.addr(),
        &format!(
            "/api/simulate?{}",
            query_of(sim["query"].as_object().unwrap())
        ),
    )
    .json();
    assert_same(&sim["response"], &api, "response"); // the page shows what /api/simulate answers
                                                     // …which is the stored sweep's own f64 result for this design at κ = 0.5.
    let yaw = &e.groups[0].data.vars["yaw"].data;
    assert_eq!(api["summary"]["yaw"].as_f64().unwrap(), yaw[[i, j, 1]]);
    assert_eq!(
        api["kappa_scan"]["d_yaw_d_kappa"].as_f64().unwrap(),
        auth[[i, j]]
    );
    let plots = b.eval("flapscape.state.plots");
    let deg = 180.0 / std::f64::consts::PI;
    let period = api["period_ms"].as_f64().unwrap();
    let t: Vec<f64> = numbers(&api["trace"]["t"])
        .iter()
        .map(|t| t / period)
        .collect();
    for (id, key, scale) in [
        ("phi", "phi", deg),
        ("psi", "psi", deg),
        ("m_act", "m_act", 1.0),
        ("lift", "lift", 1.0),
        ("drag", "drag", 1.0),
    ] {
        let want: Vec<f64> = numbers(&api["trace"][key])
            .iter()
            .map(|v| v * scale)
            .collect();
        assert_eq!(numbers(&plots[id]["y"]), want, "{id}");
        assert_eq!(numbers(&plots[id]["x"]), t, "{id} against t/T");
        assert_eq!(
            plots[id]["points"],
            json!(want.len()),
            "{id}: every sample drawn"
        );
    }
    assert_eq!(
        numbers(&plots["tau_kappa"]["y"]),
        numbers(&api["kappa_scan"]["yaw"])
    );
    let svgs = b.eval("document.querySelectorAll('#plots svg polyline').length");
    assert_eq!(svgs, json!(6));

    // --- the keyboard: map cursor, Enter simulates; selectors, sliders ----
    b.eval("document.getElementById('map').focus()");
    b.key("ArrowRight", 39);
    b.wait_for(&format!(
        "flapscape.state.cursor.i === {} && flapscape.state.hover.i === {}",
        i + 1,
        i + 1
    ));
    b.key("Enter", 13);
    b.wait_for(&format!(
        "flapscape.state.sim.index[0] === {} && !flapscape.state.simulating",
        i + 1
    ));
    b.eval("flapscape.select('field', 'yaw')");
    b.wait_for("flapscape.state.slice.name === 'yaw' && document.getElementById('slider-kappa')");
    assert_eq!(b.eval("flapscape.state.slice.at.kappa.index"), json!(1));
    b.eval("document.getElementById('slider-kappa').focus()");
    b.key("ArrowLeft", 37);
    b.wait_for("flapscape.state.slice.at.kappa.index === 0");
    let v = b
        .eval("flapscape.state.slice.values[2][4]")
        .as_f64()
        .unwrap();
    assert_eq!(
        v,
        yaw[[4, 2, 0]],
        "yaw at freq index 4, k0 index 2, κ = 0.45"
    );
    b.eval("document.getElementById('xaxis').focus()");
    b.eval("flapscape.select('xaxis', 'kappa')");
    b.wait_for(
        "flapscape.state.slice.x.name === 'kappa' && document.getElementById('slider-freq')",
    );

    // --- a click in the reversed island --------------------------------
    b.eval("flapscape.select('field', 'reduced/authority')");
    b.wait_for("flapscape.state.slice.name === 'reduced/authority'");
    let (mut bi, mut bj, mut lowest) = (0, 0, f64::INFINITY);
    for ((ii, jj), &z) in auth.indexed_iter().map(|(ix, z)| ((ix[0], ix[1]), z)) {
        if red.status[[ii, jj]] == 0 && z < lowest {
            (bi, bj, lowest) = (ii, jj, z);
        }
    }
    assert!(lowest < 0.0, "the test sweep has a reversed island");
    let (x, y) = b.cell_centre(bi, bj);
    b.mouse("mousePressed", x, y);
    b.mouse("mouseReleased", x, y);
    b.wait_for(&format!(
        "flapscape.state.sim.index[0] === {bi} && flapscape.state.sim.index[1] === {bj} && !flapscape.state.simulating"
    ));
    let d = b.eval("flapscape.state.sim.response.kappa_scan.d_yaw_d_kappa");
    assert_eq!(d.as_f64().unwrap(), lowest);

    let errors = b.errors();
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    drop(b);
    srv.stop();
}

#[test]
fn the_static_page_works_from_a_file() {
    let Some(exe) = browser_or_skip() else { return };
    let e = explore_support::explorer();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("explore.html");
    std::fs::write(&file, flapscape::explore::page::static_page(&e)).unwrap();
    let mut b = Browser::launch(&exe);
    b.navigate(&format!("file://{}", file.display()));
    assert_eq!(b.eval("flapscape.state.mode"), json!("static"));
    let red = &e.groups[2].data;
    let drawn = b.eval("flapscape.state.drawnSummary");
    assert_eq!(drawn["cells"], json!(red.len()));
    let (i, j) = (7, 2);
    let (x, y) = b.cell_centre(i, j);
    b.mouse("mouseMoved", x, y);
    b.wait_for("flapscape.state.hover && flapscape.state.hover.cell");
    let cell = b.eval("flapscape.state.hover.cell");
    assert_same(
        &cell["params"],
        &json!({"freq": coord(&red.dims[0].coord)[i], "k0": coord(&red.dims[1].coord)[j]}),
        "params",
    );
    let want = red.vars["authority"].data[[i, j]];
    let got = cell["values"]["authority"].as_f64().unwrap();
    assert!((got - want).abs() <= 1e-7 * want.abs(), "{got} vs {want}");
    b.mouse("mousePressed", x, y);
    b.mouse("mouseReleased", x, y);
    b.wait_for("document.getElementById('simStatus').innerText.includes('static page')");
    assert_eq!(b.eval("flapscape.state.sim"), Value::Null);
    let errors = b.errors();
    assert!(errors.is_empty(), "console errors: {errors:#?}");
}

/// The README's demo spec, on the CPU (f64).
const DEMO_SPEC: &str = r#"{"freq": {"linspace": [80, 200, 25]},
 "k0": {"logspace": [0.5, 4, 20]},
 "kappa": [0.45, 0.5, 0.55],
 "hinge": "linear",
 "authority_ratio": true,
 "backend": "cpu"}"#;

#[test]
fn a_newcomer_explores_the_readme_demo() {
    let Some(exe) = browser_or_skip() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let demo = sweep_dir(tmp.path(), DEMO_SPEC);
    let (server, addr) = spawn_explore(&demo);
    let mut b = Browser::launch(&exe);
    b.navigate(&format!("http://{addr}/"));
    assert_eq!(
        b.eval("flapscape.state.slice.name"),
        json!("reduced/authority_ratio")
    );
    // The reversed island: the ok cell with the most negative authority ratio.
    let f = get(addr, "/api/field?name=reduced/authority_ratio&x=freq&y=k0").json();
    let (mut bi, mut bj, mut lowest) = (0, 0, f64::INFINITY);
    for (j, row) in f["values"].as_array().unwrap().iter().enumerate() {
        for (i, z) in row.as_array().unwrap().iter().enumerate() {
            if f["status"][j][i] == json!(0) && z.as_f64().unwrap() < lowest {
                (bi, bj, lowest) = (i, j, z.as_f64().unwrap());
            }
        }
    }
    assert!(lowest < 0.0, "the demo map has a reversed island");
    let (x, y) = b.cell_centre(bi, bj);
    b.mouse("mouseMoved", x, y);
    b.wait_for(&format!(
        "flapscape.state.hover && flapscape.state.hover.cell && flapscape.state.hover.i === {bi} && flapscape.state.hover.j === {bj}"
    ));
    let freq = f["x"]["values"][bi].as_f64().unwrap();
    let k0 = f["y"]["values"][bj].as_f64().unwrap();
    let tip = b.eval("document.getElementById('tooltip').innerText");
    let tip = tip.as_str().unwrap();
    for want in [
        sig4(freq),
        sig4(k0),
        "µN·m/rad".to_string(),
        sig(lowest, 5),
        "status: ok".to_string(),
    ] {
        assert!(tip.contains(&want), "tooltip lacks {want:?}: {tip}");
    }
    b.mouse("mousePressed", x, y);
    b.mouse("mouseReleased", x, y);
    b.wait_for("flapscape.state.sim && !flapscape.state.simulating");
    let sim = b.eval("flapscape.state.sim");
    let api = get(
        addr,
        &format!(
            "/api/simulate?{}",
            query_of(sim["query"].as_object().unwrap())
        ),
    )
    .json();
    assert_same(&sim["response"], &api, "response");
    // The design is the stored sweep's cell at κ = 0.5, reversed: ∂τ/∂κ < 0.
    let stored = get(addr, &format!("/api/cell?group=&index={bi},{bj},1")).json();
    assert_eq!(api["summary"]["yaw"], stored["values"]["yaw"]);
    let slope = api["kappa_scan"]["d_yaw_d_kappa"].as_f64().unwrap();
    let reduced = get(addr, &format!("/api/cell?group=reduced&index={bi},{bj}")).json();
    let auth = reduced["values"]["authority"].as_f64().unwrap();
    assert!(
        slope < 0.0 && (slope - auth).abs() <= 1e-9 * auth.abs(),
        "{slope} vs {auth}"
    );
    b.mouse("mouseMoved", x + 1.0, y);
    b.wait_for("flapscape.state.hover && flapscape.state.hover.cell");
    let shot = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/explore/screenshot.png");
    b.screenshot(&shot);
    let errors = b.errors();
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    drop(b);
    drop(server);
}
