//! The ensemble chain of the paper's §4 (runs → fits of eqs. 4.1–4.2 → bilinear fits of eqs.
//! 4.5–4.6 with 95 % intervals → artificial-viscosity twins, eq. 4.7), quick tier: 3 values of V
//! × 3 of η at a = 4 (320 triangles), Ca = 0.05, through `capsule_lbm::app::ensemble::sweep`,
//! two runs at a time on one lattice thread each. The coefficients must not depend on how the
//! ensemble was executed, which is two facts, each checked: a member run alone on two threads
//! ends in bitwise the same state and fits as in the ensemble (one member, the corner with the
//! most physics on, V = 2 and η = 10: the viscosity field and the SLS history; until 2026-12-21
//! also V = 2, η = 0, which adds no code path; `lbm_determinism` and `capsule_protocol` hold the
//! thread count for every scene kind), and the report takes its rows in member order, whatever order
//! the runs finish in (given another order, the fits move by round-off only: checked). Until
//! 2026-12-18 the whole ensemble was run a second time serially, 9 more runs for the same two
//! facts (a third of the case's time). Since the evening of 2026-12-21 the four twins of kτ_s
//! run the shear phase only (`app::ensemble::report::twins`): the twin table came out the same
//! to its four decimals, at 2560 steps instead of 4480 for each of those four runs.
//!
//! Full tier: the paper's three ensembles, `capsule sweep scenes/sweeps/table1_*.toml`, with its
//! report under `reports/` (see `reports/README.md`).

use crate::common::{out_dir, sig};
use capsule_lbm::analysis::fits::Bilinear;
use capsule_lbm::app::ensemble::report::{self, Row};
use capsule_lbm::app::ensemble::{self, Sweep};
use capsule_lbm::app::run::{self, RunOptions};
use std::path::Path;

const BASE: &str = "[capsule]\nradius = 4.0\nmesh_level = 2\n[physics]\nCa = 0.05\nG = 50.0\n[protocol]\nshear_kt = 4.0\nrecovery_kt = 3.0\n[numerics]\ntau = 2.0\n";

/// The sweep file of the quick ensemble in `dir`: the paper's 3 × 3 design, two runs at a time
/// on one lattice thread each, with the twins.
fn sweep_file(dir: &Path) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("base.toml"), BASE).unwrap();
    let p = dir.join("sweep.toml");
    std::fs::write(
        &p,
        format!(
            "base = \"base.toml\"\njobs = 2\nthreads_per_run = 1\ntwins = true\n[vary]\n{VARY}"
        ),
    )
    .unwrap();
    p
}

/// The paper's design: 3 × 3.
const VARY: &str = "\"physics.V\" = [0.5, 1.0, 2.0]\n\"physics.eta\" = [0.0, 5.0, 10.0]\n";
/// The member run again alone: the one with the most physics on.
const AGAIN: &str = "V=2.0 eta=10.0";

fn fingerprint(dir: &Path) -> String {
    capsule_lbm::io::RunFolder::new(dir).read_summary().unwrap()["final_state_xxh64"].to_string()
}

fn rows_of(members: &[ensemble::Member], out: &Path) -> Vec<Row> {
    members
        .iter()
        .map(|m| {
            Row::read(
                &m.label,
                &ensemble::runs_dir(out).join(&m.dir_name),
                &m.scene,
                None,
            )
        })
        .collect()
}

/// Bounds (percent) on |kτ(twin)/kτ(real) − 1| with V* from the fit in η and in η_a.
/// Measured at a = 4: at most 3.1 % (fit in η) and 2.5 % (fit in η_a).
const TWIN_BOUND: (f64, f64) = (5.0, 5.0);

fn rounded(f: &Bilinear) -> [f64; 7] {
    [
        sig(f.a, 3),
        sig(f.b, 3),
        sig(f.c, 3),
        sig(f.ci95[0], 2),
        sig(f.ci95[1], 2),
        sig(f.ci95[2], 2),
        sig(f.r2, 3),
    ]
}

