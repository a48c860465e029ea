//! Corrupt recordings through the real binary: a seeded, deterministic mutation loop over a
//! recording of each kind the program writes (batch `simulate`, `simulate-road`, a node
//! recording: `tests/data/node_150_steps.mcap`), each mutant run through `info`, `info --json`,
//! `replay`, `analyze` and `recover` in a subprocess. Every run must end by itself (a timeout is a
//! hang), without a signal (an abort) or a panic, with either success or a clear error on stderr;
//! a recovered file must open, and hold what recover said. The inputs that crashed 0.1.0 are kept
//! in `tests/data/corrupt/` and run first.
//!
//! `QC_FUZZ_CASES` sets the number of mutants (default 1000: about 5000 runs, under a minute
//! on two cores); `QC_FUZZ_SEED` the seed.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A run longer than this is a hang (the longest legitimate run here takes a few ms).
const TIMEOUT: Duration = Duration::from_secs(20);

/// A small, fast generator (SplitMix64): the same seed gives the same mutants everywhere.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One mutation of `data`, and its name for the failure message.
fn mutate(rng: &mut Rng, data: &[u8]) -> (Vec<u8>, String) {
    let mut d = data.to_vec();
    let len = d.len();
    let name = match rng.below(7) {
        0 => {
            let cut = rng.below(len);
            d.truncate(cut);
            format!("truncated to {cut} bytes")
        }
        1 => {
            let mut at = Vec::new();
            for _ in 0..1 + rng.below(3) {
                let p = rng.below(len);
                d[p] ^= 1 << rng.below(8);
                at.push(p);
            }
            format!("bits flipped at {at:?}")
        }
        2 => {
            // A u64 size or offset field overwritten: anywhere, with the values that hurt.
            let p = rng.below(len - 8);
            let v = match rng.below(6) {
                0 => 0,
                1 => u64::MAX,
                2 => 1 << 63,
                3 => len as u64,
                4 => rng.below(1 << 20) as u64,
                _ => rng.next(),
            };
            d[p..p + 8].copy_from_slice(&v.to_le_bytes());
            format!("u64 {v} written at {p}")
        }
        3 => {
            let p = rng.below(len);
            let n = (1 + rng.below(300)).min(len - p);
            d[p..p + n].fill(0);
            format!("{n} bytes zeroed at {p}")
        }
        4 => {
            // The header and the first chunk's header.
            let p = rng.below(120.min(len));
            let v = rng.below(256) as u8;
            d[p] = v;
            format!("byte {p} set to {v} (header)")
        }
        5 => {
            // The footer, the summary offsets and the end magic.
            let p = len - 1 - rng.below(400.min(len));
            let v = rng.below(256) as u8;
            d[p] = v;
            format!("byte {p} set to {v} (footer/summary)")
        }
        _ => {
            // A record length anywhere: a u32 or a u64 field off by a little.
            let p = rng.below(len - 4);
            let v = u32::from_le_bytes(d[p..p + 4].try_into().unwrap())
                .wrapping_add(1 + rng.below(16) as u32);
            d[p..p + 4].copy_from_slice(&v.to_le_bytes());
            format!("u32 at {p} raised to {v}")
        }
    };
    (d, name)
}

/// What one run did wrong, if anything; else its stdout when it succeeded.
fn run(args: &[&str]) -> Result<Option<Vec<u8>>, String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_quarter-car"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if started.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("{args:?}: no end within {TIMEOUT:?} (a hang)"));
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let out = child.wait_with_output().expect("output");
    let stderr = String::from_utf8_lossy(&out.stderr);
    use std::os::unix::process::ExitStatusExt;
    if let Some(signal) = status.signal() {
        return Err(format!("{args:?}: killed by signal {signal}: {stderr}"));
    }
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        return Err(format!("{args:?}: a panic: {stderr}"));
    }
    match status.code() {
        Some(0) => Ok(Some(out.stdout)),
        Some(1) if stderr.contains("error: ") => Ok(None),
        code => Err(format!(
            "{args:?}: exit {code:?} without a clear error: {stderr}"
        )),
    }
}

/// `info --json` without what differs between copies of one file (its path and size).
fn info_json(stdout: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(stdout).expect("one JSON document");
    let o = v.as_object_mut().unwrap();
    o.remove("path");
    o.remove("size_bytes");
    v
}

/// Messages per topic as `info --json` counts them.
fn counts(info: &serde_json::Value) -> std::collections::BTreeMap<String, u64> {
    info["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            let topic = t["topic"].as_str().unwrap().to_string();
            (topic, t["message_count"].as_u64().unwrap())
        })
        .collect()
}

