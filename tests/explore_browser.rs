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

    /// Load `url` afresh (a new document even when only the hash differs).
    fn load(&mut self, url: &str) {
        self.call("Page.navigate", json!({"url": "about:blank"}));
        self.wait_for("location.href === 'about:blank'");
        self.navigate(url);
    }

    /// Whether the tooltip is hidden.
    fn tip_hidden(&mut self) -> bool {
        self.eval("document.getElementById('tooltip').hidden") == json!(true)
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
    assert!(b.tip_hidden(), "the tooltip hides after the click");

    // The copyable line: the CLI runs it and prints the stored yaw.
    let text = b.eval("document.getElementById('commandText').textContent");
    let words: Vec<&str> = text.as_str().unwrap().split_whitespace().collect();
    assert_eq!(words[..2], ["flapscape", "simulate"], "{text}");
    let mut json_args = words[1..].to_vec();
    json_args.push("--json");
    let out = explore_support::run_ok(&json_args);
    let printed: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(printed["yaw"], stored["values"]["yaw"], "{text}");
    for want in [
        "--hinge linear".to_string(),
        format!("--freq {freq}"),
        format!("--k0 {k0}"),
        "--backend cpu --precision f64".to_string(),
    ] {
        assert!(
            text.as_str().unwrap().contains(&want),
            "{want} not in {text}"
        );
    }
    // The CSV download is the trace that line's --trace writes.
    let downloads = tempfile::tempdir().unwrap();
    b.call_browser(
        "Browser.setDownloadBehavior",
        json!({"behavior": "allow", "downloadPath": downloads.path().to_str().unwrap()}),
    );
    let name = b.eval("document.getElementById('traceCsv').download");
    b.eval("document.getElementById('traceCsv').click()");
    // The finished file (Chromium writes a .crdownload first, then renames).
    let deadline = Instant::now() + Duration::from_secs(60);
    let file = loop {
        let done: Vec<PathBuf> = std::fs::read_dir(downloads.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        if let [one] = done.as_slice() {
            break one.clone();
        }
        assert!(Instant::now() < deadline, "no download in 60 s: {done:?}");
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(
        file.file_name().unwrap().to_str(),
        name.as_str(),
        "named by the page"
    );
    let csv = tmp.path().join("cli-trace.csv");
    let mut trace_args = words[1..].to_vec();
    trace_args.extend(["--trace", csv.to_str().unwrap()]);
    explore_support::run_ok(&trace_args);
    let want = std::fs::read_to_string(&csv).unwrap();
    assert!(
        want.starts_with("t_ms,phi_rad,psi_rad,"),
        "header with units"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), want);

    // For the screenshot: leave the clicked cell and come back (the tooltip
    // stays hidden while the pointer has not left it).
    let (nx, ny) = b.cell_centre(if bi > 0 { bi - 1 } else { bi + 1 }, bj);
    b.mouse("mouseMoved", nx, ny);
    b.mouse("mouseMoved", x + 1.0, y);
    b.wait_for(&format!(
        "flapscape.state.hover.i === {bi} && flapscape.state.hover.cell && !document.getElementById('tooltip').hidden"
    ));
    let shot = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/explore/screenshot.png");
    b.screenshot(&shot);
    let errors = b.errors();
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    drop(b);
    drop(server);
}

/// The RGB of the map's pixel at the centre of cell (i, j).
fn centre_pixel(b: &mut Browser, i: usize, j: usize) -> (i64, i64, i64) {
    let v = b.eval(&format!(
        "(() => {{ const g = flapscape.state.geometry, c = document.getElementById('map');
           const dpr = c.width / c.getBoundingClientRect().width, p = g.centre({i}, {j});
           return Array.from(c.getContext('2d').getImageData(Math.round(p.x * dpr), Math.round(p.y * dpr), 1, 1).data); }})()"
    ));
    let c: Vec<i64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_i64().unwrap())
        .collect();
    (c[0], c[1], c[2])
}

