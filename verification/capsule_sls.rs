//! Standard linear solid → Kelvin–Voigt (paper Fig. 4d, Yazdani & Bagchi's case): a
//! viscoelastic neo-Hookean capsule, Ca = 0.1, V = 1, Eb = 0, η = 10, with the SLS Maxwell
//! modulus E_m = G E_s for G = 5 … 2000. As G grows with μ_s fixed, τ₁ = μ_s/E_m → 0 and the
//! Maxwell branch's stress μ_s ε̇ − τ₁ σ̇ tends to the Kelvin–Voigt dashpot's with an error
//! O(τ₁) = O(1/G), so D_G(kt) at a fixed kt must converge at order 1 in 1/G once τ₁ is small
//! against the capsule's response time. No published Yazdani & Bagchi numbers were found (see
//! `reference-data/README.md`); this G-convergence is the stand-in, as in the paper ("the
//! convergence as G becomes large is clear").
//!
//! The Kelvin–Voigt law itself (`G = inf`) cannot be the reference here: its membrane
//! viscosity μ_s = η a μ_c enters the explicit coupling as a dashpot, above the explicit
//! membrane step's measured limit, and `check` refuses it
//! (`kelvin_voigt_at_eta_10_is_refused_by_check`; the limit: `capsule report extremes`). The
//! limit D_∞ is the Richardson extrapolation in h = 1/G through the three largest G, and
//! the differences |D_G − D_∞| are reported with their observed order.
//!
//! History: with G = 5, 20, 50, 200 only (the paper's range) a free-order fit gave an order of
//! 0.31, reported as unexplained. Measured since (a = 6, 1280 triangles, kt = 2, τ = 1): D_G
//! = 0.304008, 0.304470, 0.304775, 0.304958, 0.304996, 0.305009, 0.305016 for G = 5, 20, 50,
//! 200, 500, 1000, 2000; the successive differences from G = 200 on stand as 2.98 : 1 : 0.51
//! against the 3 : 1 : 0.5 of a 1/G law, order 1.00 through G = 500–2000. G ≤ 50 is
//! pre-asymptotic (τ₁ = 0.2–0.02 kt against a response time kτ_s ≈ 0.5), which had pulled the
//! free fit to a low order and a D_∞ 4e-4 too high. Not the time step: τ = 1.5 (τ₁ half as
//! many steps) moves D_G by 1.4e-5–4.2e-5 at G = 5–200, the same at every G. G = 5000 (τ₁ =
//! 0.43 steps) is refused by the step limit.
//!
//! Quick tier: a = 4, 1280 triangles, τ = 1, kt = 2 (3840 steps per run, τ₁ from 384 steps at
//! G = 5 to 1.92 at G = 1000), G = 5 … 1000, a few seconds per run on one thread (it was a = 6
//! and G to 2000, 36 s per run, the largest share of the gate). The differences are between
//! runs at one resolution, so the kernel bias of the elastic case cancels. Measured at a = 4:
//! D_G = 0.3003035, 0.3019520, 0.3022086, 0.3022619, 0.3022796 for G = 5, 50, 200, 500, 1000;
//! the differences 200 → 500 → 1000 stand as 3.011 : 1 against the 3 : 1 of a 1/G law.
//! G = 2000 (τ₁ = 0.96 steps) goes unstable at a = 4 (node Mach 0.129 at step 3363) where
//! `check` put its membrane stiffness at 5.61 of 8 until session 27: the SLS weight did not
//! grow as τ₁ falls to a step; `check` now refuses it at 8.57 (`units::viscous_weight`, and
//! the extremes' corner "SLS with tau_1 near one step"). Full tier (`#[ignore]`): a = 8, 1280 triangles,
//! τ = 1, kt = 2, G = 5 … 2000 (τ₁ = 3.84 steps at G = 2000), Richardson order within
//! 0.9–1.1. It was a = 12.5, 5120 triangles, kt = 10: about 2.5 h per G, fifteen hours, never
//! run. The claim is an order in 1/G of the SLS recurrence against the response time at one
//! resolution (the kernel bias cancels in the differences), so it needs G past the
//! pre-asymptotic range and τ₁ above a step, not the paper's radius; a = 8 puts τ₁ four times
//! as many steps above the step as the quick tier's a = 4, where G = 2000 is unstable (and
//! now refused by `check`).
//! Run on 2026-12-24 (`reports/sls_full/`, 6 runs of 92–125 s on two threads): **passes**,
//! D_G = 0.302367 … 0.303200 for G = 5 … 2000, Richardson order 0.996 (limit 0.303206),
//! least squares 0.994.
//! Command: `cargo test --release --test verification sls_to_kelvin_voigt_full -- --ignored`.

