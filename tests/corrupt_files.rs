//! Corrupt recordings: a seeded, deterministic mutation loop (truncations, bit flips, size fields
//! overwritten anywhere and in real records, zeroed ranges, header and footer hits) over a
//! recording of each kind the program writes (batch `simulate`, `simulate-road`, a node
//! recording: `tests/data/node_150_steps.mcap`).
//!
//! - Through the library, in this process, thousands of mutants: every read `info`, `replay` and
//!   `analyze` make, and `recover`, each case inside `catch_unwind` and watched for a hang. An
//!   abort (what 0.1.0 did) ends this test binary with the signal, which fails the test too.
//! - Through the real binary, a sample: each mutant run through `info`, `info --json`,
//!   `replay`, `analyze` and `recover` in a subprocess.
//!
//! Every run must end by itself (a timeout is a hang), without a signal (an abort) or a panic,
//! with either success or a clear error; where a damaged file still opens it must read as the
//! original (the damage was where nothing reads); a recovered file must open and hold what recover
//! said. The inputs that crashed 0.1.0 are kept in `tests/data/corrupt/` and run first, and so are
//! things that are not recordings at all (random bytes, a folder, /dev/null, a FIFO).
//!
//! `QC_FUZZ_CASES` sets the number of library mutants (default 4000) and `QC_FUZZ_BIN_CASES` of
//! binary ones (default 200, 1200 runs); `QC_FUZZ_SEED` the seed. All of it takes about 20 s on
//! two busy cores.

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

/// Where the length fields of a file's records are: every top-level record's, and inside each
/// chunk its uncompressed size and records length (offsets of the u64 fields).
fn size_fields(data: &[u8]) -> Vec<usize> {
    let u64_at = |at: usize| u64::from_le_bytes(data[at..at + 8].try_into().unwrap());
    let mut fields = Vec::new();
    let mut at = 8;
    while at + 9 <= data.len() {
        let (opcode, len) = (data[at], u64_at(at + 1) as usize);
        fields.push(at + 1);
        if opcode == 0x06 {
            let body = at + 9;
            let name_len = u32::from_le_bytes(data[body + 28..body + 32].try_into().unwrap());
            fields.push(body + 16); // uncompressed size
            fields.push(body + 32 + name_len as usize); // records length
        }
        if opcode == 0x02 {
            break;
        }
        at += 9 + len;
    }
    fields
}

