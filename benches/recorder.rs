//! Recorder throughput against the bare mcap crate writing the same messages, side by side in one
//! run, and the bytes a simulated second costs.
//!
//!     cargo bench --bench recorder
//!
//! Both write N QuarterCarState messages of a sine run with zstd chunks of 1 MiB to a temporary
//! file. The bare loop hands the crate bytes serialised beforehand; the recorder serialises each
//! message itself (as the node's recording thread does) and flushes each second of log time.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::time::Instant;

use quarter_car::model::{Integrator, Model, Outputs, Params};
use quarter_car::msgs::{Header, QuarterCarState};
use quarter_car::record::{schema, Qos, Recorder, CDR_LE_HEADER};
use quarter_car::road::Sine;
use quarter_car::sim::run_road;
use ros2_client::builtin_interfaces::Time;

const N: u64 = 1_000_000;

fn states() -> Vec<QuarterCarState> {
    let mut model = Model::new(Params::paper_base_case(), 1e-3, Integrator::Exact).unwrap();
    let mut out = Vec::with_capacity(N as usize);
    run_road(
        &mut model,
        &Sine::paper_default(),
        N,
        |n, _, o: &Outputs| {
            out.push(QuarterCarState::from_outputs(
                Header::new(Time::from_nanos(n as i64 * 1_000_000), "quarter_car"),
                n,
                o,
            ));
        },
    );
    out
}

fn bare(states: &[QuarterCarState], path: &std::path::Path) -> (f64, u64) {
    let encoded: Vec<Vec<u8>> = states
        .iter()
        .map(|s| {
            let mut v = CDR_LE_HEADER.to_vec();
            cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(&mut v, s).unwrap();
            v
        })
        .collect();
    let start = Instant::now();
    let file = std::fs::File::create(path).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(1024 * 1024))
        .create(BufWriter::new(file))
        .unwrap();
    let sid = w
        .add_schema(
            schema::QUARTER_CAR_STATE.name,
            "ros2msg",
            schema::QUARTER_CAR_STATE.data().as_bytes(),
        )
        .unwrap();
    let cid = w
        .add_channel(sid, "/quarter_car/state", "cdr", &BTreeMap::new())
        .unwrap();
    for (i, data) in encoded.iter().enumerate() {
        let t = (i as u64 + 1) * 1_000_000;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: cid,
                sequence: i as u32 + 1,
                log_time: t,
                publish_time: t,
            },
            data,
        )
        .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    (
        start.elapsed().as_secs_f64(),
        std::fs::metadata(path).unwrap().len(),
    )
}

fn recorder(states: &[QuarterCarState], path: &std::path::Path) -> (f64, u64) {
    let start = Instant::now();
    let mut rec = Recorder::create(path, quarter_car::record::Overwrite::Replace).unwrap();
    let ch = rec
        .add_channel(
            "/quarter_car/state",
            &schema::QUARTER_CAR_STATE,
            Qos::DEFAULT,
        )
        .unwrap();
    for s in states {
        let t = s.step * 1_000_000;
        rec.write(ch, t, t, s).unwrap();
    }
    rec.finish().unwrap();
    (
        start.elapsed().as_secs_f64(),
        std::fs::metadata(path).unwrap().len(),
    )
}

fn main() {
    let states = states();
    let dir = tempfile::tempdir().unwrap();
    let (mut best_bare, mut best_rec) = (f64::INFINITY, f64::INFINITY);
    let (mut bytes_bare, mut bytes_rec) = (0, 0);
    for _ in 0..3 {
        let (t, b) = bare(&states, &dir.path().join("bare.mcap"));
        best_bare = best_bare.min(t);
        bytes_bare = b;
        let (t, b) = recorder(&states, &dir.path().join("rec.mcap"));
        best_rec = best_rec.min(t);
        bytes_rec = b;
    }
    let simulated_s = N as f64 * 1e-3;
    println!("{N} QuarterCarState messages (1 kHz, {simulated_s} s simulated), zstd, 1 MiB chunks, best of 3");
    println!(
        "bare mcap crate (pre-serialised): {:>10.0} msg/s, {:>8.1} kB per simulated second",
        N as f64 / best_bare,
        bytes_bare as f64 / simulated_s / 1e3
    );
    println!(
        "Recorder (serialises, flushes 1/s): {:>8.0} msg/s, {:>8.1} kB per simulated second",
        N as f64 / best_rec,
        bytes_rec as f64 / simulated_s / 1e3
    );
    println!("recorder / bare throughput: {:.2}", best_bare / best_rec);
    println!(
        "recorder CPU at 1 kHz: {:.2} % of one core",
        1000.0 / (N as f64 / best_rec) * 100.0
    );
}
