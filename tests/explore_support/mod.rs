//! Shared by the explore tests: a small real sweep computed in memory with
//! the CPU f64 reference (13 frequencies × 10 stiffnesses × 3 κ, linear
//! hinge, with rigid twins and a reduction), a running server over it, and a
//! raw-socket HTTP client (so paths reach the server exactly as written).
#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use flapscape::dataset::{self, Dataset, Variable};
use flapscape::explore::data::Group;
use flapscape::explore::{server, Explorer, Running};
use flapscape::reference::{run_batch, Precision};
use flapscape::summary::Status;
use flapscape::sweep::grid::Grid;
use flapscape::sweep::spec;
use ndarray::{ArrayD, IxDyn};
use serde_json::Value;

/// The spec of the test sweep (as a user would write it).
pub const SPEC: &str = r#"{"freq": {"linspace": [80, 200, 13]}, "k0": {"logspace": [0.5, 4, 10]}, "kappa": [0.45, 0.5, 0.55], "hinge": "linear", "authority_ratio": true}"#;

/// Run `grid` on the CPU f64 reference into a Dataset.
fn run_grid(grid: &Grid, num: &flapscape::params::Numerics, spec_json: &Value) -> Dataset {
    let params = grid.params_range(0, grid.len());
    let out = run_batch(&params, num, Precision::F64);
    let mut ds = dataset::from_summaries(grid, &out).unwrap();
    ds.attrs.insert("spec".into(), spec_json.clone());
    ds
}

/// The sweep `""`, its rigid twins and the reduction `reduced` (authority =
/// (τ(0.55) − τ(0.45)) / 0.1 over freq × k0, ok where both ends are ok).
pub fn groups() -> Vec<Group> {
    let s = spec::parse(SPEC).unwrap();
    let spec_json: Value = serde_json::from_str(SPEC).unwrap();
    let grid = Grid::new(&s);
    let sweep = run_grid(&grid, &s.numerics, &spec_json);
    let rigid = run_grid(&grid.rigid_twin(), &s.numerics, &spec_json);
    let (nf, nk) = (sweep.dims[0].len(), sweep.dims[1].len());
    let mut reduced = Dataset::new(sweep.dims[..2].to_vec());
    let yaw = &sweep.vars["yaw"].data;
    let auth = ArrayD::from_shape_fn(IxDyn(&[nf, nk]), |i| {
        (yaw[[i[0], i[1], 2]] - yaw[[i[0], i[1], 0]]) / (0.55 - 0.45)
    });
    let st = ArrayD::from_shape_fn(IxDyn(&[nf, nk]), |i| {
        sweep.status[[i[0], i[1], 0]].max(sweep.status[[i[0], i[1], 2]])
    });
    reduced
        .insert(
            "authority",
            Variable {
                units: "uN m".into(),
                long_name: "d yaw / d kappa at kappa = 0.5".into(),
                description: String::new(),
                flags: Vec::new(),
                data: auth,
            },
        )
        .unwrap();
    reduced.set_status(st).unwrap();
    vec![
        Group {
            name: String::new(),
            data: sweep,
        },
        Group {
            name: "rigid".into(),
            data: rigid,
        },
        Group {
            name: "reduced".into(),
            data: reduced,
        },
    ]
}

pub fn explorer() -> Explorer {
    Explorer::new("test sweep", groups()).unwrap()
}

/// A server over [`explorer`] on a free loopback port.
pub fn start() -> (Explorer, Running) {
    let e = explorer();
    let r = server::start(
        e.clone(),
        "127.0.0.1:0".parse().unwrap(),
        server::Options::default(),
    )
    .unwrap();
    (e, r)
}

/// A raw HTTP/1.1 response.
pub struct Response {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: String,
}