/// One mutation of `data` (whose size fields are at `fields`), and its name for the failure
/// message.
fn mutate(rng: &mut Rng, data: &[u8], fields: &[usize]) -> (Vec<u8>, String) {
    let mut d = data.to_vec();
    let len = d.len();
    let name = match rng.below(9) {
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
        7 | 8 => {
            // A real size field: a record's length, a chunk's sizes.
            let p = fields[rng.below(fields.len())];
            let old = u64::from_le_bytes(d[p..p + 8].try_into().unwrap());
            let v = match rng.below(5) {
                0 => 0,
                1 => u64::MAX,
                2 => old.wrapping_add(1 + rng.below(16) as u64),
                3 => old.wrapping_sub(1 + rng.below(16) as u64),
                _ => rng.next() >> rng.below(64),
            };
            d[p..p + 8].copy_from_slice(&v.to_le_bytes());
            format!("size field at {p} set from {old} to {v}")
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
    let cases = env_or("QC_FUZZ_BIN_CASES", 200);
    // Not the library test's mutants: the two cover different cases.
    let seed = env_or("QC_FUZZ_SEED", 16) as u64 + 1;
    // The mutants, made up front from one generator: the same cases whatever the threads do.
    let mut rng = Rng(seed);
    let fields: Vec<Vec<usize>> = sources.iter().map(|(_, d)| size_fields(d)).collect();
    let mutants: Vec<(String, Vec<u8>, &serde_json::Value)> = (0..cases)
        .map(|i| {
            let (name, data) = &sources[i % sources.len()];
            let (mutant, how) = mutate(&mut rng, data, &fields[i % sources.len()]);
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

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// What the library reads of a recording, as `info`, `replay` and `analyze` read it: the
/// channels and their counts, every state, parameter set and road sample, the metadata, the time
/// bounds, the replay's inputs and the analysis' input. Errors as text.
#[derive(Debug, PartialEq)]
struct Read {
    /// The small parts, printed.
    text: String,
    states: Option<quarter_car::record::StateSeries>,
    sets: Option<Vec<quarter_car::record::Timed<quarter_car::msgs::SuspensionParams>>>,
    road: Option<Vec<quarter_car::record::Timed<quarter_car::msgs::RoadProfile>>>,
}

fn read_all(path: &Path) -> Result<Read, String> {
    use quarter_car::record::{optional, Recording};
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let rec = Recording::open(path).map_err(|x| e(&x))?;
    let channels = rec.channels();
    let metadata = rec.metadata().map_err(|x| e(&x))?;
    let bounds = rec.channel_time_bounds_ns().map_err(|x| e(&x))?;
    let states = optional(rec.states(None)).map_err(|x| e(&x))?;
    let sets = optional(rec.parameter_sets(None)).map_err(|x| e(&x))?;
    let road = optional(rec.road_samples(None)).map_err(|x| e(&x))?;
    // A recording `replay` cannot repeat (a chirp road) is refused the same way each time.
    let replay = quarter_car::replay::read(&rec, None, None)
        .map(|r| format!("{:?} {} {}", r.params, r.param_sets, r.description))
        .map_err(|x| e(&x).replace(&path.display().to_string(), "FILE"));
    let analysis = optional(quarter_car::analysis::gain::load(&rec, None)).map_err(|x| e(&x))?;
    Ok(Read {
        text: format!(
            "{channels:?}\n{metadata:?}\n{bounds:?}\n{replay:?}\n{}",
            analysis.is_some()
        ),
        states: states.map(|(_, s)| s),
        sets: sets.map(|(_, s)| s),
        road: road.map(|(_, r)| r),
    })
}

/// Runs `read_all` and `recover` on one file; what went wrong, if anything. `original` is what
/// `read_all` gives for the undamaged file.
fn check_in_process(file: &Path, original: &Read, out: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    match std::panic::catch_unwind(|| read_all(file)) {
        Err(_) => problems.push("reading panicked".to_string()),
        Ok(Ok(read)) if read != *original => {
            problems.push("the damaged file opens and reads as something else".to_string())
        }
        Ok(Err(e)) if e.trim().is_empty() => problems.push("an error without a message".into()),
        Ok(_) => {}
    }
    let _ = std::fs::remove_file(out);
    let recovered = std::panic::catch_unwind(|| {
        quarter_car::record::recover(file, out, quarter_car::record::Overwrite::Refuse)
    });
    match recovered {
        Err(_) => problems.push("recover panicked".to_string()),
        Ok(Ok(report)) => match quarter_car::record::Recording::open(out) {
            Ok(rec) => {
                let holds: std::collections::BTreeMap<String, u64> = rec
                    .channels()
                    .into_iter()
                    .filter(|c| c.message_count > 0)
                    .map(|c| (c.topic, c.message_count))
                    .collect();
                if holds != report.messages_per_topic {
                    problems.push(format!(
                        "recover said {:?}, its output holds {holds:?}",
                        report.messages_per_topic
                    ));
                }
                if let Err(e) = std::panic::catch_unwind(|| read_all(out))
                    .unwrap_or(Err("reading the output panicked".into()))
                {
                    problems.push(format!("recover's output does not read: {e}"));
                }
            }
            Err(e) => problems.push(format!("recover's output does not open: {e}")),
        },
        Ok(Err(e)) if e.to_string().trim().is_empty() => {
            problems.push("recover failed without a message".into())
        }
        Ok(Err(_)) => {}
    }
    problems
}

#[test]
fn thousands_of_mutants_through_the_library_never_crash_hang_or_lie() {
    let scratch = tempfile::tempdir().unwrap();
    let sources = recordings(scratch.path());
    let originals: Vec<Read> = sources
        .iter()
        .map(|(name, data)| {
            let path = scratch.path().join(format!("{name}.orig.mcap"));
            std::fs::write(&path, data).unwrap();
            read_all(&path).unwrap()
        })
        .collect();
    let fields: Vec<Vec<usize>> = sources.iter().map(|(_, d)| size_fields(d)).collect();
    let cases = env_or("QC_FUZZ_CASES", 4000);
    let mut rng = Rng(env_or("QC_FUZZ_SEED", 16) as u64);
    let mutants: Vec<(String, Vec<u8>, usize)> = (0..cases)
        .map(|i| {
            let k = i % sources.len();
            let (mutant, how) = mutate(&mut rng, &sources[k].1, &fields[k]);
            (format!("case {i}: {}, {how}", sources[k].0), mutant, k)
        })
        .collect();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
    let shared = std::sync::Arc::new((mutants, originals, AtomicUsize::new(0)));
    let (done_tx, done_rx) = std::sync::mpsc::channel::<Vec<String>>();
    // Each worker says which case it is on, so a hang names its input.
    let current: std::sync::Arc<Vec<AtomicUsize>> =
        std::sync::Arc::new((0..threads).map(|_| AtomicUsize::new(usize::MAX)).collect());
    let started = Instant::now();
    for t in 0..threads {
        let (shared, current, done_tx) = (shared.clone(), current.clone(), done_tx.clone());
        let dir = scratch.path().join(format!("lib{t}"));
        std::fs::create_dir(&dir).unwrap();
        std::thread::spawn(move || {
            let (mutants, originals, next) = &*shared;
            let mut problems = Vec::new();
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((what, data, k)) = mutants.get(i) else {
                    break;
                };
                current[t].store(i, Ordering::Relaxed);
                let file = dir.join("mutant.mcap");
                std::fs::write(&file, data).unwrap();
                let found = check_in_process(&file, &originals[*k], &dir.join("recovered.mcap"));
                if !found.is_empty() {
                    let keep = dir.join(format!("failing_{i}.mcap"));
                    std::fs::copy(&file, &keep).unwrap();
                    problems.push(format!("{what}: {found:?} (kept as {keep:?})"));
                }
            }
            let _ = done_tx.send(problems);
        });
    }
    drop(done_tx);
    let mut problems = Vec::new();
    for _ in 0..threads {
        // No case takes more than milliseconds; a worker silent this long is on a hang.
        match done_rx.recv_timeout(Duration::from_secs(120)) {
            Ok(p) => problems.extend(p),
            Err(_) => {
                let on: Vec<&str> = current
                    .iter()
                    .filter_map(|c| shared.0.get(c.load(Ordering::Relaxed)))
                    .map(|m| m.0.as_str())
                    .collect();
                let keep = scratch.keep();
                panic!("a hang: workers still on {on:?} after 120 s (files in {keep:?})");
            }
        }
    }
    eprintln!(
        "{cases} mutants through the library in {:.1} s on {threads} threads",
        started.elapsed().as_secs_f64()
    );
    if !problems.is_empty() {
        let keep = scratch.keep();
        panic!(
            "{} of {cases} mutants went wrong (files in {keep:?}):\n{}",
            problems.len(),
            problems.join("\n")
        );
    }
}

#[test]
fn what_is_not_a_recording_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let random = dir.path().join("random.mcap");
    let mut rng = Rng(7);
    let bytes: Vec<u8> = (0..100_000).map(|_| rng.next() as u8).collect();
    std::fs::write(&random, &bytes).unwrap();
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let magic_only = dir.path().join("magic.mcap");
    std::fs::write(&magic_only, b"\x89MCAP0\r\n").unwrap();
    let fifo = dir.path().join("fifo.mcap");
    let status = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(status.success());
    let folder = dir.path().join("folder.mcap");
    std::fs::create_dir(&folder).unwrap();
    let out = dir.path().join("out.mcap");
    let cases: [(&Path, &str); 6] = [
        (&random, "not an MCAP file"),
        (&empty, "the file is empty"),
        (&magic_only, "truncated"),
        (&fifo, "is a FIFO, not a regular file"),
        (&folder, "is a folder, not a regular file"),
        (Path::new("/dev/null"), "is a device, not a regular file"),
    ];
    for (file, why) in cases {
        let f = file.to_str().unwrap();
        let o = out.to_str().unwrap();
        for args in [
            vec!["info", f],
            vec!["info", "--json", f],
            vec!["replay", f],
            vec!["analyze", f],
            vec!["recover", f, o],
        ] {
            let started = Instant::now();
            // `run` fails on a hang (and a FIFO would block a reader that opens it).
            assert_eq!(run(&args), Ok(None), "{args:?} succeeded");
            let err = common::fails(&args);
            assert!(err.contains(why) && err.contains(f), "{args:?}: {err}");
            assert!(
                started.elapsed() < TIMEOUT,
                "{args:?} took {:?}",
                started.elapsed()
            );
            assert!(!out.exists(), "{args:?} wrote an output");
        }
    }
}

#[test]
fn the_error_names_the_first_bad_chunk_in_file_order_every_time() {
    let scratch = tempfile::tempdir().unwrap();
    let (_, data) = recordings(scratch.path()).swap_remove(0);
    // The chunks holding states (the first holds only the schemas and channels).
    let mut chunks = Vec::new();
    let mut at = 8;
    while at + 9 <= data.len() && data[at] != 0x0F {
        let len = u64::from_le_bytes(data[at + 1..at + 9].try_into().unwrap()) as usize;
        if data[at] == 0x06 && len > 4096 {
            chunks.push((at, len));
        }
        at += 9 + len;
    }
    assert!(
        chunks.len() >= 2,
        "two chunks of states to damage: {chunks:?}"
    );
    // Damage the last two: decoded in parallel, either could fail first.
    let mut bad = data.clone();
    for &(at, len) in &chunks[chunks.len() - 2..] {
        bad[at + len / 2..at + len / 2 + 64].fill(0);
    }
    let file = scratch.path().join("two_bad_chunks.mcap");
    std::fs::write(&file, &bad).unwrap();
    let first = chunks[chunks.len() - 2].0;
    let f = file.to_str().unwrap();
    for args in [vec!["info", f], vec!["analyze", f], vec!["replay", f]] {
        let errors: Vec<String> = (0..5).map(|_| common::fails(&args)).collect();
        assert!(
            errors.iter().all(|e| *e == errors[0]),
            "{args:?}: {errors:#?}"
        );
        assert!(
            errors[0].contains(&format!("at byte {first}")),
            "{args:?} names the first bad chunk, at byte {first}: {}",
            errors[0]
        );
    }
}