/// Runs every command on `file`. Where `info --json` succeeds it must say what it says of the
/// `original` (the damage was somewhere nothing reads, or it would have been refused); a recover
/// that succeeds must write a file that opens and holds what it reported.
fn check(file: &Path, original: &serde_json::Value, scratch: &Path) -> Vec<String> {
    let f = file.to_str().unwrap();
    let out = scratch.join("recovered.mcap");
    let o = out.to_str().unwrap();
    let mut problems = Vec::new();
    for args in [vec!["info", f], vec!["replay", f], vec!["analyze", f]] {
        if let Err(p) = run(&args) {
            problems.push(p);
        }
    }
    match run(&["info", "--json", f]) {
        Err(p) => problems.push(p),
        Ok(Some(stdout)) if info_json(&stdout) != *original => problems.push(format!(
            "info --json reads the damaged file as something else than the original: {}",
            String::from_utf8_lossy(&stdout)
        )),
        Ok(_) => {}
    }
    let _ = std::fs::remove_file(&out);
    match run(&["recover", f, o, "--json"]) {
        Err(p) => problems.push(p),
        Ok(Some(stdout)) => {
            let report: serde_json::Value = serde_json::from_slice(&stdout).unwrap();
            match run(&["info", "--json", o]) {
                Ok(Some(info)) => {
                    let said: std::collections::BTreeMap<String, u64> =
                        serde_json::from_value(report["messages_per_topic"].clone()).unwrap();
                    let holds = counts(&info_json(&info));
                    if said != holds {
                        problems.push(format!("recover said {said:?}, its output holds {holds:?}"));
                    }
                }
                Ok(None) => problems.push("recover's output does not open".into()),
                Err(p) => problems.push(format!("recover's output: {p}")),
            }
        }
        Ok(None) => {}
    }
    problems
}

fn recordings(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let sim = dir.join("simulate.mcap");
    let road = dir.join("road.mcap");
    let s = sim.to_str().unwrap();
    let r = road.to_str().unwrap();
    common::ok(&[
        "simulate",
        "--frequency",
        "2",
        "--dt",
        "0.005",
        "--cycles",
        "2",
        "--settle",
        "0.5",
        "--out",
        s,
    ]);
    common::ok(&[
        "simulate-road",
        "--road",
        "chirp",
        "--duration",
        "0.5",
        "--out",
        r,
    ]);
    let node = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/node_150_steps.mcap");
    [("simulate", sim), ("simulate-road", road), ("node", node)]
        .into_iter()
        .map(|(name, path)| (name.to_string(), std::fs::read(path).unwrap()))
        .collect()
}

#[test]
fn the_inputs_that_crashed_are_clear_errors() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/corrupt");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 2, "the regression files are in {dir:?}");
    for file in &files {
        let problems = check(file, &serde_json::Value::Null, scratch.path());
        assert!(problems.is_empty(), "{file:?}: {problems:#?}");
        let err = common::fails(&["info", file.to_str().unwrap()]);
        assert!(err.contains("at byte "), "names the offset: {err}");
    }
}

#[test]
fn mutated_recordings_never_crash_hang_or_lie() {
    let scratch = tempfile::tempdir().unwrap();
    let sources = recordings(scratch.path());
    // What info says of each whole file.
    let originals: Vec<serde_json::Value> = sources
        .iter()
        .map(|(name, data)| {
            let path = scratch.path().join(format!("{name}.orig.mcap"));
            std::fs::write(&path, data).unwrap();
            info_json(&common::ok(&["info", "--json", path.to_str().unwrap()]).stdout)
        })
        .collect();
    let cases: usize = std::env::var("QC_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    let seed: u64 = std::env::var("QC_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(16);
    // The mutants, made up front from one generator: the same cases whatever the threads do.
    let mut rng = Rng(seed);
    let mutants: Vec<(String, Vec<u8>, &serde_json::Value)> = (0..cases)
        .map(|i| {
            let (name, data) = &sources[i % sources.len()];
            let (mutant, how) = mutate(&mut rng, data);
            (
                format!("case {i}: {name}, {how}"),
                mutant,
                &originals[i % sources.len()],
            )
        })
        .collect();
    let next = AtomicUsize::new(0);
    let problems = Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
    let started = Instant::now();
    std::thread::scope(|s| {
        for t in 0..threads {
            let (next, problems, mutants) = (&next, &problems, &mutants);
            let root = scratch.path();
            let dir = scratch.path().join(format!("t{t}"));
            std::fs::create_dir(&dir).unwrap();
            s.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((what, data, original)) = mutants.get(i) else {
                    break;
                };
                let file = dir.join("mutant.mcap");
                std::fs::write(&file, data).unwrap();
                let found = check(&file, original, &dir);
                if !found.is_empty() {
                    let keep = root.join(format!("failing_{i}.mcap"));
                    std::fs::copy(&file, &keep).unwrap();
                    problems.lock().unwrap().push(format!("{what}: {found:#?}"));
                }
            });
        }
    });
    let problems = problems.into_inner().unwrap();
    eprintln!(
        "{cases} mutants, {} runs, in {:.1} s on {threads} threads",
        cases * 6,
        started.elapsed().as_secs_f64()
    );
    if !problems.is_empty() {
        // Keep the failing files for a look (the temp dir is otherwise removed).
        let keep = scratch.keep();
        panic!(
            "{} of {cases} mutants went wrong (files in {keep:?}):\n{}",
            problems.len(),
            problems.join("\n")
        );
    }
}