use crate::capsule_common::{d_curve, run_in_folder, run_scene};
use crate::common::{observed_order, out_dir, sig};
use capsule_lbm::analysis::convergence::richardson;
use capsule_lbm::report::plot::{Plot, Series};
use capsule_lbm::scene::Scene;
use capsule_lbm::sim::Simulation;

/// The full tier's G; the quick tier stops at 1000 (see the module docs).
const GS: [f64; 6] = [5.0, 50.0, 200.0, 500.0, 1000.0, 2000.0];
const GS_QUICK: [f64; 5] = [5.0, 50.0, 200.0, 500.0, 1000.0];
const KT: f64 = 2.0;

fn scene(g: f64, radius: f64, level: u32, tau: f64, kt: f64) -> String {
    let g = if g.is_finite() {
        format!("{g}")
    } else {
        "inf".into()
    };
    format!(
        "[capsule]\nradius = {radius}\nmesh_level = {level}\n[physics]\nCa = 0.1\neta = 10.0\nG = {g}\n[protocol]\nshear_kt = {kt}\nrecovery_kt = 0.0\n[numerics]\ntau = {tau}\n"
    )
}

struct Outcome {
    /// (G, D at the end).
    rows: Vec<(f64, f64)>,
    /// Richardson limit and order in 1/G through the three largest G.
    d_inf: f64,
    richardson_order: f64,
    /// |D_G − D_∞|, and its least-squares order in 1/G over the four largest G.
    diffs: Vec<f64>,
    order: f64,
}

fn study(gs: &[f64], radius: f64, level: u32, tau: f64, kt: f64, tier: &str) -> Outcome {
    let mut plot = Plot::new(
        format!("SLS towards Kelvin-Voigt, Ca = 0.1, eta = 10 ({tier})"),
        "kt",
        "D_xy",
    );
    let mut rows = Vec::new();
    for &g in gs {
        let toml = scene(g, radius, level, tau, kt);
        let (run, tau1) = if tier == "full" {
            let (run, summary) =
                run_in_folder(&toml, &out_dir("capsule_sls_full").join(format!("G={g}")));
            (run, summary["lattice"]["tau1"].as_f64().unwrap())
        } else {
            let (sim, samples) = run_scene(&toml, 0.05);
            (d_curve(&samples), sim.units().tau1.unwrap())
        };
        let d_end = run.last().unwrap().1;
        eprintln!("{tier} G {g}: tau1 {tau1:.2} steps, D(kt={kt}) = {d_end:.5}");
        plot = plot.with(Series::line(format!("SLS, G = {g}"), run));
        rows.push((g, d_end));
    }
    let n = rows.len();
    let last3 = |f: fn(&(f64, f64)) -> f64| [f(&rows[n - 3]), f(&rows[n - 2]), f(&rows[n - 1])];
    let r = richardson(last3(|r| 1.0 / r.0), last3(|r| r.1))
        .expect("the three largest G converge monotonically");
    let d_inf = r.d_extrapolated;
    let diffs: Vec<f64> = rows.iter().map(|r| (r.1 - d_inf).abs()).collect();
    let inv_g: Vec<f64> = rows.iter().map(|r| 1.0 / r.0).collect();
    let order = observed_order(&inv_g[n - 4..], &diffs[n - 4..]);
    eprintln!(
        "{tier}: Richardson D_inf {d_inf:.6}, order {:.3}; |D_G - D_inf| {:?}, observed order (4 largest G) {order:.3}",
        r.order,
        diffs.iter().map(|d| format!("{d:.2e}")).collect::<Vec<_>>()
    );
    plot = plot.with(Series::line(
        "Richardson limit G -> inf",
        vec![(0.0, d_inf), (kt, d_inf)],
    ));
    plot.write_svg(&out_dir("capsule_sls").join(format!("d_xy_{tier}.svg")))
        .unwrap();
    Plot::new(
        format!("|D_G - D_inf| at kt = {kt} ({tier})"),
        "1/G",
        "|D_G - D_inf|",
    )
    .log_log()
    .with(Series::points(
        "this code",
        inv_g.into_iter().zip(diffs.clone()).collect(),
    ))
    .write_svg(&out_dir("capsule_sls").join(format!("convergence_{tier}.svg")))
    .unwrap();
    Outcome {
        rows,
        d_inf,
        richardson_order: r.order,
        diffs,
        order,
    }
}

