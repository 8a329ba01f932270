//! The narrow passage is defined once, in Rust (`phaseswarm_core::scenes::narrow_passage`);
//! the shipped `scenarios/narrow-passage.toml` must load to exactly that scenario (every float
//! bit for bit). Runs in `cargo test --workspace`, so in `.ci/run`.

use phaseswarm_core::scenes::narrow_passage;
use std::path::Path;

#[test]
fn shipped_file_is_the_rust_scene() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml");
    let spec = phaseswarm_scenario::load_spec(&path).expect("the shipped file loads");
    assert_eq!(spec.jitter, 0.0, "the shipped scene is not jittered");
    let file = spec.resolve().expect("the shipped file is valid");
    let rust = narrow_passage();
    // Field by field first, so a mismatch names what differs.
    assert_eq!(file.name, rust.name);
    assert_eq!(file.params, rust.params);
    assert_eq!(file.method, rust.method);
    assert_eq!(file.integrator, rust.integrator);
    assert_eq!(file.obstacle_cbf, rust.obstacle_cbf);
    assert_eq!(file.field, rust.field);
    assert_eq!(file.obstacles, rust.obstacles);
    assert_eq!(file.leader, rust.leader);
    assert_eq!(file.waypoints, rust.waypoints);
    assert_eq!(file.cruise_speed, rust.cruise_speed);
    assert_eq!(file.target, rust.target);
    assert_eq!(file.target_radius, rust.target_radius);
    assert_eq!(file.duration, rust.duration);
    assert_eq!(file.seed, rust.seed);
    assert_eq!(file.output_every, rust.output_every);
    for (k, (a, b)) in file.robots.iter().zip(&rust.robots).enumerate() {
        assert_eq!(
            (a.x.to_bits(), a.y.to_bits()),
            (b.x.to_bits(), b.y.to_bits()),
            "robot {k}: {a:?} in the file, {b:?} in Rust"
        );
    }
    assert_eq!(file.robots.len(), rust.robots.len());
    assert_eq!(file, rust);
    // The text built into the binary is the shipped file.
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        phaseswarm_scenario::NARROW_PASSAGE_TOML
    );
}
