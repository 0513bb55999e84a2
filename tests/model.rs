//! MODEL.md §8 facts and §9 identities on the CPU reference (f64), and the
//! f32 twin against it.

use flapscape::params::{AeroModel, CopModel, HingeKind, Numerics, Params, Transient};
use flapscape::quasi_steady as qs;
use flapscape::reference::rk4::simulate;
use flapscape::summary::{Status, Summary};

fn run(p: &Params) -> Summary {
    simulate::<f64>(p, &Numerics::default()).summary
}

fn wings() -> Vec<Params> {
    let d = Params::default();
    vec![
        Params {
            hinge: HingeKind::Linear,
            ..d
        },
        Params {
            hinge: HingeKind::Stop,
            stop: 40f64.to_radians(),
            ..d
        },
        Params {
            hinge: HingeKind::Stop,
            stop: 70f64.to_radians(),
            k0: 0.8,
            ..d
        },
        Params {
            hinge: HingeKind::Rigid,
            ..d
        },
        Params {
            hinge: HingeKind::Linear,
            freq: 0.2,
            k0: 3.0,
            ..d
        },
    ]
}

/// The wings of [`wings`] and the same kinds with the model options of
/// docs/model-options.md, alone and together: MODEL.md §9's identities hold
/// with every option (as adapted in docs/model-options.md §3.4).
fn wings_with_options() -> Vec<Params> {
    let d = Params::default();
    let all = Params {
        aero: AeroModel::Dickinson1999,
        cop: CopModel::Moving,
        added_mass: true,
        ..d
    };
    let mut out = wings();
    out.extend([
        Params {
            aero: AeroModel::Dickinson1999,
            ..d
        },
        Params {
            cop: CopModel::Moving,
            ..d
        },
        Params {
            added_mass: true,
            ..d
        },
        all,
        Params {
            hinge: HingeKind::Stop,
            stop: 40f64.to_radians(),
            ..all
        },
        Params {
            hinge: HingeKind::Rigid,
            ..all
        },
        Params {
            freq: 0.2,
            k0: 3.0,
            ..all
        },
    ]);
    out
}

#[test]
fn symmetric_drive_gives_zero_yaw() {
    for p in wings_with_options() {
        let s = run(&Params { kappa: 0.5, ..p });
        assert_eq!(s.status, Status::Ok, "{p:?}");
        // In the periodic limit yaw is 0 to round-off; the auto transient
        // stops within its error bar of that limit, and the bar is small.
        let scale = s.drag_abs * p.span;
        assert!(
            s.yaw.abs() < s.yaw_err + 1e-8 * scale,
            "yaw {} ± {} at κ = 0.5 for {:?}",
            s.yaw,
            s.yaw_err,
            p.hinge
        );
        assert!(s.yaw_err < 1e-4 * scale, "{s:?}");
    }
}

#[test]
fn yaw_is_odd_about_half() {
    for p in wings_with_options() {
        for k in [0.3, 0.45] {
            let a = run(&Params { kappa: k, ..p });
            let b = run(&Params {
                kappa: 1.0 - k,
                ..p
            });
            assert_eq!(a.status, Status::Ok);
            assert!(a.yaw.abs() > 1e-3, "split cycle must make yaw");
            let scale = a.drag_abs * p.span;
            // Exact in the periodic limit; each side is within its error
            // bar of it (and the bars are small).
            assert!(
                (a.yaw + b.yaw).abs() < a.yaw_err + b.yaw_err + 1e-7 * scale,
                "τ({k}) = {} ± {}, τ({}) = {} ± {}",
                a.yaw,
                a.yaw_err,
                1.0 - k,
                b.yaw,
                b.yaw_err
            );
            assert!(a.yaw_err + b.yaw_err < 1e-4 * scale);
            // Everything even in the mirror stays the same.
            assert!((a.lift - b.lift).abs() < a.lift_err + b.lift_err + 1e-7 * a.drag_abs);
            assert!((a.phi_pp - b.phi_pp).abs() < a.phi_pp_err + b.phi_pp_err + 1e-7);
        }
    }
}

