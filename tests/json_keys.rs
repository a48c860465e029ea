//! The `--json` documents keep their keys, nesting and order (sorted, as every `--json` document
//! prints them): scripts read them by name (INTERFACE.md). The lists are those main printed
//! before the documents became structs. The CSV of `response` and `optimize`, read back by the
//! csv crate's reader, holds the `--json` document's numbers.

mod common;

use common::ok;

const RECORDING: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/node_150_steps.mcap"
);

/// The keys of the objects at `indent` spaces in pretty-printed JSON, in the order printed,
/// one list per object opened at `indent - 2` (the text, not a parsed map, so order counts).
fn keys_at(text: &str, indent: usize) -> Vec<Vec<String>> {
    let mut objects: Vec<Vec<String>> = Vec::new();
    let mut open = false;
    for line in text.lines() {
        let lead = line.len() - line.trim_start().len();
        let body = line.trim_start();
        if lead == indent - 2 && body.ends_with('{') {
            objects.push(Vec::new());
            open = true;
        } else if lead == indent - 2 && body.starts_with('}') {
            open = false;
        } else if open && lead == indent && body.starts_with('"') {
            let key = body[1..].split('"').next().unwrap().to_string();
            objects.last_mut().unwrap().push(key);
        }
    }
    objects
}

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// Runs the command; its document's top-level keys in the order printed, and the document.
fn document(args: &[&str]) -> (Vec<String>, serde_json::Value) {
    let text = String::from_utf8(ok(args).stdout).unwrap();
    let mut objects = keys_at(&text, 2);
    assert_eq!(objects.len(), 1, "one document: {text}");
    (objects.remove(0), serde_json::from_str(&text).unwrap())
}

/// An object's keys (sorted: a parsed map).
fn keys(v: &serde_json::Value) -> Vec<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

#[test]
fn info_json_keeps_its_keys_in_order() {
    let (top, d) = document(&["info", "--json", RECORDING]);
    assert_eq!(
        top,
        names(&[
            "closed_loop",
            "duration_s",
            "end_time_s",
            "metadata",
            "parameter_sets",
            "path",
            "profile",
            "simulation_control",
            "size_bytes",
            "start_time_s",
            "steps",
            "topics",
        ])
    );
    let keys =
        |v: &serde_json::Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
    assert_eq!(
        keys(&d["steps"]),
        names(&[
            "count",
            "first_step",
            "gap_count",
            "gaps",
            "last_step",
            "missing_steps",
            "topic"
        ])
    );
    for topic in d["topics"].as_array().unwrap() {
        assert_eq!(
            keys(topic),
            names(&[
                "message_count",
                "message_encoding",
                "rate_hz",
                "topic",
                "type"
            ])
        );
    }
    let sets = d["parameter_sets"].as_array().unwrap();
    assert!(!sets.is_empty());
    for set in sets {
        assert_eq!(
            keys(set),
            names(&[
                "log_time_s",
                "sprung_mass_kg",
                "suspension_damping_n_s_per_m",
                "suspension_stiffness_n_per_m",
                "tire_stiffness_n_per_m",
                "unsprung_mass_kg",
            ])
        );
    }
    // The recording's 150 steps, none missing.
    assert_eq!(
        (&d["steps"]["count"], &d["steps"]["missing_steps"]),
        (&serde_json::json!(150), &serde_json::json!(0))
    );
}

#[test]
fn recover_json_keeps_its_keys_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("r.mcap");
    let (top, d) = document(&["recover", RECORDING, out_path.to_str().unwrap(), "--json"]);
    assert_eq!(
        top,
        names(&[
            "chunks_dropped",
            "chunks_kept",
            "dropped",
            "end_time_s",
            "input",
            "messages",
            "messages_per_topic",
            "metadata_records",
            "output",
            "start_time_s",
            "stopped_at",
        ])
    );
    assert_eq!(
        (&d["chunks_dropped"], &d["dropped"], &d["stopped_at"]),
        (
            &serde_json::json!(0),
            &serde_json::json!([]),
            &serde_json::Value::Null
        )
    );
}

