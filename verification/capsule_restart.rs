//! Checkpoint and resume: a run stopped at an arbitrary step (not on a checkpoint) and resumed
//! from its last checkpoint ends with a final state (capsule nodes, SLS history, lattice
//! populations) byte-identical to the uninterrupted run, and the same time series; a
//! checkpoint of another scene, a truncated checkpoint and a finished folder are refused with a
//! clear error, nothing overwritten. Every physics option is on (V ≠ 1, SLS, bending), with
//! the walls-only protocol so the stop happens after the restored step. Exact: tolerance zero.

use capsule_lbm::app::run::{resume, run, RunOptions};
use capsule_lbm::scene::Scene;
use std::path::PathBuf;

const SCENE: &str = "[capsule]\nradius = 4.0\nmesh_level = 2\n[physics]\nCa = 0.1\nV = 3.0\neta = 2.0\nG = 20.0\nEb = 0.02\n[protocol]\nshear_kt = 0.06\nrecovery_kt = 0.03\nstart = \"walls\"\n[numerics]\ntau = 1.0\n[output]\nsample_every_kt = 0.005\ncheckpoint_every_kt = 0.02\n";

fn dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target/verification/capsule_restart")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(d: &PathBuf) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn resume_is_byte_identical_and_bad_checkpoints_are_refused() {
    let scene = Scene::from_toml(SCENE).unwrap();
    let quiet = RunOptions {
        quiet: true,
        ..Default::default()
    };
    let a = dir("uninterrupted");
    run(&scene, &a, &quiet).unwrap();

    let b = dir("interrupted");
    let total = summary(&a)["cost"]["steps"].as_u64().unwrap();
    let stop = total * 5 / 9; // after the second checkpoint, between checkpoints
    let err = run(
        &scene,
        &b,
        &RunOptions {
            stop_after: Some(stop),
            quiet: true,
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("stopped after"), "{err}");
    // A second `run` into the same folder is refused: the run in progress is not overwritten.
    let again = run(&scene, &b, &quiet).unwrap_err().to_string();
    assert!(again.contains("resume"), "{again}");
    resume(&b, &quiet).unwrap();

    let (sa, sb) = (summary(&a), summary(&b));
    assert_eq!(
        sa["final_state_xxh64"], sb["final_state_xxh64"],
        "final states differ"
    );
    let ta = std::fs::read(a.join("timeseries.csv")).unwrap();
    let tb = std::fs::read(b.join("timeseries.csv")).unwrap();
    assert!(ta == tb, "time series differ");

    // A finished folder is refused by both commands.
    assert!(run(&scene, &a, &quiet)
        .unwrap_err()
        .to_string()
        .contains("finished"));
    assert!(resume(&a, &quiet)
        .unwrap_err()
        .to_string()
        .contains("finished"));

    // A checkpoint of another scene is refused, naming it.
    let c = dir("foreign");
    let _ = run(
        &scene,
        &c,
        &RunOptions {
            stop_after: Some(stop),
            quiet: true,
        },
    );
    let other = Scene::from_toml(&SCENE.replace("Ca = 0.1", "Ca = 0.2")).unwrap();
    std::fs::write(c.join("scene.toml"), other.to_toml()).unwrap();
    let e = resume(&c, &quiet).unwrap_err().to_string();
    assert!(e.contains("different scene") || e.contains("scene"), "{e}");

    // A truncated checkpoint is refused and left as it was.
    std::fs::write(c.join("scene.toml"), scene.to_toml()).unwrap();
    let ck = c.join("checkpoint.bin");
    let bytes = std::fs::read(&ck).unwrap();
    std::fs::write(&ck, &bytes[..bytes.len() / 2]).unwrap();
    let e = resume(&c, &quiet).unwrap_err().to_string();
    assert!(e.contains("checkpoint.bin"), "{e}");
    assert_eq!(std::fs::read(&ck).unwrap().len(), bytes.len() / 2);
}

