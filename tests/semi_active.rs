//! Semi-active dampers in batch runs, through the real binary: `simulate --suspension`
//! records the mode, `replay` repeats such a recording bit for bit, the semi-active sine run
//! is the library's RK4 model, and bad damper settings are named.

mod common;

use common::{fails, json, ok};

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("qc-semi-active-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("{name}.mcap"))
}

const SKYHOOK: [&str; 10] = [
    "--suspension",
    "skyhook",
    "--min-damping",
    "200",
    "--max-damping",
    "4000",
    "--sky-damping",
    "2500",
    "--settle",
    "5",
];

#[test]
fn a_skyhook_sweep_records_its_mode_and_replays_bit_for_bit() {
    let path = temp("sweep");
    let file = path.to_str().unwrap();
    let mut args = vec![
        "simulate",
        "--frequency",
        "1,3",
        "--cycles",
        "3",
        "--out",
        file,
        "--json",
    ];
    args.extend(SKYHOOK);
    let run = json(&args);
    assert_eq!(run["integrator"], "rk4");
    assert_eq!(run["suspension"]["mode"], "skyhook");
    assert_eq!(run["suspension"]["max_damping_n_s_per_m"], 4000.0);
    let info = json(&["info", file, "--json"]);
    let meta = info["metadata"]["quarter_car"]["suspension"]
        .as_str()
        .expect("the mode in the metadata");
    assert!(
        meta.contains("\"mode\":\"skyhook\"") && meta.contains("\"sky_damping_n_s_per_m\":2500.0"),
        "{meta}"
    );
    let replay = json(&["replay", file, "--json"]);
    // 1 Hz: 5 s settle + 3 cycles; 3 Hz: 5 s + 1 s.
    assert_eq!(replay["compared_states"], 14000);
    assert_eq!(replay["bit_identical_states"], 14000, "{replay}");
    // And the skyhook is not the passive run: the same sweep without it differs.
    let passive = json(&[
        "simulate",
        "--frequency",
        "1",
        "--cycles",
        "3",
        "--settle",
        "5",
        "--json",
    ]);
    let gain = |doc: &serde_json::Value| {
        doc["runs"][0]["outputs"]["sprung_displacement"]["measured_gain_m_per_m"]
            .as_f64()
            .unwrap()
    };
    assert!(
        gain(&run) < 0.5 * gain(&passive),
        "skyhook {} vs passive {}",
        gain(&run),
        gain(&passive)
    );
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}

#[test]
fn bad_damper_settings_are_named() {
    for (args, must) in [
        (
            vec![
                "simulate",
                "--suspension",
                "skyhook",
                "--max-damping",
                "100",
            ],
            "--max-damping = 100",
        ),
        (
            vec![
                "simulate",
                "--suspension",
                "groundhook",
                "--min-damping",
                "-1",
            ],
            "--min-damping = -1",
        ),
        (
            vec![
                "simulate",
                "--suspension",
                "skyhook",
                "--sky-damping",
                "NaN",
            ],
            "--sky-damping = NaN",
        ),
        (
            vec![
                "simulate",
                "--suspension",
                "skyhook",
                "--max-damping",
                "1e7",
            ],
            "--max-damping = 10000000 N s/m is too large",
        ),
        (
            vec!["simulate", "--suspension", "skyhook", "--min-damping", "0"],
            "--settle",
        ),
        (
            vec![
                "simulate",
                "--road",
                "iso8608",
                "--suspension",
                "skyhook",
                "--max-damping",
                "1e7",
            ],
            "--max-damping = 10000000",
        ),
        (
            vec!["simulate", "--road", "iso8608", "--road-class", "J"],
            "--road-class \"J\"",
        ),
        (
            vec!["simulate", "--road", "iso8608", "--speed", "0"],
            "--speed = 0",
        ),
        (
            vec!["simulate", "--road", "iso8608", "--duration", "3"],
            "--duration 3",
        ),
    ] {
        let err = fails(&args);
        assert!(err.contains(must), "{args:?}: {err}");
    }
}

#[test]
fn an_iso8608_simulate_recording_is_refused_by_replay_with_the_reason() {
    let path = temp("iso");
    let file = path.to_str().unwrap();
    ok(&[
        "simulate",
        "--road",
        "iso8608",
        "--duration",
        "20",
        "--out",
        file,
    ]);
    let err = fails(&["replay", file]);
    assert!(err.contains("ISO 8608") && err.contains("seeded"), "{err}");
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}
