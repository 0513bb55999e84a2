use flapscape::compare::random_params;
use flapscape::params::{Numerics, Transient};
use flapscape::reference::{batch::run_one, Precision};
fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let ps = random_params(4096, 20);
    let mut gpu = flapscape::engine::open_backend(flapscape::backend::BackendChoice::Gpu, Precision::F32).unwrap();
    let sel: Vec<_> = args.iter().map(|&i| ps[i]).collect();
    let g = gpu.run(&sel, &Numerics::default(), &mut |_| {}).unwrap();
    for (j, &i) in args.iter().enumerate() {
        let s = g[j];
        println!("  gpu auto: {i} {:?} yaw {:.6} err {:.2e} per {} cyc {} dist {:.2e} periodicity {:.2e}", s.status, s.yaw, s.yaw_err, s.period, s.cycles, s.settle_distance, s.periodicity);
    }
    for &i in &args {
        let p = ps[i];
        println!("{i}: f={} hinge={:?} k0={} stop={} kappa={} crd={} d={}", p.freq*1e3, p.hinge, p.k0, p.stop.to_degrees(), p.kappa, p.crd, p.root_offset);
        for (name, num, pr) in [("auto f64", Numerics::default(), Precision::F64), ("auto f32", Numerics::default(), Precision::F32),
            ("long f64", Numerics{transient: Transient::Fixed(1000), average: 12, ..Numerics::default()}, Precision::F64),
            ("long f32", Numerics{transient: Transient::Fixed(1000), average: 12, ..Numerics::default()}, Precision::F32)] {
            let s = run_one(&p, &num, pr);
            println!("  {name}: {:?} yaw {:.6} err {:.2e} lift {:.6} per {} cyc {} dist {:.2e} periodicity {:.2e}", s.status, s.yaw, s.yaw_err, s.lift, s.period, s.cycles, s.settle_distance, s.periodicity);
        }
    }
}