#[test]
fn optimize_json_keeps_its_keys_in_order() {
    let (top, d) = document(&["optimize", "--no-semi-active", "--json"]);
    assert_eq!(
        top,
        names(&[
            "car",
            "evaluations",
            "grid_optimum",
            "limits",
            "method",
            "optimum",
            "optimum_on_front",
            "paper_recommendation",
            "pareto_front",
            "pareto_front_exact",
            "pareto_front_size",
            "plot",
            "reference_design",
            "refined",
            "road",
            "search_range",
            "semi_active",
            "simulation",
            "threads",
            "wall_time_s",
        ])
    );
    let keys =
        |v: &serde_json::Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
    let design = names(&[
        "damping_ratio",
        "metrics",
        "natural_frequency_hz",
        "suspension_damping_n_s_per_m",
        "suspension_stiffness_n_per_m",
    ]);
    assert_eq!(
        keys(&d["car"]),
        names(&[
            "sprung_mass_kg",
            "static_tire_load_n",
            "tire_stiffness_n_per_m",
            "unsprung_mass_kg"
        ])
    );
    assert_eq!(
        keys(&d["limits"]),
        names(&["max_rms_dynamic_tire_load_ratio", "max_rms_working_space_m"])
    );
    assert_eq!(
        keys(&d["search_range"]),
        names(&[
            "grid_points_per_axis",
            "max_suspension_damping_n_s_per_m",
            "max_suspension_stiffness_n_per_m",
            "min_suspension_damping_n_s_per_m",
            "min_suspension_stiffness_n_per_m",
        ])
    );
    for v in [&d["optimum"], &d["grid_optimum"]]
        .into_iter()
        .chain(d["pareto_front"].as_array().unwrap())
    {
        assert_eq!(keys(v), design);
    }
    for j in [
        "paper_recommendation",
        "optimum_on_front",
        "reference_design",
    ] {
        assert_eq!(
            keys(&d[j]),
            names(&[
                "design",
                "dominated",
                "front_comfort_at_same_road_holding_m_per_s2",
                "front_road_holding_at_same_comfort",
                "meets_limits",
                "tire_load_vs_optimum_percent",
                "verdict",
                "wk_rms_vs_optimum_percent",
                "working_space_vs_optimum_percent",
            ]),
            "{j}"
        );
        assert_eq!(keys(&d[j]["design"]), design, "{j}");
    }
    assert_eq!(
        (
            &d["method"],
            &d["simulation"],
            &d["semi_active"],
            &d["plot"]
        ),
        (
            &serde_json::json!("analytic"),
            &serde_json::Value::Null,
            &serde_json::Value::Null,
            &serde_json::Value::Null
        )
    );
}