#[test]
fn yaw_balances_stroke_bias() {
    // Mean of the φ equation: 0 = −k_t φ̄ − mean(q C_D S₃) ⇒ τ_yaw = −2 k_t φ̄ (d = 0);
    // with added mass M_z includes its stroke moment (docs/model-options.md §3.4).
    for p in wings_with_options() {
        for k in [0.35, 0.45, 0.6] {
            let s = run(&Params { kappa: k, ..p });
            let predicted = -2.0 * p.kt * s.phi_mean;
            let err = (s.yaw - predicted).abs();
            assert!(
                err < 1e-5 * s.drag_abs * p.span,
                "yaw {} vs −2 k_t φ̄ {}",
                s.yaw,
                predicted
            );
        }
    }
}

#[test]
fn energy_balances_over_a_cycle() {
    for p in wings_with_options() {
        for k in [0.4, 0.5, 0.7] {
            let s = run(&Params { kappa: k, ..p });
            assert!(s.power > 0.1, "the actuator does work: {}", s.power);
            let residual = (s.power + s.power_aero).abs();
            assert!(
                residual < 1e-5 * s.power,
                "P̄ = {}, P̄_aero = {}",
                s.power,
                s.power_aero
            );
        }
    }
}

#[test]
fn rk4_converges_at_fourth_order() {
    // Smooth case: κ = 0.5 (no kink in the drive), linear hinge, and no
    // |φ̇|φ̇ or |ψ̇|ψ̇ terms to speak of (they are only C¹ at zero rate, which
    // caps RK4 at lower order): a vanishing wing area and no damping.
    let p = Params {
        area: 1e-6,
        crd: 0.0,
        ..Params::default()
    };
    let state = |steps: u32| {
        let num = Numerics {
            steps: flapscape::params::Steps::Fixed(steps),
            transient: Transient::Fixed(0),
            average: 2,
            ..Numerics::default()
        };
        simulate::<f64>(&p, &num).state
    };
    let reference = state(4096);
    let err = |steps| {
        let s = state(steps);
        (0..4)
            .map(|i| (s[i] - reference[i]).abs())
            .fold(0.0, f64::max)
    };
    let e: Vec<f64> = [32, 64, 128, 256].into_iter().map(err).collect();
    for w in e.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (3.7..4.3).contains(&order),
            "observed order {order} from errors {e:?}"
        );
    }
}

#[test]
fn rigid_authority_is_positive_from_50_to_300_hz() {
    for hz in [50.0, 80.0, 120.0, 160.0, 200.0, 250.0, 300.0] {
        let p = Params {
            hinge: HingeKind::Rigid,
            freq: hz * 1e-3,
            ..Params::default()
        };
        let lo = run(&Params { kappa: 0.45, ..p });
        let hi = run(&Params { kappa: 0.55, ..p });
        let authority = (hi.yaw - lo.yaw) / 0.1;
        assert!(authority > 0.0, "rigid authority {authority} at {hz} Hz");
    }
}

#[test]
fn linear_hinge_reduces_authority_at_robobee_frequency() {
    let d = Params::default();
    let slope = |p: Params| {
        (run(&Params { kappa: 0.55, ..p }).yaw - run(&Params { kappa: 0.45, ..p }).yaw) / 0.1
    };
    let rigid = slope(Params {
        hinge: HingeKind::Rigid,
        ..d
    });
    let stop = slope(Params {
        hinge: HingeKind::Stop,
        ..d
    });
    let linear = slope(Params {
        hinge: HingeKind::Linear,
        ..d
    });
    assert!(
        rigid > stop && stop > linear && linear > 0.0,
        "rigid {rigid}, stop {stop}, linear {linear}"
    );
}