/// The same with the viscosity field kept between rebuilds (`numerics.viscosity_rebuild`):
/// the checkpoint carries the node positions of the last rebuild, so the resumed run keeps the
/// same stale field and rebuilds at the same steps as the uninterrupted one.
#[test]
fn resume_with_a_kept_viscosity_field_is_byte_identical() {
    let text = SCENE.replace("tau = 1.0\n", "tau = 1.0\nviscosity_rebuild = 0.002\n");
    let scene = Scene::from_toml(&text).unwrap();
    let quiet = RunOptions {
        quiet: true,
        ..Default::default()
    };
    let a = dir("kept-uninterrupted");
    run(&scene, &a, &quiet).unwrap();
    let b = dir("kept-interrupted");
    let total = summary(&a)["cost"]["steps"].as_u64().unwrap();
    let _ = run(
        &scene,
        &b,
        &RunOptions {
            stop_after: Some(total * 5 / 9),
            quiet: true,
        },
    );
    resume(&b, &quiet).unwrap();
    let (sa, sb) = (summary(&a), summary(&b));
    assert_eq!(sa["final_state_xxh64"], sb["final_state_xxh64"]);
    let rebuilds = sa["cost"]["viscosity_rebuilds"].as_u64().unwrap();
    assert_eq!(rebuilds, sb["cost"]["viscosity_rebuilds"].as_u64().unwrap());
    // The field was kept: fewer rebuilds than steps (and at least the first).
    assert!(
        rebuilds >= 1 && rebuilds < total,
        "{rebuilds} rebuilds in {total} steps"
    );
    eprintln!("{rebuilds} rebuilds in {total} steps");
    assert!(
        std::fs::read(a.join("timeseries.csv")).unwrap()
            == std::fs::read(b.join("timeseries.csv")).unwrap()
    );
}

#[test]
fn resume_in_f32_storage_is_byte_identical_and_the_other_precision_is_refused() {
    // f64 is the default and is not written to the resolved scene: f64 scenes keep their key.
    assert!(!Scene::from_toml(SCENE)
        .unwrap()
        .to_toml()
        .contains("precision"));
    for (key, bad) in [("precision", "f16"), ("stream", "pull")] {
        let t = SCENE.replace("tau = 1.0\n", &format!("tau = 1.0\n{key} = \"{bad}\"\n"));
        let e = Scene::from_toml(&t)
            .and_then(|s| s.validate().map(|_| s))
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("numerics.{key}")), "{e}");
    }
    let text = SCENE.replace("tau = 1.0\n", "tau = 1.0\nprecision = \"f32\"\n");
    let scene = Scene::from_toml(&text).unwrap();
    assert!(scene.to_toml().contains("precision = \"f32\""));
    let quiet = RunOptions {
        quiet: true,
        ..Default::default()
    };
    let a = dir("f32_uninterrupted");
    run(&scene, &a, &quiet).unwrap();
    assert_eq!(summary(&a)["lattice_storage"]["precision"], "f32");
    let total = summary(&a)["cost"]["steps"].as_u64().unwrap();
    let stop = Some(total * 5 / 9);
    let b = dir("f32_interrupted");
    run(
        &scene,
        &b,
        &RunOptions {
            stop_after: stop,
            quiet: true,
        },
    )
    .unwrap_err();
    resume(&b, &quiet).unwrap();
    assert_eq!(
        summary(&a)["final_state_xxh64"],
        summary(&b)["final_state_xxh64"],
        "f32: final states differ"
    );
    assert!(
        std::fs::read(a.join("timeseries.csv")).unwrap()
            == std::fs::read(b.join("timeseries.csv")).unwrap()
    );

    // The scene of an f32 run edited to f64: its checkpoint is refused naming the precision.
    let c = dir("f32_edited");
    run(
        &scene,
        &c,
        &RunOptions {
            stop_after: stop,
            quiet: true,
        },
    )
    .unwrap_err();
    let toml = std::fs::read_to_string(c.join("scene.toml")).unwrap();
    std::fs::write(
        c.join("scene.toml"),
        toml.replace("precision = \"f32\"\n", ""),
    )
    .unwrap();
    let before = std::fs::read(c.join("checkpoint.bin")).unwrap();
    let err = resume(&c, &quiet).unwrap_err().to_string();
    assert!(
        err.contains("numerics.precision") && err.contains("f32"),
        "{err}"
    );
    assert!(before == std::fs::read(c.join("checkpoint.bin")).unwrap());
    // Edited to f32 arithmetic (same storage, other results): refused the same way.
    std::fs::write(
        c.join("scene.toml"),
        toml.replace("precision = \"f32\"\n", "precision = \"f32_math\"\n"),
    )
    .unwrap();
    let err = resume(&c, &quiet).unwrap_err().to_string();
    assert!(
        err.contains("numerics.precision = \"f32\"") && err.contains("\"f32_math\""),
        "{err}"
    );
    assert!(before == std::fs::read(c.join("checkpoint.bin")).unwrap());
}
