//! Recordings made before the typed metadata contract (`record::metadata`) are still read: the
//! files in `tests/data/legacy_*.mcap` were written by main's binary of 2026-12-16 (the batch
//! run's `parameters` with `sprung_mass_kg` and derived figures, the node's `parameters` holding
//! its ROS parameters `sprung_mass`, ...). Made with:
//!
//! ```sh
//! quarter-car simulate --frequency 1,9 --cycles 2 --dt 0.01 --settle 0.5 --suspension skyhook \
//!     --out legacy_simulate.mcap
//! quarter-car simulate-road --road chirp --duration 4 --dt 0.01 --chirp-start-hz 0.5 \
//!     --chirp-end-hz 20 --out legacy_simulate_road.mcap
//! unshare -n quarter-car run --rate 200 --steps 60 --record legacy_node.mcap \
//!     --ros-args -p road_source:=sine
//! ```
//!
//! What today's binary said of them then is the truth here: `replay` repeats the batch run (with
//! its skyhook damper, read from the metadata) and the node run bit for bit, and `analyze` takes
//! the chirp from the metadata.

mod common;

use common::json;

fn data(name: &str) -> String {
    format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn a_batch_recording_of_before_replays_bit_for_bit_with_its_damper() {
    let out = json(&["replay", &data("legacy_simulate.mcap"), "--json"]);
    assert_eq!(
        out["road"],
        "the recorded run settings (quarter_car metadata)"
    );
    assert_eq!(out["steps"], 378);
    assert_eq!(out["compared_states"], 378);
    assert_eq!(out["bit_identical_states"], 378, "{out}");
    assert_eq!(out["parameters"]["sprung_mass_kg"], 290.0);
}

#[test]
fn a_node_recording_of_before_replays_bit_for_bit() {
    let out = json(&["replay", &data("legacy_node.mcap"), "--json"]);
    assert_eq!(
        out["road"],
        "the node's run (road \"sine\", clock wall, period 5000000 ns)"
    );
    assert_eq!(out["compared_states"], 60);
    assert_eq!(out["bit_identical_states"], 60, "{out}");
}

#[test]
fn a_chirp_recording_of_before_is_analysed_by_its_recorded_road() {
    let out = json(&["analyze", &data("legacy_simulate_road.mcap"), "--json"]);
    assert_eq!(out["method"], "h1");
    assert_eq!(out["method_reason"], "the recorded road source is chirp");
    assert_eq!(out["parameters"]["unsprung_mass_kg"], 59.0);
    assert_eq!(out["notes"].as_array().map(Vec::len), Some(0), "{out}");
}