#[test]
fn f32_twin_tracks_f64_reference() {
    for p in wings() {
        for k in [0.4, 0.55] {
            let p = Params { kappa: k, ..p };
            let a = simulate::<f64>(&p, &Numerics::default()).summary;
            let b = simulate::<f32>(&p, &Numerics::default()).summary;
            assert_eq!(a.status, b.status);
            let d = a.drag_abs;
            assert!(
                (a.yaw - b.yaw).abs() < 1e-4 * d * p.span,
                "yaw {} vs {}",
                a.yaw,
                b.yaw
            );
            assert!((a.lift - b.lift).abs() < 1e-4 * d);
            assert!((a.drag_abs - b.drag_abs).abs() < 1e-4 * d);
            assert!((a.phi_pp - b.phi_pp).abs() < 1e-4 * a.phi_pp);
            assert!((a.psi_abs_mean - b.psi_abs_mean).abs() < 1e-4);
            assert!((a.power - b.power).abs() < 1e-4 * a.power);
        }
    }
}

#[test]
fn diverging_input_is_flagged_not_garbage() {
    // An undamped, nearly massless pitch axis under a huge torque blows up.
    let p = Params {
        mmax: 1e5,
        inertia_pitch: 1e-3,
        inertia_cross: 0.0,
        crd: 0.0,
        ..Params::default()
    };
    let s = run(&p);
    assert_eq!(s.status, Status::Diverged);
    assert!(s.yaw.is_nan() && s.lift.is_nan());
}

#[test]
fn undamped_pitch_is_flagged_not_periodic() {
    let s = run(&Params {
        crd: 0.0,
        ..Params::default()
    });
    assert_ne!(
        s.status,
        Status::Ok,
        "C_rd = 0 has no periodic steady state (MODEL.md §1): {s:?}"
    );
}

#[test]
fn equation_14_matches_quadrature_with_constant_cd() {
    for u in [0.5, 1.0, 3.0] {
        for k in [0.2, 0.4, 0.5, 0.65, 0.9] {
            let quad = qs::mean_drag(k, u, &|_| 3.4);
            let closed = qs::mean_drag_constant_closed_form(k, u, 3.4);
            assert!(
                (quad - closed).abs() < 1e-10 * (1.0 + closed.abs()),
                "κ {k}, U {u}: {quad} vs {closed}"
            );
        }
        let slope = qs::kappa_slope(u, &|_| 3.4);
        assert!((slope / (-2.0 * std::f64::consts::PI * 3.4 * u * u) - 1.0).abs() < 1e-6);
    }
}

#[test]
fn passive_pitch_reverses_authority_in_a_middle_band() {
    let (_, _, v_star) = qs::max_lift_to_drag();
    assert!(
        qs::authority_ratio(v_star) < 0.0,
        "reversed at the max-L/D speed"
    );
    assert!(
        qs::authority_ratio(0.2) > 0.5,
        "same sign as constant C_D at low speed"
    );
    assert!(
        qs::authority_ratio(20.0) > 0.0,
        "same sign as constant C_D at high speed"
    );
    // At high speed C_D → 0.4, so the ratio tends to 0.4/3.4.
    assert!((qs::authority_ratio(200.0) - 0.4 / 3.4).abs() < 2e-3);
    // The band is bounded: find both sign changes.
    let us: Vec<f64> = (1..400).map(|i| i as f64 * 0.02).collect();
    let changes = us
        .windows(2)
        .filter(|w| qs::authority_ratio(w[0]).signum() != qs::authority_ratio(w[1]).signum())
        .count();
    assert_eq!(changes, 2);
}

