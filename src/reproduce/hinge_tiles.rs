//! The stop hinge's design map (k₀ × ψ₀ at each design's max-L/D
//! frequency) by refinement, in tiles: the design domain is cut into
//! tiles whose corners lie on the coarse (start) grid; each tile is its
//! own refined sweep (`"refine": {"operating_point": "max-lift-to-drag",
//! "field": "operating_point/authority_ratio"}`) run in memory
//! ([`crate::sweep::refine::run_in_memory`]), reduced to its operating points (the designs it did not simulate
//! filled as `reduce --operating-point` fills them), and the tiles' maps
//! are stitched (a shared edge is the same designs in both tiles, refined
//! from the same corners). A tile's finest grid is small enough to hold
//! densely in memory, where the whole map's (≈ 19 M cells) is not.

use super::ReproduceError;
use crate::dataset::STATUS_NOT_RUN;
use crate::engine::Backend;
use crate::operating_point::{operating_point, Criterion};
use crate::sweep::{self, spec};

/// The tiled map's grid: `tiles × tiles` tiles of `tile × tile` designs
/// (so `tiles·(tile − 1) + 1` designs per axis), each refined from
/// `start` points per axis.
#[derive(Clone, Copy, Debug)]
pub struct Tiling {
    /// Frequencies (Hz): first, last, count.
    pub freq: (f64, f64, usize),
    /// k₀ (µN·m/rad, log-spaced) and ψ₀ (°): first, last.
    pub k0: (f64, f64),
    pub stop: (f64, f64),
    pub tiles: usize,
    pub tile: usize,
    pub start: usize,
    /// `--quick` numerics (64 steps, 6 + 2 cycles).
    pub quick: bool,
}

/// 4 × 4 tiles of 41 × 41 designs: 161 k₀ × 161 ψ₀, 60–300 Hz every
/// 1 Hz, κ × 3 (18.7 M finest cells); start 6 per tile (21 per axis).
pub const FULL: Tiling = Tiling {
    freq: (60.0, 300.0, 241),
    k0: (0.3, 10.0),
    stop: (20.0, 120.0),
    tiles: 4,
    tile: 41,
    start: 6,
    quick: false,
};

/// `--quick`: 2 × 2 tiles of 5 × 5 designs (9 × 9), 9 frequencies.
pub const QUICK: Tiling = Tiling {
    freq: (80.0, 240.0, 9),
    k0: (0.5, 4.0),
    stop: (30.0, 90.0),
    tiles: 2,
    tile: 5,
    start: 3,
    quick: true,
};

impl Tiling {
    /// Designs per axis.
    pub fn per_axis(&self) -> usize {
        self.tiles * (self.tile - 1) + 1
    }

    /// The same map as one refined sweep (one tile, the same start grid).
    pub fn untiled(&self) -> Tiling {
        Tiling {
            tiles: 1,
            tile: self.per_axis(),
            start: self.tiles * (self.start - 1) + 1,
            ..*self
        }
    }

    pub fn k0s(&self) -> Vec<f64> {
        let (a, b, n) = (self.k0.0.ln(), self.k0.1.ln(), self.per_axis());
        (0..n)
            .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
            .collect()
    }

    pub fn stops(&self) -> Vec<f64> {
        let (a, b, n) = (self.stop.0, self.stop.1, self.per_axis());
        (0..n)
            .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// The frequencies, for the linear hinge's spec.
    pub fn freq_json(&self) -> String {
        format!(
            r#"{{"linspace": [{}, {}, {}]}}"#,
            self.freq.0, self.freq.1, self.freq.2
        )
    }

    pub fn numerics(&self) -> &'static str {
        if self.quick {
            r#", "steps": 64, "transient": 6, "average": 2"#
        } else {
            ""
        }
    }

    /// The refined spec of the tile whose designs are `ks × ss`.
    fn tile_spec(&self, ks: &[f64], ss: &[f64]) -> String {
        format!(
            r#"{{"freq": {}, "k0": {}, "stop": {}, "kappa": [0.45, 0.5, 0.55], "hinge": "stop", "authority_ratio": true{}, "refine": {{"operating_point": "max-lift-to-drag", "field": "operating_point/authority_ratio", "start": {}}}}}"#,
            self.freq_json(),
            list(ks),
            list(ss),
            self.numerics(),
            self.start
        )
    }
}

/// A JSON list of exact values (shortest round-trip spelling).
pub fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}