impl Response {
    pub fn json(&self) -> Value {
        serde_json::from_str(&self.body).unwrap_or_else(|e| {
            panic!("not JSON ({e}): {}", &self.body[..self.body.len().min(300)])
        })
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// Send `request_line` (e.g. "GET /api/sweep HTTP/1.1") as written.
pub fn raw(addr: SocketAddr, request_line: &str, extra_headers: &str) -> Response {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(
        s,
        "{request_line}\r\nHost: {addr}\r\nConnection: close\r\n{extra_headers}\r\n"
    )
    .unwrap();
    let mut bytes = Vec::new();
    s.read_to_end(&mut bytes).unwrap();
    parse_response(&bytes)
}

/// GET `path` (sent as written, no normalisation).
pub fn get(addr: SocketAddr, path: &str) -> Response {
    raw(addr, &format!("GET {path} HTTP/1.1"), "")
}

fn parse_response(bytes: &[u8]) -> Response {
    let text = String::from_utf8_lossy(bytes);
    let (head, body) = text.split_once("\r\n\r\n").expect("a response head");
    let mut lines = head.split("\r\n");
    let status: u16 = lines
        .next()
        .unwrap()
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let chunked = headers
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("transfer-encoding") && v.contains("chunked"));
    let body = if chunked {
        let mut out = String::new();
        let mut rest = body;
        loop {
            let (size, tail) = rest.split_once("\r\n").unwrap();
            let n = usize::from_str_radix(size.trim(), 16).unwrap();
            if n == 0 {
                break;
            }
            out.push_str(&tail[..n]);
            rest = &tail[n + 2..];
        }
        out
    } else {
        body.to_string()
    };
    Response {
        status,
        headers,
        body,
    }
}

/// `key=value&…` for a JSON object of scalars (numbers as Rust prints them).
pub fn query_of(map: &serde_json::Map<String, Value>) -> String {
    map.iter()
        .map(|(k, v)| {
            let s = match v {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            format!("{k}={s}")
        })
        .collect::<Vec<_>>()
        .join("&")
}

pub fn ok_code() -> u8 {
    Status::Ok as u8
}

/// JSON equality with numbers compared as f64 (a browser writes 130.0 as
/// 130); panics naming the first differing path.
pub fn assert_same(a: &Value, b: &Value, path: &str) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            assert_eq!(x.as_f64(), y.as_f64(), "{path}: {x} vs {y}")
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}: lengths");
            for (k, (p, q)) in x.iter().zip(y).enumerate() {
                assert_same(p, q, &format!("{path}[{k}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            let mut kx: Vec<&String> = x.keys().collect();
            let mut ky: Vec<&String> = y.keys().collect();
            kx.sort();
            ky.sort();
            assert_eq!(kx, ky, "{path}: keys");
            for (k, p) in x {
                assert_same(p, &y[k], &format!("{path}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{path}"),
    }
}

/// The `flapscape` binary.
pub fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_flapscape"))
}

/// `flapscape ARGS…`, which must succeed (else a panic with its stderr).
pub fn run_ok<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> std::process::Output {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}",
        args.iter().map(|a| a.as_ref()).collect::<Vec<_>>(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A `flapscape explore` process; killed when dropped, however the test ends.
pub struct ServerProcess(pub std::process::Child);

impl Drop for ServerProcess {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `flapscape sweep SPEC --out DIR/demo` then `reduce`: a finished, reduced sweep.
pub fn sweep_dir(dir: &std::path::Path, spec: &str) -> std::path::PathBuf {
    let path = dir.join("spec.json");
    std::fs::write(&path, spec).unwrap();
    let out = dir.join("demo");
    let s = bin()
        .args([
            "sweep",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let r = bin()
        .args(["reduce", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    out
}

/// Start `flapscape explore DIR --port 0` and read the URL it prints.
pub fn spawn_explore(dir: &std::path::Path) -> (ServerProcess, SocketAddr) {
    use std::io::BufRead;
    let mut child = bin()
        .args(["explore", dir.to_str().unwrap(), "--port", "0"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let guard = ServerProcess(child);
    let mut line = String::new();
    std::io::BufReader::new(stdout)
        .read_line(&mut line)
        .unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://127.0.0.1:"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"));
    let addr: SocketAddr = url
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .parse()
        .unwrap();
    (guard, addr)
}