#[test]
fn ensemble_chain_quick() {
    let root = out_dir("ensemble");
    let _ = std::fs::remove_dir_all(root.join("parallel"));
    let _ = std::fs::remove_dir_all(root.join("serial"));
    let par = sweep_file(&root.join("parallel"));
    let o = ensemble::sweep(&par, &root.join("parallel"), true).unwrap();
    assert_eq!(o.failed, 0, "{}", o.report);
    let members = Sweep::read(&par).unwrap().members().unwrap();
    let rp = rows_of(&members, &root.join("parallel"));

    // A member run alone on two threads: the same final state (bitwise) and the same fits.
    let m = members
        .iter()
        .find(|m| m.label == AGAIN)
        .expect("the member to run again is in the sweep");
    let alone = root.join("serial");
    rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| {
            run::run(
                &m.scene,
                &alone,
                &RunOptions {
                    quiet: true,
                    ..Default::default()
                },
            )
        })
        .unwrap();
    let r = Row::read(&m.label, &alone, &m.scene, None);
    let p = rp.iter().find(|p| p.label == m.label).unwrap();
    assert_eq!(fingerprint(&p.dir), fingerprint(&alone), "{}", m.label);
    assert_eq!(format!("{:?}", (&p.s, &p.r)), format!("{:?}", (&r.s, &r.r)));
    let ep = report::ensembles(&rp);
    assert_eq!(ep.len(), 1);
    let fp = &ep[0];
    // The report reads its rows in member order (`Sweep::members`), never in the order the
    // runs finish, so the execution cannot reorder the fits' sums. Given the rows in another
    // order the least-squares fits agree to round-off only (measured: 4e-16 relative in a, b,
    // c and the intervals, R² bitwise), which is all a reordering may change: bound 1e-12.
    let close = |x: &Result<Bilinear, String>, y: &Result<Bilinear, String>| {
        let (x, y) = (x.as_ref().unwrap(), y.as_ref().unwrap());
        let v = |f: &Bilinear| [f.a, f.b, f.c, f.ci95[0], f.ci95[1], f.ci95[2], f.r2];
        assert_eq!(x.n, y.n);
        for (p, q) in v(x).iter().zip(v(y)) {
            assert!((p - q).abs() <= 1e-12 * p.abs(), "{x:?}\n{y:?}");
        }
    };
    for order in [
        rp.iter().rev().cloned().collect::<Vec<_>>(),
        rp[4..].iter().chain(&rp[..4]).cloned().collect(),
    ] {
        let fs = &report::ensembles(&order)[0];
        close(&fp.fit_s, &fs.fit_s);
        close(&fp.fit_r, &fs.fit_r);
        close(&fp.fit_s_mu_a, &fs.fit_s_mu_a);
        close(&fp.fit_r_mu_a, &fs.fit_r_mu_a);
    }
    // Every run reached a plateau and recovered: all nine in both fits.
    let (s, r) = (fp.fit_s.as_ref().unwrap(), fp.fit_r.as_ref().unwrap());
    assert!(fp.left_out.is_empty(), "{:?}", fp.left_out);
    assert_eq!((s.n, r.n), (9, 9));
    eprintln!("quick ensemble: tau_s {s:?}\n tau_r {r:?}");

    // Physics: both viscosities slow both the response and the recovery (a, b > 0, each
    // interval excluding 0), and the recovery depends more strongly on V than on η per unit
    // (b_r/a_r > 1; the paper's is 5.1 at a = 12.5). Measured here (a = 4): a_s 0.027,
    // b_s 0.179 (R² 0.938), a_r 0.075, b_r 0.59 (R² 0.906).
    for f in [s, r] {
        assert!(f.a - f.ci95[0] > 0.0 && f.b - f.ci95[1] > 0.0, "{f:?}");
    }
    assert!(r.b / r.a > 1.0, "{r:?}");
    // The bilinear model of the recovery times fits well (paper: R² > 0.99 at a = 12.5;
    // measured here at a = 4: see the snapshot); the response fit is poorer, as in the paper.
    assert!(r.r2 > 0.9, "{r:?}");
    // With the membrane viscosity scaled by the OUTER viscosity, η_a = μ_s/(a μ_a) = Vη, the
    // recovery times are bilinear to R² 0.9991 (measured; 0.906 with the paper's η =
    // μ_s/(a μ_c)): the paper's R² > 0.99 for kτ_r points to η_a. Bound: 0.99, the paper's.
    let ra = fp.fit_r_mu_a.as_ref().unwrap();
    assert!(ra.r2 > 0.99 && ra.r2 > r.r2, "{ra:?}");

    // The paper's sampling design (Figs. 6–7: V varied at η = 0, η varied at one V), taken
    // from the 3 × 3 grid at each of its V (`report::OneV`): the recovery times are bilinear
    // to the paper's R² > 0.99 (measured at a = 4: 0.9984, 0.9994, 0.9998 at V = 0.5, 1, 2,
    // against 0.906 for the whole grid in η), and the slope in η grows as V itself: the
    // slopes a/V in η_a = Vη agree between the three V within the sum of their 95 %
    // half-widths (measured 0.0663 ± 0.0106, 0.0674 ± 0.0053, 0.0625 ± 0.0041) while the
    // slopes a in η at V = 0.5 and 2 are disjoint (0.033 ± 0.005 against 0.125 ± 0.008): the
    // membrane viscosity acts on the recovery through μ_s/(a μ_a), the outer fluid's scale.
    let one_v: Vec<(f64, &Bilinear, &Bilinear)> = fp
        .one_v
        .iter()
        .map(|o| {
            (
                o.v,
                o.fit_r.as_ref().unwrap(),
                o.fit_r_mu_a.as_ref().unwrap(),
            )
        })
        .collect();
    assert_eq!(one_v.len(), 3, "{:?}", fp.one_v);
    for &(v, f, fa) in &one_v {
        assert!(f.r2 > 0.99 && f.n == 5, "V = {v}: {f:?}");
        // A column scaled by V: exact but for round-off (measured: 0 at V = 0.5, 1, 2,
        // powers of two); bound 1e-12 relative.
        assert!((fa.a - f.a / v).abs() <= 1e-12 * fa.a.abs(), "V = {v}");
        for &(w, _, ga) in &one_v {
            assert!(
                (fa.a - ga.a).abs() <= fa.ci95[0] + ga.ci95[0],
                "slopes in η_a at V = {v} and {w}: {fa:?} {ga:?}"
            );
        }
    }
    let (lo, hi) = (one_v[0].1, one_v[2].1);
    assert!(lo.a + lo.ci95[0] < hi.a - hi.ci95[0], "{lo:?} {hi:?}");

    // The artificial-viscosity twins (eq. 4.7): an elastic capsule at V* has nearly the
    // viscoelastic capsule's kτ. Measured at a = 4 (see TWIN_BOUND).
    let md = std::fs::read_to_string(root.join("parallel").join("ensemble.md")).unwrap();
    let mut twins = Vec::new();
    for line in md
        .lines()
        .filter(|l| l.starts_with("| V=") && l.ends_with("% |"))
    {
        let cols: Vec<&str> = line.split('|').map(str::trim).collect();
        let rel: f64 = cols[cols.len() - 2]
            .trim_end_matches('%')
            .trim()
            .parse()
            .unwrap();
        twins.push((cols[3].to_string(), rel));
    }
    eprintln!("twins: {twins:?}");
    assert_eq!(twins.len(), 8, "{md}");
    for (def, rel) in &twins {
        let bound = if def == "eta" {
            TWIN_BOUND.0
        } else {
            TWIN_BOUND.1
        };
        assert!(rel.abs() < bound, "{def}: {rel} %");
    }

    insta::assert_json_snapshot!(
        "ensemble_quick",
        serde_json::json!({
            "k_tau_s": rounded(s),
            "k_tau_r": rounded(r),
            "b_over_a": [sig(s.b / s.a, 2), sig(r.b / r.a, 2)],
            "k_tau_s_eta_a": rounded(fp.fit_s_mu_a.as_ref().unwrap()),
            "k_tau_r_eta_a": rounded(ra),
            "k_tau_s_runs": rp.iter().map(|x| sig(x.s.as_ref().unwrap().k_tau, 3)).collect::<Vec<_>>(),
            "k_tau_r_runs": rp.iter().map(|x| sig(x.r.as_ref().unwrap().k_tau, 3)).collect::<Vec<_>>(),
        })
    );
}