#[test]
fn replay_and_simulate_road_json_keep_their_keys_in_order() {
    let (top, d) = document(&["replay", RECORDING, "--json"]);
    assert_eq!(
        top,
        names(&[
            "bit_identical_states",
            "compared_states",
            "first_rejection",
            "input",
            "max_abs_difference",
            "parameters",
            "parameters_overridden",
            "rejected_samples",
            "road",
            "steps",
            "wall_s",
        ])
    );
    // The node's run replays bit for bit.
    assert_eq!(d["bit_identical_states"], d["compared_states"]);
    assert_eq!(d["steps"], serde_json::json!(150));

    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("road.mcap");
    let (top, d) = document(&[
        "simulate-road",
        "--road",
        "chirp",
        "--duration",
        "1",
        "--out",
        mcap.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        top,
        names(&[
            "dt_s",
            "file",
            "parameters",
            "road",
            "simulated_s",
            "steps",
            "wall_s",
        ])
    );
    assert_eq!(
        (&d["steps"], &d["road"]["source"]),
        (&serde_json::json!(1000), &serde_json::json!("chirp"))
    );
}

#[test]
fn metrics_json_keeps_its_keys_in_order() {
    let (top, d) = document(&[
        "metrics",
        "--recording",
        RECORDING,
        "--settle",
        "0",
        "--json",
    ]);
    assert_eq!(
        top,
        names(&[
            "closed_loop",
            "duration_s",
            "metrics",
            "parameters",
            "recording",
            "sample_step_s",
            "settle_s",
            "states",
            "step_gaps",
            "topic",
        ])
    );
    assert_eq!(
        (&d["states"], &d["step_gaps"]),
        (&serde_json::json!(150), &serde_json::json!(0))
    );

    let (top, d) = document(&[
        "metrics",
        "--road-class",
        "B",
        "--speed",
        "25",
        "--duration",
        "20",
        "--json",
    ]);
    assert_eq!(
        top,
        names(&["analytic", "parameters", "road", "simulated", "simulation"])
    );
    // The analytic metrics and each simulated mode's have the same keys.
    let rows = d["simulated"].as_array().unwrap();
    assert!(!rows.is_empty());
    for row in rows {
        assert_eq!(
            keys(row),
            names(&[
                "damping",
                "meets_limits",
                "metrics",
                "mode",
                "tire_load_change_vs_passive_percent",
                "wk_rms_change_vs_passive_percent",
                "working_space_change_vs_passive_percent",
            ])
        );
        assert_eq!(keys(&row["metrics"]), keys(&d["analytic"]));
    }
}

/// The keys of each output's object, which all outputs share but for the gain's unit suffix.
fn output_keys(outputs: &serde_json::Value, keys_with: &dyn Fn(&str) -> Vec<String>) {
    let o = outputs.as_object().unwrap();
    assert_eq!(
        o.keys().cloned().collect::<Vec<_>>(),
        names(&[
            "sprung_acceleration",
            "sprung_displacement",
            "suspension_travel",
            "tire_deflection",
            "unsprung_displacement",
        ])
    );
    for (name, v) in o {
        let suffix = if name == "sprung_acceleration" {
            "per_s2"
        } else {
            "m_per_m"
        };
        assert_eq!(keys(v), keys_with(suffix), "{name}");
    }
}

#[test]
fn simulate_and_analyze_json_keep_their_keys_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let sine = dir.path().join("sine.mcap");
    let (top, d) = document(&[
        "simulate",
        "--frequency",
        "1,5",
        "--out",
        sine.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        top,
        names(&[
            "amplitude_m",
            "cycles",
            "dt_s",
            "integrator",
            "parameters",
            "runs",
            "simulated_s",
            "suspension",
            "wall_s",
        ])
    );
    for run in d["runs"].as_array().unwrap() {
        assert_eq!(
            keys(run),
            names(&["frequency_hz", "outputs", "settle_s", "steps", "window_s"])
        );
        output_keys(&run["outputs"], &|s| {
            names(&[
                &format!("analytic_gain_{s}"),
                "analytic_phase_deg",
                &format!("measured_gain_{s}"),
                "measured_phase_deg",
                "phase_error_deg",
                "relative_gain_error",
            ])
        });
    }

    let (top, d) = document(&["analyze", sine.to_str().unwrap(), "--json"]);
    let analysis_keys = names(&[
        "closed_loop",
        "dt_s",
        "excluded",
        "file",
        "method",
        "method_reason",
        "notes",
        "parameters",
        "segments",
        "spectra",
        "states",
        "summary",
        "timing",
        "topic",
        "warnings",
    ]);
    assert_eq!(top, analysis_keys);
    let segments = d["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 2);
    for s in segments {
        assert_eq!(
            keys(s),
            names(&[
                "change_per_cycle",
                "cycles",
                "first_step",
                "fit_first_step",
                "fit_last_step",
                "frequency_hz",
                "half_window_spread",
                "last_step",
                "measured_frequency_hz",
                "model_settle_s",
                "outputs",
                "settle_rule",
                "settle_s",
                "settled_by",
                "warning",
                "window_s",
            ])
        );
        // A sine fit has no coherence: the key is left out, not null.
        output_keys(&s["outputs"], &|s| {
            names(&[
                &format!("analytic_gain_{s}"),
                "analytic_phase_deg",
                &format!("gain_{s}"),
                "phase_deg",
                "phase_error_deg",
                "relative_gain_error",
            ])
        });
    }
    for v in d["summary"].as_object().unwrap().values() {
        assert_eq!(
            keys(v),
            names(&["estimates", "max_abs_relative_gain_error"])
        );
    }
    assert_eq!(keys(&d["timing"]), names(&["analysis_s", "read_decode_s"]));
    assert_eq!(
        (&d["closed_loop"], &d["method"]),
        (&serde_json::Value::Null, &serde_json::json!("stepped_sine"))
    );

    let chirp = dir.path().join("chirp.mcap");
    ok(&[
        "simulate-road",
        "--road",
        "chirp",
        "--duration",
        "30",
        "--out",
        chirp.to_str().unwrap(),
    ]);
    let (top, d) = document(&["analyze", chirp.to_str().unwrap(), "--json"]);
    assert_eq!(top, analysis_keys);
    let spectra = d["spectra"].as_array().unwrap();
    assert_eq!(spectra.len(), 1);
    assert_eq!(
        keys(&spectra[0]),
        names(&[
            "averages",
            "band_hz",
            "bins_between_lines_left_out",
            "first_step",
            "frequency_hz",
            "from_rest",
            "last_step",
            "outputs",
            "parameters",
            "resolution_hz",
            "segment_s",
            "skipped_s",
        ])
    );
    output_keys(&spectra[0]["outputs"], &|s| {
        names(&[
            &format!("analytic_gain_{s}"),
            "analytic_phase_deg",
            "coherence",
            &format!("gain_{s}"),
            "phase_deg",
            "relative_gain_error",
        ])
    });
}

#[test]
fn simulate_iso8608_and_response_json_keep_their_keys_in_order() {
    let (top, d) = document(&[
        "simulate",
        "--road",
        "iso8608",
        "--duration",
        "10",
        "--settle",
        "2",
        "--json",
    ]);
    assert_eq!(
        top,
        names(&[
            "dt_s",
            "integrator",
            "metrics",
            "parameters",
            "road",
            "simulated_s",
            "steps",
            "suspension",
            "wall_s",
        ])
    );
    assert_eq!(
        keys(&d["metrics"]),
        names(&[
            "comfort_rating",
            "peak_dynamic_tire_load_ratio",
            "peak_sprung_acceleration_m_per_s2",
            "peak_working_space_m",
            "rms_dynamic_tire_load_ratio",
            "rms_sprung_acceleration_m_per_s2",
            "rms_working_space_m",
            "wk_rms_sprung_acceleration_m_per_s2",
        ])
    );

    let (top, d) = document(&["response", "--json"]);
    assert_eq!(top, names(&["frequency_hz", "outputs", "parameters"]));
    output_keys(&d["outputs"], &|s| {
        names(&[&format!("gain_{s}"), "peaks", "phase_deg"])
    });
    let peaks = d["outputs"]["sprung_acceleration"]["peaks"]
        .as_array()
        .unwrap();
    assert!(!peaks.is_empty());
    for p in peaks {
        assert_eq!(keys(p), names(&["frequency_hz", "gain_per_s2", "kind"]));
    }
}

/// The CSV of `response` and `optimize`, read back by the csv crate's reader: the header, and
/// every number as Rust prints it (`0`, not `0.0`), equal to the `--json` document's.
#[test]
fn response_and_optimize_csv_read_back_as_their_json() {
    let csv_of = |args: &[&str]| {
        let text = ok(args).stdout;
        let mut r = csv::Reader::from_reader(text.as_slice());
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        let rows: Vec<Vec<String>> = r
            .records()
            .map(|x| x.unwrap().iter().map(String::from).collect())
            .collect();
        (header, rows)
    };
    let (header, rows) = csv_of(&["response", "--csv"]);
    let (_, d) = document(&["response", "--json"]);
    let outputs = [
        ("sprung_displacement", "m_per_m"),
        ("unsprung_displacement", "m_per_m"),
        ("suspension_travel", "m_per_m"),
        ("tire_deflection", "m_per_m"),
        ("sprung_acceleration", "per_s2"),
    ];
    let mut want = names(&["frequency_hz"]);
    for (o, s) in outputs {
        want.push(format!("{o}_gain_{s}"));
        want.push(format!("{o}_phase_deg"));
    }
    assert_eq!(header, want);
    let grid = d["frequency_hz"].as_array().unwrap();
    assert_eq!(rows.len(), grid.len());
    assert_eq!(
        rows[0][0], "0",
        "the grid starts at 0, printed as Rust prints it"
    );
    let number = |s: &str| s.parse::<f64>().unwrap();
    // serde_json's default parser is not correctly rounded: equal to its last digits.
    let same = |a: f64, b: &serde_json::Value| {
        let b = b.as_f64().unwrap();
        a == b || (a - b).abs() <= 1e-15 * a.abs().max(b.abs())
    };
    for (i, row) in rows.iter().enumerate() {
        assert!(same(number(&row[0]), &grid[i]), "row {i}");
        for (k, (o, s)) in outputs.iter().enumerate() {
            let out = &d["outputs"][o];
            let gain = &out[format!("gain_{s}")][i];
            assert!(same(number(&row[1 + 2 * k]), gain), "{o} row {i}");
            assert!(
                same(number(&row[2 + 2 * k]), &out["phase_deg"][i]),
                "{o} row {i}"
            );
        }
    }

    let (header, rows) = csv_of(&["optimize", "--no-semi-active", "--csv"]);
    let (_, d) = document(&["optimize", "--no-semi-active", "--json"]);
    assert_eq!(
        header,
        names(&[
            "suspension_stiffness_n_per_m",
            "suspension_damping_n_s_per_m",
            "natural_frequency_hz",
            "damping_ratio",
            "wk_rms_sprung_acceleration_m_per_s2",
            "rms_dynamic_tire_load_ratio",
            "rms_working_space_m",
            "rms_sprung_acceleration_m_per_s2",
        ])
    );
    let front = d["pareto_front"].as_array().unwrap();
    assert_eq!(rows.len(), front.len());
    for (row, design) in rows.iter().zip(front) {
        for (field, key) in row.iter().zip(&header[..4]) {
            assert!(same(number(field), &design[key]), "{key} {field}");
            assert!(!field.ends_with(".0"), "{key} {field}: as Rust prints it");
        }
        for (field, key) in row[4..].iter().zip(&header[4..]) {
            assert!(
                same(number(field), &design["metrics"][key]),
                "{key} {field}"
            );
        }
    }
}