/// Successive differences D_G − D_G' shrink, and |D_G − D_∞| decreases with G.
fn assert_converges(o: &Outcome) {
    let succ: Vec<f64> = o.rows.windows(2).map(|w| (w[1].1 - w[0].1).abs()).collect();
    for w in succ.windows(2) {
        assert!(w[1] < w[0], "successive differences {succ:?} do not shrink");
    }
    for w in o.diffs.windows(2) {
        assert!(w[1] < w[0], "|D_G - D_inf| {:?} not decreasing", o.diffs);
    }
}

#[test]
fn sls_to_kelvin_voigt_quick() {
    let t0 = std::time::Instant::now();
    let o = study(&GS_QUICK, 4.0, 3, 1.0, KT, "quick");
    eprintln!("quick: {:.1} s", t0.elapsed().as_secs_f64());
    insta::assert_json_snapshot!(
        "sls_quick",
        serde_json::json!({
            "rows": o.rows.iter().zip(&o.diffs).map(|(r, d)| serde_json::json!({"G": r.0, "D": sig(r.1, 3), "diff_to_limit": sig(*d, 2)})).collect::<Vec<_>>(),
            "D_limit": sig(o.d_inf, 5),
            "richardson_order": sig(o.richardson_order, 2),
            "observed_order": sig(o.order, 2),
        })
    );
    assert_converges(&o);
    // Theory: order 1 in 1/G (an O(τ₁) error). Measured at a = 4: 1.005 (Richardson,
    // G = 200–1000) and 0.994 (least squares, G = 50–1000); at a = 6 1.00 and 1.0. The band
    // is the theory's with the margin of the 2 % that the G = 200 → 500 difference fell short
    // of the 1/G law at a = 6.
    for (what, p) in [
        ("Richardson", o.richardson_order),
        ("least-squares", o.order),
    ] {
        assert!((0.9..1.1).contains(&p), "{what} order {p}");
    }
    // The paper's range G = 5–200 spans 0.7 % of D at a = 4 (measured |D_5 − D_∞|/D_∞ =
    // 6.6e-3; it was 3.3e-3 at a = 6 with the bound 5e-3): a regression check with the margin
    // of the measured value, not the physics claim (that is the order above).
    assert!(
        o.diffs[0] / o.d_inf < 1e-2,
        "D_5 is {} from the limit",
        o.diffs[0]
    );
}

/// The explicit Kelvin–Voigt dashpot at η = 10 (μ_s = 20 at a = 6) inverted an element within
/// ten steps (step 9 at a = 6, step 10 at a = 12.5): it is far above the explicit membrane
/// step's limit (Kelvin–Voigt measured stable at μ_s = 3.0, unstable from 3.33 over
/// 2880–11 520 steps, see `capsule_lbm::units::viscous_weight`), so `check` refuses the scene before any
/// step, naming η and the bound.
#[test]
fn kelvin_voigt_at_eta_10_is_refused_by_check() {
    let scene = Scene::from_toml(&scene(f64::INFINITY, 6.0, 3, 1.5, KT)).unwrap();
    let e = Simulation::new(&scene).err().expect("refused").to_string();
    eprintln!("{e}");
    assert!(
        e.contains("physics.eta")
            && e.contains("explicit membrane step")
            && e.contains("exceeds 8"),
        "{e}"
    );
}

#[test]
#[ignore = "full tier: a = 8, six G to kt = 2, 92-125 s per G on two threads (resumed when interrupted)"]
fn sls_to_kelvin_voigt_full() {
    let o = study(&GS, 8.0, 3, 1.0, KT, "full");
    assert_converges(&o);
    // Theory: order 1 in 1/G; the band as in the quick tier.
    for (what, p) in [
        ("Richardson", o.richardson_order),
        ("least-squares", o.order),
    ] {
        assert!((0.9..1.1).contains(&p), "{what} order {p}");
    }
}