#[test]
fn ensemble_bad_input_is_named() {
    let dir = out_dir("ensemble").join("bad");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("base.toml"), BASE).unwrap();
    // No varying parameter.
    let e = Sweep::parse(
        "base = \"base.toml\"\n[vary]\n\"physics.V\" = [2.0]\n",
        &dir,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("varies nothing"), "{e}");
    // A bad value names the run and the field.
    let e = Sweep::parse(
        "base = \"base.toml\"\n[vary]\n\"physics.eta\" = [0.0, -1.0]\n",
        &dir,
    )
    .unwrap()
    .members()
    .unwrap_err()
    .to_string();
    assert!(e.contains("eta=-1.0") && e.contains("eta"), "{e}");
    // The paper's sampling design out of the grid (`one_v`): the runs at η = 0 and at that V,
    // 5 of the 9; a V that the grid does not hold is refused naming the key.
    let one_v = |v: &str| {
        Sweep::parse(
            &format!("base = \"base.toml\"\none_v = {v}\n[vary]\n{VARY}"),
            &dir,
        )
    };
    let ms = one_v("0.5").unwrap().members().unwrap();
    let labels: Vec<&str> = ms.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "V=0.5 eta=0.0",
            "V=0.5 eta=5.0",
            "V=0.5 eta=10.0",
            "V=1.0 eta=0.0",
            "V=2.0 eta=0.0"
        ]
    );
    let e = one_v("0.2").unwrap_err().to_string();
    assert!(e.contains("one_v") && e.contains("physics.V"), "{e}");
    // Too few runs for a bilinear fit with intervals: a message, no NaN.
    let sc = capsule_lbm::scene::Scene::from_toml(BASE).unwrap();
    let fake = |v: f64, eta: f64, tau: f64| {
        let mut s = sc.clone();
        s.physics.v = v;
        s.physics.eta = eta;
        Row {
            label: format!("V={v} eta={eta}"),
            dir: dir.clone(),
            scene: s,
            failed: None,
            s: Ok(report::Time {
                k_tau: tau,
                amplitude: 0.2,
                r2: 1.0,
                over_tau_e: tau,
                over_tau_b: None,
            }),
            r: Err("D never reaches a plateau".into()),
            wall_seconds: 1.0,
        }
    };
    let rows = vec![
        fake(1.0, 0.0, 0.5),
        fake(2.0, 0.0, 0.6),
        fake(1.0, 5.0, 0.7),
    ];
    let ens = report::ensembles(&rows);
    let m = ens[0].fit_s.as_ref().unwrap_err();
    assert!(m.contains("3") && m.contains("4"), "{m}");
    // A run whose fit failed is listed with its reason.
    assert!(
        ens[0]
            .left_out
            .iter()
            .any(|l| l.contains("V=2 eta=0") && l.contains("plateau")),
        "{:?}",
        ens[0].left_out
    );
    let md = report::write(&dir.join("report"), &rows, &ens, &[], &[], &[]).unwrap();
    assert!(md.contains("no fit") && !md.contains("NaN"), "{md}");
    // A sweep folder another process holds (here this test, with the folder lock the sweep
    // takes) is refused before any run starts.
    std::fs::write(
        dir.join("two.toml"),
        "base = \"base.toml\"\n[vary]\n\"physics.V\" = [1.0, 2.0]\n",
    )
    .unwrap();
    let busy = dir.join("busy");
    std::fs::create_dir_all(&busy).unwrap();
    let _held = capsule_lbm::io::lock_output_dir(&busy).unwrap();
    let e = ensemble::sweep(&dir.join("two.toml"), &busy, true)
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("in use by another capsule process"), "{e}");
    assert!(!busy.join("runs").exists(), "no run started");
}