/// The operating-point variables the map keeps.
pub const VARS: [&str; 6] = [
    "freq",
    "edge",
    "lift_to_drag",
    "psi_abs_mean",
    "authority",
    "authority_ratio",
];

/// The stitched map, per design `[k0, stop]` row-major.
#[derive(Clone, Debug, Default)]
pub struct TiledMap {
    pub k0s: Vec<f64>,
    pub stops: Vec<f64>,
    /// [`VARS`], in order.
    pub vars: Vec<Vec<f64>>,
    /// The operating point's status (5 = inferred: not simulated, filled).
    pub status: Vec<u8>,
    /// Designs the refinement simulated (at some frequency).
    pub simulated: Vec<bool>,
    /// Simulations per tile (sweep and rigid twins), tile row-major.
    pub tile_simulations: Vec<u64>,
    pub rigid_simulations: u64,
    pub compute_s: f64,
}

impl TiledMap {
    pub fn var(&self, name: &str) -> &[f64] {
        let k = VARS
            .iter()
            .position(|&v| v == name)
            .expect("a kept variable");
        &self.vars[k]
    }

    pub fn simulations(&self) -> u64 {
        self.tile_simulations.iter().sum()
    }
}

/// One tile's result: per design of the tile (row-major), as [`TiledMap`].
struct Tile {
    vars: Vec<Vec<f64>>,
    status: Vec<u8>,
    simulated: Vec<bool>,
    simulations: u64,
    rigid: u64,
    compute_s: f64,
}

/// Run one tile's refined sweep in memory and reduce it.
fn run_tile(text: &str, backend: &mut dyn Backend) -> Result<Tile, ReproduceError> {
    let spec = spec::parse(text)?;
    let t0 = std::time::Instant::now();
    let (sw, rigid, simulations) = sweep::refine::run_in_memory(&spec, backend)?;
    let compute_s = t0.elapsed().as_secs_f64();
    let mut op = operating_point(&sw, rigid.as_ref(), Criterion::MaxLiftToDrag)?;
    crate::refine::infer::fill_refined(&mut op, &sw.attrs)?;
    // op: [k0, stop]; the sweep: [freq, k0, stop, kappa].
    let st = sw.status.as_standard_layout();
    let sh = st.shape().to_vec();
    let (nf, nk, ns, nc) = (sh[0], sh[1], sh[2], sh[3]);
    let simulated = (0..nk * ns)
        .map(|d| {
            let (i, j) = (d / ns, d % ns);
            (0..nf).any(|f| (0..nc).any(|c| st[[f, i, j, c]] != STATUS_NOT_RUN))
        })
        .collect();
    let vars = VARS
        .iter()
        .map(|v| Ok(op.var(v)?.data.iter().copied().collect()))
        .collect::<Result<_, crate::dataset::DatasetError>>()?;
    Ok(Tile {
        vars,
        status: op.status.iter().copied().collect(),
        simulated,
        simulations,
        rigid: rigid.as_ref().map_or(0, |r| r.len() as u64),
        compute_s,
    })
}

/// Run every tile of `t` (in memory, one after another) and stitch their
/// operating-point maps. `progress(done, total)` counts tiles.
pub fn tiled_map(
    t: &Tiling,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<TiledMap, ReproduceError> {
    let (k0s, stops, n) = (t.k0s(), t.stops(), t.per_axis());
    let mut m = TiledMap {
        vars: vec![vec![f64::NAN; n * n]; VARS.len()],
        status: vec![STATUS_NOT_RUN; n * n],
        simulated: vec![false; n * n],
        ..TiledMap::default()
    };
    let step = t.tile - 1;
    for ti in 0..t.tiles {
        for tj in 0..t.tiles {
            let (k, s) = (ti * step, tj * step);
            let text = t.tile_spec(&k0s[k..=k + step], &stops[s..=s + step]);
            let tile = run_tile(&text, backend)?;
            for d in 0..t.tile * t.tile {
                let g = (k + d / t.tile) * n + s + d % t.tile;
                for (v, col) in m.vars.iter_mut().zip(&tile.vars) {
                    v[g] = col[d];
                }
                m.status[g] = tile.status[d];
                m.simulated[g] |= tile.simulated[d];
            }
            m.tile_simulations.push(tile.simulations);
            m.rigid_simulations += tile.rigid;
            m.compute_s += tile.compute_s;
            progress(m.tile_simulations.len() as u64, (t.tiles * t.tiles) as u64);
        }
    }
    m.k0s = k0s;
    m.stops = stops;
    Ok(m)
}