#[test]
fn logistic_epsilon_scales_with_beta() {
    let e1 = qs::fit_logistic_epsilon(0.5, 8.0);
    let e2 = qs::fit_logistic_epsilon(1.0, 4.0);
    let e4 = qs::fit_logistic_epsilon(2.0, 2.0);
    assert!(
        (e2 / e1 - 2.0).abs() < 1e-3 && (e4 / e2 - 2.0).abs() < 1e-3,
        "{e1} {e2} {e4}"
    );
    // The fit describes C_D(v) well.
    let worst = (0..100)
        .map(|i| i as f64 * 0.04)
        .map(|x| (qs::logistic_cd(x, e2) - qs::cd_of_speed(x)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.35, "logistic misfit {worst}");
}

#[test]
fn eight_lane_path_matches_scalar_twin() {
    use flapscape::reference::{run_batch, Precision};
    // Mixed hinge kinds, κ (so n₁ differs across lanes), an offset root, a
    // diverging lane, and a partial last vector (13 = 8 + 5).
    let d = Params::default();
    let mut ps: Vec<Params> = (0..12)
        .map(|i| Params {
            kappa: 0.3 + 0.035 * i as f64,
            hinge: HingeKind::ALL[i % 3],
            k0: 0.6 + 0.4 * i as f64,
            root_offset: if i == 5 { 2.0 } else { 0.0 },
            ..d
        })
        .collect();
    ps.insert(
        6,
        Params {
            mmax: 1e5,
            inertia_pitch: 1e-3,
            inertia_cross: 0.0,
            crd: 0.0,
            ..d
        },
    );
    let num = Numerics {
        steps: flapscape::params::Steps::Fixed(128),
        transient: Transient::Fixed(6),
        average: 2,
        ..Numerics::default()
    };
    let scalar = run_batch(&ps, &num, Precision::F32);
    let lanes = run_batch(&ps, &num, Precision::F32Simd);
    assert_eq!(lanes.len(), ps.len());
    for (i, (a, b)) in scalar.iter().zip(&lanes).enumerate() {
        assert_eq!(a.status, b.status, "sim {i}");
        if a.status == Status::Diverged {
            assert!(b.yaw.is_nan());
            continue;
        }
        let scale = a.drag_abs * ps[i].span;
        assert!(
            (a.yaw - b.yaw).abs() < 1e-5 * scale,
            "sim {i}: yaw {} vs {}",
            a.yaw,
            b.yaw
        );
        assert!((a.lift - b.lift).abs() < 1e-5 * a.drag_abs, "sim {i}");
        assert!((a.phi_pp - b.phi_pp).abs() < 1e-5 * a.phi_pp, "sim {i}");
        assert!((a.power - b.power).abs() < 1e-5 * a.power, "sim {i}");
    }
    assert_eq!(scalar[6].status, Status::Diverged);
}

/// The options change the answer (a test that cannot fail would not show
/// they are wired): at 120 Hz, κ = 0.4 the added mass of the air (as large
/// as the wing's own stroke inertia, docs/model-options.md §4) turns the
/// linear hinge's yaw from −0.31 to +0.05 µN·m. Numbers from the numpy peer
/// (benches/peers/peers.py, written from the document), which agrees with
/// this reference to 3e-16 on a fixed-transient run.
#[test]
fn options_change_the_yaw_as_the_independent_peer_says() {
    // The peer's numbers are at 256 steps per cycle (MODEL.md §6).
    let num = Numerics {
        steps: flapscape::params::Steps::Fixed(256),
        transient: Transient::Fixed(30),
        ..Numerics::default()
    };
    let at = |p: Params| simulate::<f64>(&Params { kappa: 0.4, ..p }, &num).summary;
    let d = Params::default();
    let cases = [
        (d, -0.309646007, 0.40154131),
        (
            Params {
                cop: CopModel::Moving,
                ..d
            },
            -0.489580782,
            0.40083313,
        ),
        (
            Params {
                added_mass: true,
                ..d
            },
            0.0493879110,
            0.52536936,
        ),
        (
            Params {
                aero: AeroModel::Dickinson1999,
                cop: CopModel::Moving,
                added_mass: true,
                ..d
            },
            -0.514836487,
            0.58839614,
        ),
    ];
    for (p, yaw, lift) in cases {
        let s = at(p);
        assert!(
            (s.yaw - yaw).abs() < 2e-8,
            "{p:?}: yaw {} vs peer {yaw}",
            s.yaw
        );
        assert!(
            (s.lift - lift).abs() < 2e-8,
            "{p:?}: lift {} vs peer {lift}",
            s.lift
        );
    }
}