/// Full tier: the paper's three ensembles (`scenes/sweeps/table1_*.toml`, a = 4, 320 triangles,
/// τ = 2: what a session affords on this machine), with the twins. Its report is committed under
/// `reports/table1/`. Asserts that every run fitted and that the recovery times are bilinear in
/// V and η_a = Vη to the paper's R² > 0.99 (measured 0.9975, see the report).
#[test]
#[ignore = "full tier: three 9-run ensembles and their twins, about 25 minutes on 2 cores"]
fn table1_ensembles_full() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for name in ["ca0.05_eb0", "ca0.05_eb0.025", "ca0.2_eb0"] {
        let file = root.join(format!("scenes/sweeps/table1_{name}.toml"));
        let out = root.join(format!("runs/table1_{name}"));
        let o = ensemble::sweep(&file, &out, false).unwrap();
        assert_eq!(o.failed, 0, "{name}");
        let members = Sweep::read(&file).unwrap().members().unwrap();
        let ens = report::ensembles(&rows_of(&members, &out));
        let e = &ens[0];
        assert!(e.left_out.is_empty(), "{name}: {:?}", e.left_out);
        let ra = e.fit_r_mu_a.as_ref().unwrap();
        assert!(ra.r2 > 0.99, "{name}: {ra:?}");
    }
}