#[test]
fn the_view_round_trips_through_the_url() {
    let Some(exe) = browser_or_skip() else { return };
    let (e, srv) = start();
    let sweep = &e.groups[0].data;
    let yaw = &sweep.vars["yaw"].data;
    // Limits that saturate part of the map: ±¼ of the largest |yaw| at κ = 0.45.
    let big = yaw
        .indexed_iter()
        .filter(|(ix, z)| ix[2] == 0 && sweep.status[ix.clone()] == 0 && z.is_finite())
        .map(|(_, z)| z.abs())
        .fold(0.0, f64::max);
    let (lo, hi) = (-0.25 * big, 0.125 * big);
    let mut b = Browser::launch(&exe);
    b.load(&format!(
        "{}#field=yaw&x=k0&y=freq&at.kappa=0.45&cmin={lo}&cmax={hi}",
        srv.url()
    ));
    assert_eq!(b.eval("flapscape.state.slice.name"), json!("yaw"));
    assert_eq!(b.eval("flapscape.state.slice.x.name"), json!("k0"));
    assert_eq!(b.eval("flapscape.state.slice.y.name"), json!("freq"));
    assert_eq!(b.eval("flapscape.state.slice.at.kappa.index"), json!(0));
    assert_eq!(
        b.eval("document.getElementById('notice').hidden"),
        json!(true)
    );
    let d = b.eval("flapscape.state.drawnSummary");
    assert_eq!(d["lo"].as_f64(), Some(lo));
    assert_eq!(d["hi"].as_f64(), Some(hi));
    assert_eq!(d["autoLimits"], json!(false));
    assert_eq!(d["samples"], json!(0), "a uniform store has no overlay");
    assert_eq!(
        b.eval("document.getElementById('samplesBox').hidden"),
        json!(true)
    );
    assert_eq!(
        b.eval("Number(document.getElementById('cmin').value)")
            .as_f64(),
        Some(lo)
    );
    // Cells beyond the limits take the colour map's end colours.
    let mut saturated = 0;
    for j in 0..sweep.dims[0].len() {
        for i in 0..sweep.dims[1].len() {
            let (z, st) = (yaw[[j, i, 0]], sweep.status[[j, i, 0]]);
            if st != 0 || !(z > 1.05 * hi || z < 1.05 * lo) {
                continue;
            }
            let px = centre_pixel(&mut b, i, j);
            if px.0 < 60 && px.1 < 60 && px.2 < 60 {
                continue; // under the zero contour
            }
            let want = if z > 0.0 {
                (178, 24, 43)
            } else {
                (33, 102, 172)
            };
            assert_eq!(px, want, "cell k0 {i}, freq {j}: yaw {z}");
            saturated += 1;
        }
    }
    assert!(saturated > 0, "some cells lie beyond the limits");

    // The page's own changes go into the URL, and a reload restores them.
    b.eval("(() => { const s = document.getElementById('slider-kappa'); s.value = 2; s.dispatchEvent(new Event('input')); })()");
    b.wait_for(
        "flapscape.state.slice.at.kappa.index === 2 && location.hash.includes('at.kappa=0.55')",
    );
    let hash = b.eval("location.hash").as_str().unwrap().to_string();
    for want in ["field=yaw", "x=k0", "y=freq", "cmin=", "cmax="] {
        assert!(hash.contains(want), "{want} not in {hash}");
    }
    let view = "JSON.stringify([flapscape.state.field, flapscape.state.x, flapscape.state.y, flapscape.state.slice.at, flapscape.state.clim, flapscape.state.drawnSummary])";
    let before = b.eval(view);
    b.load(&format!("{}{hash}", srv.url()));
    assert_eq!(
        b.eval(view),
        before,
        "the reloaded link shows the same view"
    );
    let z = b.eval("flapscape.state.slice.values[3][5]");
    assert_eq!(
        z.as_f64().unwrap_or(f64::NAN).to_bits(),
        yaw[[3, 5, 2]].to_bits()
    );
    // Editing the hash by hand changes the view.
    b.eval("location.hash = '#field=lift&x=freq&y=k0'");
    b.wait_for("flapscape.state.slice.name === 'lift' && flapscape.state.drawnSummary.autoLimits");

    // The colour-limit control: min/max typed, refused when min ≥ max, auto.
    let set = |b: &mut Browser, lo: &str, hi: &str| {
        b.eval(&format!(
            "(() => {{ for (const [id, v] of [['cmin', '{lo}'], ['cmax', '{hi}']]) {{
                 const e = document.getElementById(id); e.value = v; e.dispatchEvent(new Event('change')); }} }})()"
        ));
    };
    set(&mut b, "0.1", "0.3");
    b.wait_for("flapscape.state.drawnSummary.lo === 0.1 && flapscape.state.drawnSummary.hi === 0.3 && location.hash.includes('cmin=0.1')");
    set(&mut b, "0.5", "0.2");
    assert_eq!(
        b.eval("document.getElementById('cmax').classList.contains('bad')"),
        json!(true)
    );
    assert_eq!(
        b.eval("flapscape.state.drawnSummary.hi"),
        json!(0.3),
        "a bad pair is not drawn"
    );
    b.eval("document.getElementById('cauto').click()");
    b.wait_for("flapscape.state.drawnSummary.autoLimits && !location.hash.includes('cmin')");
    assert_eq!(b.eval("document.getElementById('cmin').value"), json!(""));

    // Values the store cannot show fall back, with a visible notice.
    b.load(&format!("{}#field=nope", srv.url()));
    assert_eq!(
        b.eval("flapscape.state.slice.name"),
        json!("reduced/authority")
    );
    let notice = b.eval("document.getElementById('notice').hidden ? '' : document.getElementById('notice').innerText");
    assert!(notice.as_str().unwrap().contains("\"nope\""), "{notice}");
    b.load(&format!(
        "{}#field=yaw&x=zz&at.kappa=0.47&cmin=abc&bogus=1",
        srv.url()
    ));
    assert_eq!(b.eval("flapscape.state.slice.x.name"), json!("freq"));
    assert_eq!(b.eval("flapscape.state.slice.at.kappa.index"), json!(0));
    assert_eq!(
        b.eval("flapscape.state.drawnSummary.autoLimits"),
        json!(true)
    );
    let notice = b.eval("document.getElementById('notice').innerText");
    let notice = notice.as_str().unwrap();
    for want in ["\"zz\"", "0.47", "nearest, 0.45", "\"abc\"", "\"bogus\""] {
        assert!(notice.contains(want), "notice lacks {want}: {notice}");
    }
    let errors = b.errors();
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    drop(b);
    srv.stop();
}

#[test]
fn the_tooltip_hides_after_a_click() {
    let Some(exe) = browser_or_skip() else { return };
    let (_e, srv) = start();
    let mut b = Browser::launch(&exe);
    b.navigate(&srv.url());
    let (x, y) = b.cell_centre(5, 3);
    b.mouse("mouseMoved", x, y);
    b.wait_for("flapscape.state.hover && flapscape.state.hover.cell && !document.getElementById('tooltip').hidden");
    b.mouse("mousePressed", x, y);
    b.mouse("mouseReleased", x, y);
    assert!(b.tip_hidden(), "hidden at the click");
    b.wait_for("flapscape.state.sim && !flapscape.state.simulating");
    // Moving inside the clicked cell does not bring it back…
    b.mouse("mouseMoved", x + 1.0, y + 1.0);
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        b.tip_hidden(),
        "hidden while the pointer stays in the clicked cell"
    );
    // …another cell does.
    let (x2, y2) = b.cell_centre(6, 3);
    b.mouse("mouseMoved", x2, y2);
    b.wait_for("flapscape.state.hover.i === 6 && !document.getElementById('tooltip').hidden");
    // Hover, click at once: the hover's late answer does not show it again.
    let (x3, y3) = b.cell_centre(7, 4);
    b.mouse("mouseMoved", x3, y3);
    b.mouse("mousePressed", x3, y3);
    b.mouse("mouseReleased", x3, y3);
    b.wait_for("flapscape.state.sim.index[0] === 7 && !flapscape.state.simulating");
    std::thread::sleep(Duration::from_millis(300));
    assert!(b.tip_hidden(), "a late hover answer does not reopen it");
    // Leaving the map hides it.
    b.mouse("mouseMoved", x2, y2);
    b.wait_for("!document.getElementById('tooltip').hidden");
    b.mouse("mouseMoved", 3.0, 3.0);
    b.wait_for("document.getElementById('tooltip').hidden");
    let errors = b.errors();
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    drop(b);
    srv.stop();
}

/// A refined sweep (issue 19), reduced: 9 × 9 finest, started at 3 × 3.
const REFINED_SPEC: &str = r#"{"freq": {"linspace": [80, 200, 9]}, "k0": {"logspace": [0.4, 4, 9]},
  "kappa": [0.45, 0.5, 0.55], "hinge": "linear", "steps": 64, "transient": 6, "average": 3,
  "authority_ratio": true, "refine": {"field": "authority_ratio", "level": 0, "start": 3},
  "backend": "cpu"}"#;

#[test]
fn a_refined_store_shows_where_it_simulated() {
    let Some(exe) = browser_or_skip() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let dir = sweep_dir(tmp.path(), REFINED_SPEC);
    let (server, addr) = spawn_explore(&dir);
    let mut b = Browser::launch(&exe);
    b.navigate(&format!("http://{addr}/"));
    assert_eq!(
        b.eval("document.getElementById('samplesBox').hidden"),
        json!(false)
    );
    assert_eq!(
        b.eval("document.getElementById('samples').checked"),
        json!(true)
    );
    let want = b.eval("flapscape.state.slice.simulated.flat().filter((s) => s).length");
    let d = b.eval("flapscape.state.drawnSummary");
    assert_eq!(d["samples"], want, "one dot per simulated cell");
    let (n, cells) = (want.as_u64().unwrap(), d["cells"].as_u64().unwrap());
    assert!(n > 0 && n < cells, "{n} of {cells} cells simulated");
    // The dots are the API's simulated cells.
    let f = get(addr, "/api/field?name=reduced/authority_ratio&x=freq&y=k0").json();
    assert_eq!(b.eval("flapscape.state.slice.simulated"), f["simulated"]);
    let (i, j) = (0..81)
        .map(|k| (k % 9, k / 9))
        .find(|&(i, j)| f["simulated"][j][i] == json!(true))
        .unwrap();
    let px = centre_pixel(&mut b, i, j);
    assert!(
        px.0 < 60 && px.1 < 60 && px.2 < 60,
        "a dark dot at {i},{j}: {px:?}"
    );
    // Switched off, in the URL, and so after a reload.
    b.eval("(() => { const c = document.getElementById('samples'); c.checked = false; c.dispatchEvent(new Event('change')); })()");
    b.wait_for("flapscape.state.drawnSummary.samples === 0 && location.hash.includes('samples=0')");
    let hash = b.eval("location.hash").as_str().unwrap().to_string();
    b.load(&format!("http://{addr}/{hash}"));
    assert_eq!(
        b.eval("document.getElementById('samples').checked"),
        json!(false)
    );
    assert_eq!(b.eval("flapscape.state.drawnSummary.samples"), json!(0));
    let errors = b.errors();
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    drop(b);
    drop(server);
}
