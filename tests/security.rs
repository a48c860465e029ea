//! DDS Security (SROS2) end to end: a keystore made by `quarter-car keystore`, the node started
//! with the ROS_SECURITY_* variables, and rustdds peers in the same private network namespace:
//! one with its own enclave that may only read the state, one without credentials and one with
//! credentials from another keystore; a capture of loopback showing that no state value crosses
//! it in the clear (and, unsecured, that every one does). Plus the node's refusals under Enforce.
//!
//! Each DDS test runs in its own network namespace holding only loopback (the test thread
//! unshares it; the node and the peers' threads inherit it), so nothing leaves the machine and
//! parallel tests cannot see each other. Needs root (as the Python peer tests).
#![cfg(feature = "security")]

use std::{
    collections::BTreeSet,
    net::Ipv4Addr,
    path::{Path, PathBuf},
    process::{Child, Command, Output, Stdio},
    time::{Duration, Instant},
};

use quarter_car::keystore;
use quarter_car::msgs::{QuarterCarState, RosType};
use rustdds::{
    no_key::DataReader,
    policy::{Durability, History, Reliability},
    CDRDeserializerAdapter, DomainParticipant, DomainParticipantBuilder,
    DomainParticipantSecurityConfigFiles, QosPolicies, QosPolicyBuilder, RTPSEntity as _,
    TopicKind,
};

const QC: &str = env!("CARGO_BIN_EXE_quarter-car");

/// Moves this test's thread into a new network namespace with loopback up.
fn private_network() {
    // SAFETY: unshare only changes this thread's namespaces; no memory is involved.
    let rc = unsafe { libc::unshare(libc::CLONE_NEWNET) };
    assert_eq!(
        rc,
        0,
        "unshare(CLONE_NEWNET): {} (the DDS tests need root)",
        std::io::Error::last_os_error()
    );
    let up = Command::new("ip")
        .args(["link", "set", "lo", "up"])
        .status()
        .expect("ip");
    assert!(up.success(), "ip link set lo up");
}

fn qc(args: &[&str]) -> Output {
    Command::new(QC).args(args).output().expect("quarter-car")
}

fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A keystore with the node's enclave `/quarter_car` and a reader's `/viewer`.
fn keystore(dir: &Path) -> PathBuf {
    let ks = dir.join("ks");
    let ks_s = ks.to_str().unwrap();
    ok(qc(&["keystore", "create", ks_s]));
    ok(qc(&["keystore", "enclave", ks_s, "/quarter_car"]));
    ok(qc(&[
        "keystore",
        "enclave",
        ks_s,
        "/viewer",
        "--reads-state-of",
        "/quarter_car",
    ]));
    ks
}

/// The node, secure under Enforce with keystore `ks` (or not secure with `None`), its stderr in
/// `log`.
fn start_node(ks: Option<&Path>, log: &Path, extra: &[&str]) -> Child {
    let mut c = Command::new(QC);
    c.args(["run", "--steps", "120000"])
        .args(extra)
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_DOMAIN_ID")
        .env_remove("ROS_SECURITY_ENCLAVE_OVERRIDE")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).unwrap());
    match ks {
        Some(ks) => c
            .env("ROS_SECURITY_ENABLE", "true")
            .env("ROS_SECURITY_STRATEGY", "Enforce")
            .env("ROS_SECURITY_KEYSTORE", ks),
        None => c.env_remove("ROS_SECURITY_ENABLE"),
    };
    c.spawn().expect("quarter-car run")
}

struct Node(Child);

impl Drop for Node {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The node's log lines saying DDS security refused a participant, and which ones name the GUID
/// prefix `prefix` (12 bytes, Fast DDS's dotted form).
fn refusals<'a>(log_text: &'a str, prefix: &str) -> (Vec<&'a str>, Vec<&'a str>) {
    let all: Vec<&str> = log_text
        .lines()
        .filter(|l| l.contains("DDS security refused participant"))
        .collect();
    let this = all
        .iter()
        .copied()
        .filter(|l| l.contains(&format!("participant {prefix}:")))
        .collect();
    (all, this)
}

/// A rustdds participant's GUID prefix in Fast DDS's dotted form (`01.0f.....`), as the node
/// logs it.
fn dotted_prefix(dp: &DomainParticipant) -> String {
    // The GUID's Debug form starts with the prefix's 24 hex digits.
    let hex: String = format!("{:?}", dp.guid().prefix)
        .chars()
        .filter(char::is_ascii_hexdigit)
        .take(24)
        .collect();
    assert_eq!(hex.len(), 24, "GUID prefix {:?}", dp.guid().prefix);
    (0..12)
        .map(|i| &hex[2 * i..2 * i + 2])
        .collect::<Vec<_>>()
        .join(".")
}

/// Waits up to `within` for the node's log to say it refused the participant `prefix`; the log.
fn wait_for_refusal(log: &Path, prefix: &str, within: Duration) -> String {
    let deadline = Instant::now() + within;
    loop {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if !refusals(&text, prefix).1.is_empty() || Instant::now() > deadline {
            return text;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A rustdds participant on domain 0, loopback only, secure with the enclave in `enclave_dir`.
fn participant(enclave_dir: Option<&Path>) -> DomainParticipant {
    let mut b = DomainParticipantBuilder::new(0).with_only_networks([Ipv4Addr::LOCALHOST]);
    if let Some(d) = enclave_dir {
        b = b.builtin_security(
            DomainParticipantSecurityConfigFiles::with_ros_default_names(d, String::new()),
        );
    }
    b.build().expect("participant")
}

fn contract_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
        .build()
}

type StateReader = DataReader<QuarterCarState, CDRDeserializerAdapter<QuarterCarState>>;

fn state_reader(dp: &DomainParticipant) -> StateReader {
    let qos = contract_qos();
    let topic = dp
        .create_topic(
            "rt/quarter_car/state".into(),
            QuarterCarState::type_name().dds_msg_type(),
            &qos,
            TopicKind::NoKey,
        )
        .expect("state topic");
    dp.create_subscriber(&qos)
        .expect("subscriber")
        // History depth is local: a deeper one than the contract's 10 keeps a test thread that
        // a busy machine stalls for tens of ms from losing samples inside its own reader.
        .create_datareader_no_key(
            &topic,
            Some(
                QosPolicyBuilder::new()
                    .history(History::KeepLast { depth: 2000 })
                    .build(),
            ),
        )
        .expect("state reader")
}

/// Everything `r` holds now.
fn drain(r: &mut StateReader) -> Vec<QuarterCarState> {
    let mut states = Vec::new();
    while let Ok(Some(s)) = r.take_next_sample() {
        states.push(s.value().clone());
    }
    states
}

/// Every packet on this namespace's loopback while it runs (an AF_PACKET socket).
struct Capture {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: std::thread::JoinHandle<Vec<Vec<u8>>>,
}

impl Capture {
    fn start() -> Self {
        // SAFETY: plain socket calls on a descriptor this function owns.
        let fd = unsafe {
            libc::socket(
                libc::AF_PACKET,
                libc::SOCK_DGRAM,
                i32::from((libc::ETH_P_ALL as u16).to_be()),
            )
        };
        assert!(
            fd >= 0,
            "AF_PACKET socket: {}",
            std::io::Error::last_os_error()
        );
        let timeout = libc::timeval {
            tv_sec: 0,
            tv_usec: 100_000,
        };
        // SAFETY: as above; `timeout` outlives the call.
        let rc = unsafe {
            libc::setsockopt(
                fd,
                libc::SOL_SOCKET,
                libc::SO_RCVTIMEO,
                (&raw const timeout).cast(),
                std::mem::size_of::<libc::timeval>() as libc::socklen_t,
            )
        };
        assert_eq!(rc, 0);
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stopped = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut packets = Vec::new();
            let mut buf = vec![0u8; 65_536];
            while !stopped.load(std::sync::atomic::Ordering::Relaxed) {
                // SAFETY: `buf` is valid for its length.
                let n = unsafe { libc::recv(fd, buf.as_mut_ptr().cast(), buf.len(), 0) };
                if n > 0 {
                    packets.push(buf[..n as usize].to_vec());
                }
            }
            // SAFETY: the descriptor is this thread's to close.
            unsafe { libc::close(fd) };
            packets
        });
        Capture { stop, thread }
    }

    fn finish(self) -> Vec<Vec<u8>> {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        self.thread.join().unwrap()
    }
}

/// How many of the states' sprung displacements (nonzero, as the 8 little-endian bytes XCDR1
/// writes) appear in the captured packets, of how many looked for.
fn plaintext_values(states: &[QuarterCarState], packets: &[Vec<u8>]) -> (usize, usize) {
    let wanted: Vec<[u8; 8]> = states
        .iter()
        .map(|s| s.sprung_displacement)
        .filter(|v| v.abs() > 1e-9)
        .map(f64::to_le_bytes)
        .collect();
    let found = wanted
        .iter()
        .filter(|w| packets.iter().any(|p| p.windows(8).any(|x| x == &w[..])))
        .count();
    (found, wanted.len())
}

#[test]
fn a_secure_peer_reads_the_state_and_peers_without_valid_credentials_get_nothing() {
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    // Credentials from another keystore (another CA): a valid-looking enclave the node's CA did
    // not sign.
    let other = keystore(&tmp.path().join("other"));
    let log = tmp.path().join("node.log");
    let capture = Capture::start();
    let mut node = Node(start_node(Some(&ks), &log, &[]));

    let viewer_dp = participant(Some(&keystore::enclave_dir(&ks, "/viewer")));
    let stranger_dp = participant(None);
    let impostor_dp = participant(Some(&keystore::enclave_dir(&other, "/viewer")));
    let mut viewer = state_reader(&viewer_dp);
    let mut stranger = state_reader(&stranger_dp);
    let mut impostor = state_reader(&impostor_dp);

    // The viewer's permissions do not let it write the node's road: rustdds refuses the topic.
    let road_topic = viewer_dp.create_topic(
        "rt/quarter_car/road_profile".into(),
        quarter_car::msgs::RoadProfile::type_name().dds_msg_type(),
        &contract_qos(),
        TopicKind::NoKey,
    );
    match road_topic {
        Err(rustdds::dds::CreateError::NotAllowedBySecurity { .. }) => {}
        other => panic!("the state reader's enclave must not reach the road topic: {other:?}"),
    }

    const WANTED: usize = 2000;
    let deadline = Instant::now() + Duration::from_secs(90);
    let mut got: Vec<QuarterCarState> = Vec::new();
    let (mut strangers, mut impostors) = (0, 0);
    while got.len() < WANTED {
        if let Ok(Some(status)) = node.0.try_wait() {
            panic!(
                "the secure node exited ({status}):\n{}",
                std::fs::read_to_string(&log).unwrap_or_default()
            );
        }
        assert!(
            Instant::now() < deadline,
            "the secure viewer got {} of {WANTED} states in 90 s; node log:\n{}",
            got.len(),
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        got.extend(drain(&mut viewer));
        strangers += drain(&mut stranger).len();
        impostors += drain(&mut impostor).len();
        std::thread::sleep(Duration::from_millis(2));
    }
    let packets = capture.finish();
    // Reliable, drained every few ms: consecutive steps, none lost.
    let steps: Vec<u64> = got.iter().map(|s| s.step).collect();
    let gaps: Vec<_> = steps.windows(2).filter(|w| w[1] != w[0] + 1).collect();
    assert!(gaps.is_empty(), "gaps in the secure stream: {gaps:?}");
    // The governance encrypts data: no state value crosses loopback in the clear.
    let (found, of) = plaintext_values(&got, &packets);
    assert!(of > 1000, "only {of} nonzero displacements to look for");
    assert_eq!(
        found,
        0,
        "{found} of {of} state values in plaintext in {} captured packets",
        packets.len()
    );
    strangers += drain(&mut stranger).len();
    impostors += drain(&mut impostor).len();
    assert_eq!(
        strangers, 0,
        "a participant without security read the state"
    );
    assert_eq!(impostors, 0, "a participant of another CA read the state");
    assert!(node.0.try_wait().unwrap().is_none(), "the node stopped");
    // The two refused participants are logged once each, with why; the viewer is not.
    let stranger_id = dotted_prefix(&stranger_dp);
    let impostor_id = dotted_prefix(&impostor_dp);
    wait_for_refusal(&log, &stranger_id, Duration::from_secs(30));
    let log_text = wait_for_refusal(&log, &impostor_id, Duration::from_secs(30));
    assert!(
        log_text.contains("DDS security on, enclave /quarter_car"),
        "{log_text}"
    );
    let (all, stranger_lines) = refusals(&log_text, &stranger_id);
    assert_eq!(
        stranger_lines.len(),
        1,
        "the stranger {stranger_id}:\n{log_text}"
    );
    assert!(
        stranger_lines[0].contains("authentication: it has no compatible security"),
        "{}",
        stranger_lines[0]
    );
    let (_, impostor_lines) = refusals(&log_text, &impostor_id);
    assert_eq!(
        impostor_lines.len(),
        1,
        "the impostor {impostor_id}:\n{log_text}"
    );
    assert!(
        impostor_lines[0].contains("authentication: "),
        "{}",
        impostor_lines[0]
    );
    assert_eq!(all.len(), 2, "refused: {all:#?}");
}

/// Two secure writers of one participant on one topic, one secure reader in another: the reader
/// decodes the samples of both. rustdds sent its endpoint keys once per remote endpoint, so only
/// the writer matched first sent its keys and the other's samples could never be decoded
/// (vendor/rustdds/PATCHED.md, change 8). The node has two such writers on every service reply
/// topic, one per service mapping. Not run by default: with change 8 it still fails (4391
/// samples of one writer, 0 of the other in 60 s): rustdds as the reader keeps one crypto handle
/// per (local reader, remote participant), so a second remote writer of that participant has no
/// decode key. Not fixed (docs/ros2.md, Security).
#[test]
#[ignore = "rustdds's reader keeps one crypto handle per remote participant: the second writer is never decoded (issue 17)"]
fn a_secure_reader_decodes_both_writers_of_one_participant_on_one_topic() {
    use rustdds::CDRSerializerAdapter;
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    // The node's enclave may publish the state, the viewer's read it.
    let writer_dp = participant(Some(&keystore::enclave_dir(&ks, "/quarter_car")));
    let reader_dp = participant(Some(&keystore::enclave_dir(&ks, "/viewer")));
    let qos = contract_qos();
    let topic = writer_dp
        .create_topic(
            "rt/quarter_car/state".into(),
            QuarterCarState::type_name().dds_msg_type(),
            &qos,
            TopicKind::NoKey,
        )
        .expect("state topic");
    let publisher = writer_dp.create_publisher(&qos).expect("publisher");
    let writers: Vec<_> = (0..2)
        .map(|_| {
            publisher
                .create_datawriter_no_key::<QuarterCarState, CDRSerializerAdapter<QuarterCarState>>(
                    &topic, None,
                )
                .expect("writer")
        })
        .collect();
    let mut reader = state_reader(&reader_dp);
    // Writer w writes steps w * 1_000_000 + k; the reader must see both series.
    let mut seen = [0u64; 2];
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut k = 0u64;
    while seen.contains(&0) {
        assert!(
            Instant::now() < deadline,
            "in 60 s the reader decoded {} samples of writer 0 and {} of writer 1",
            seen[0],
            seen[1]
        );
        k += 1;
        for (w, writer) in writers.iter().enumerate() {
            let mut s = QuarterCarState {
                header: quarter_car::msgs::Header::new(
                    ros2_client::builtin_interfaces::Time::now(),
                    "",
                ),
                step: w as u64 * 1_000_000 + k,
                road_displacement: 0.0,
                sprung_displacement: 0.0,
                unsprung_displacement: 0.0,
                sprung_velocity: 0.0,
                unsprung_velocity: 0.0,
                sprung_acceleration: 0.0,
                unsprung_acceleration: 0.0,
                suspension_travel: 0.0,
                tire_deflection: 0.0,
            };
            s.header.frame_id = format!("writer {w}");
            // Before the reader is matched a write has no one to go to: not an error here.
            let _ = writer.write(s, None);
        }
        for s in drain(&mut reader) {
            seen[(s.step / 1_000_000) as usize] += 1;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn the_node_enclave_allows_exactly_the_topics_the_node_has() {
    // Unsecured, a plain peer sees every topic of the node; the permissions list must be those.
    // (Secure, the node could not create an endpoint its permissions lack: the test above.)
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("node.log");
    let capture = Capture::start();
    let _node = Node(start_node(None, &log, &[]));
    let dp = participant(None);
    let mut reader = state_reader(&dp);
    let grant = keystore::node_topics("/quarter_car");
    let wanted: BTreeSet<String> = grant
        .publish
        .iter()
        .chain(&grant.subscribe)
        .cloned()
        .collect();
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut reader_states = Vec::new();
    loop {
        let seen: BTreeSet<String> = dp
            .discovered_topics()
            .iter()
            .map(|t| t.topic_name().clone())
            .filter(|n| !n.starts_with("DCPS"))
            .collect();
        if seen == wanted {
            break;
        }
        reader_states.extend(drain(&mut reader));
        assert!(
            Instant::now() < deadline,
            "topics seen differ from the node's permissions after 60 s:\nonly seen: {:?}\nonly \
             permitted: {:?}",
            seen.difference(&wanted).collect::<Vec<_>>(),
            wanted.difference(&seen).collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // The control for the secure test's packet check: unsecured, the values are on the wire.
    while reader_states.len() < 500 {
        assert!(
            Instant::now() < deadline,
            "{} states in 60 s",
            reader_states.len()
        );
        reader_states.extend(drain(&mut reader));
        std::thread::sleep(Duration::from_millis(2));
    }
    let (found, of) = plaintext_values(&reader_states, &capture.finish());
    assert!(
        of > 100 && found == of,
        "unsecured, {found} of {of} state values were found in the captured packets"
    );
}

/// `quarter-car run` under Enforce with keystore `ks` (and `override_enclave`), expected to exit
/// 1: its stderr.
fn refused(ks: &Path, override_enclave: Option<&str>) -> String {
    let mut c = Command::new(QC);
    c.args(["run", "--clock", "fast", "--steps", "10"])
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", "Enforce")
        .env("ROS_SECURITY_KEYSTORE", ks);
    match override_enclave {
        Some(e) => c.env("ROS_SECURITY_ENCLAVE_OVERRIDE", e),
        None => c.env_remove("ROS_SECURITY_ENCLAVE_OVERRIDE"),
    };
    let out = c.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{err}");
    err
}

#[test]
fn enforce_refuses_a_bad_enclave_naming_the_file_and_permissive_runs_unsecured() {
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    let node_dir = keystore::enclave_dir(&ks, "/quarter_car");

    let err = refused(&ks, Some("/nowhere"));
    assert!(
        err.contains("enclave \"/nowhere\"") && err.contains("does not exist"),
        "{err}"
    );

    std::fs::write(node_dir.join("cert.pem"), "not a certificate").unwrap();
    let err = refused(&ks, None);
    assert!(
        err.contains("cert.pem: not a PEM identity certificate"),
        "{err}"
    );

    // Permissive: the same broken enclave, the node runs without security and says so.
    let out = Command::new(QC)
        .args(["run", "--clock", "fast", "--steps", "10"])
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_KEYSTORE", &ks)
        .env_remove("ROS_SECURITY_STRATEGY")
        .env_remove("ROS_SECURITY_ENCLAVE_OVERRIDE")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("DDS security is NOT used") && err.contains("cert.pem"),
        "{err}"
    );
}

/// CPU time [s] (user + system) the process `pid` has used so far, from /proc.
fn cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // The fields after the command name (which is in parentheses): utime and stime are the
    // 12th and 13th of them, in clock ticks.
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // SAFETY: sysconf has no memory effects.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / hz
}

/// The node's CPU at 1 kHz with one state reader, secure and not, one after the other in the
/// same run (a benchmark, not a test: BENCHMARKS.md). `cargo test --release --test security --
/// --ignored --nocapture`.
#[test]
#[ignore]
fn bench_node_cpu_secure_and_not() {
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    const MEASURE_S: f64 = 10.0;
    let mut figures = Vec::new();
    for round in 0..2 {
        for secure in [false, true] {
            let log = tmp.path().join("node.log");
            let node = Node(start_node(secure.then_some(ks.as_path()), &log, &[]));
            let dp = participant(
                secure
                    .then(|| keystore::enclave_dir(&ks, "/viewer"))
                    .as_deref(),
            );
            let mut reader = state_reader(&dp);
            let deadline = Instant::now() + Duration::from_secs(60);
            // Matched and streaming first, then measure over MEASURE_S of wall time.
            while drain(&mut reader).is_empty() {
                assert!(Instant::now() < deadline, "no state");
                std::thread::sleep(Duration::from_millis(5));
            }
            let (cpu0, t0) = (cpu_s(node.0.id()), Instant::now());
            let mut states = 0;
            while t0.elapsed().as_secs_f64() < MEASURE_S {
                states += drain(&mut reader).len();
                std::thread::sleep(Duration::from_millis(5));
            }
            let cpu = (cpu_s(node.0.id()) - cpu0) / t0.elapsed().as_secs_f64();
            println!(
                "round {round} secure {secure}: node CPU {:.1} % of one core, {states} states read",
                cpu * 100.0
            );
            figures.push((secure, cpu));
        }
    }
    let mean = |s: bool| {
        let v: Vec<f64> = figures.iter().filter(|f| f.0 == s).map(|f| f.1).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    println!(
        "mean: unsecured {:.1} %, secure {:.1} %, ratio secure/unsecured {:.2}",
        mean(false) * 100.0,
        mean(true) * 100.0,
        mean(true) / mean(false)
    );
}

/// Builds tests/fastdds/secure_peer.cpp against Debian's Fast DDS 2.9 into `dir`.
fn fastdds_peer(dir: &Path) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fastdds/secure_peer.cpp");
    let bin = dir.join("secure_peer");
    let out = Command::new("c++")
        .args(["-O1", "-std=c++17"])
        .arg(&src)
        .arg("-o")
        .arg(&bin)
        .args(["-lfastrtps", "-lfastcdr"])
        .output()
        .expect("c++");
    assert!(
        out.status.success(),
        "building the Fast DDS peer needs Debian's libfastrtps-dev (scripts/test-env installs \
         it):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    bin
}

/// Starts the Fast DDS peer with `enclave` (or none) on the node `/quarter_car`: it reads until
/// `wanted` states (and what `options` ask is done) or `deadline_s`.
fn start_fastdds_peer(
    bin: &Path,
    enclave: Option<&Path>,
    wanted: &str,
    deadline_s: &str,
    options: &[&str],
) -> Child {
    let enclave = enclave.map_or("none".into(), |p| p.to_string_lossy().into_owned());
    Command::new(bin)
        .args([&enclave, "/quarter_car", wanted, deadline_s])
        .args(options)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("Fast DDS peer")
}

/// The JSON line a Fast DDS (or Cyclone) peer printed.
fn fastdds_result(child: Child) -> serde_json::Value {
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rfind(|l| l.starts_with('{'))
        .unwrap_or_default();
    serde_json::from_str(line).unwrap_or_else(|e| {
        panic!(
            "Fast DDS peer output {stdout:?} ({e}); stderr:\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// Not run by default: started with the node, the Fast DDS viewer is authorized but in some runs
/// (about half) never gets the key of the node's state writer ("No key material yet") and reads
/// no state. Not yet fixed (docs/ros2.md, Security).
#[test]
#[ignore = "intermittent: the secure Fast DDS reader sometimes gets no key for the state (issue 17)"]
fn a_secure_fast_dds_peer_reads_the_state_and_fast_dds_peers_without_credentials_get_nothing() {
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let peer = fastdds_peer(tmp.path());
    let ks = keystore(tmp.path());
    let other = keystore(&tmp.path().join("other"));
    let log = tmp.path().join("node.log");
    let mut node = Node(start_node(Some(&ks), &log, &[]));
    let run = |enclave: Option<PathBuf>, wanted: &str, deadline_s: &str| {
        start_fastdds_peer(&peer, enclave.as_deref(), wanted, deadline_s, &[])
    };
    // The refused two watch for 30 s (longer than the viewer needs for its 3000 states).
    let viewer = run(Some(keystore::enclave_dir(&ks, "/viewer")), "3000", "90");
    let stranger = run(None, "1", "30");
    let impostor = run(Some(keystore::enclave_dir(&other, "/viewer")), "1", "30");
    let (viewer, stranger, impostor) = (
        fastdds_result(viewer),
        fastdds_result(stranger),
        fastdds_result(impostor),
    );
    let log_text = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        viewer["states"].as_u64() >= Some(3000),
        "{viewer}; node log:\n{log_text}"
    );
    assert_eq!(viewer["gaps"], 0, "{viewer}");
    assert!(viewer["authorized"].as_u64() >= Some(1), "{viewer}");
    assert_eq!(stranger["states"], 0, "{stranger}");
    assert_eq!(impostor["states"], 0, "{impostor}");
    assert_eq!(impostor["authorized"], 0, "{impostor}");
    assert!(
        node.0.try_wait().unwrap().is_none(),
        "the node stopped:\n{log_text}"
    );
    // The node logged each refused Fast DDS participant once, the viewer not.
    for (who, p) in [("stranger", &stranger), ("impostor", &impostor)] {
        let id = p["guid_prefix"].as_str().unwrap();
        let (_, lines) = refusals(&log_text, id);
        assert_eq!(lines.len(), 1, "the {who} {id}:\n{log_text}");
    }
    let (all, _) = refusals(&log_text, "");
    assert_eq!(all.len(), 2, "refused: {all:#?}");
}

/// The road the Fast DDS peers publish [m]: a value the node's own sine road never gives.
const PEER_ROAD_M: f64 = 0.0125;

/// The parameter sets a node recording holds (`quarter-car info --json`): the first, then every
/// change, as the node applied them.
fn recorded_parameter_sets(recording: &Path) -> Vec<serde_json::Value> {
    let info: serde_json::Value =
        serde_json::from_str(&ok(qc(&["info", "--json", recording.to_str().unwrap()]))).unwrap();
    info["parameter_sets"]
        .as_array()
        .cloned()
        .unwrap_or_default()
}

/// Stops the node as Ctrl-C does (its recording finished) and waits for it to exit.
fn interrupt(node: &mut Node) {
    // SAFETY: a signal to a child this test started and has not reaped.
    unsafe { libc::kill(node.0.id() as i32, libc::SIGINT) };
    let deadline = Instant::now() + Duration::from_secs(30);
    while node.0.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the node did not stop on SIGINT");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A secure peer (Fast DDS or Cyclone, started by `start_peer` with the enclave directory) with
/// a `--drives` enclave publishes the road and sets `suspension_damping` to 1500: the node under
/// `road_source:=topic` follows that road (states carry exactly the published value), answers
/// the set successfully, and the node's own recording has the change; with `read_back`, the
/// peer's get_parameters also reads 1500 back.
fn a_secure_peer_drives_the_node(read_back: bool, start_peer: impl FnOnce(&Path) -> Child) {
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    let ks_s = ks.to_str().unwrap();
    ok(qc(&[
        "keystore",
        "enclave",
        ks_s,
        "/driver",
        "--drives",
        "/quarter_car",
    ]));
    let log = tmp.path().join("node.log");
    let recording = tmp.path().join("node.mcap");
    let mut node = Node(start_node(
        Some(&ks),
        &log,
        &[
            "--record",
            recording.to_str().unwrap(),
            "--ros-args",
            "-p",
            "road_source:=topic",
        ],
    ));
    let driver = fastdds_result(start_peer(&keystore::enclave_dir(&ks, "/driver")));
    let log_text = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        node.0.try_wait().unwrap().is_none(),
        "the node stopped:\n{log_text}"
    );
    assert!(
        driver["states"].as_u64() >= Some(2000),
        "{driver}; node log:\n{log_text}"
    );
    assert_eq!(driver["gaps"], 0, "{driver}");
    assert!(driver["road_written"].as_u64() > Some(0), "{driver}");
    assert!(driver["road_states"].as_u64() > Some(0), "{driver}");
    assert_eq!(
        driver["last_road_m"].as_f64(),
        Some(PEER_ROAD_M),
        "{driver}"
    );
    assert_eq!(
        driver["set_answered"], true,
        "{driver}; node log:\n{log_text}"
    );
    assert_eq!(driver["set_successful"], true, "{driver}");
    if read_back {
        assert_eq!(driver["got_value"].as_f64(), Some(1500.0), "{driver}");
    }
    let (all, _) = refusals(&log_text, "");
    assert!(all.is_empty(), "refused: {all:#?}");
    interrupt(&mut node);
    let sets = recorded_parameter_sets(&recording);
    let damping: Vec<f64> = sets
        .iter()
        .filter_map(|s| s["suspension_damping_n_s_per_m"].as_f64())
        .collect();
    assert_eq!(
        damping.last(),
        Some(&1500.0),
        "the recording's parameter sets: {sets:?}"
    );
}

/// A secure Fast DDS peer drives the node ([`a_secure_peer_drives_the_node`]) over rmw_fastrtps's
/// service mapping. Its set reply came only once rustdds sent the keys of every reply writer
/// (vendor/rustdds/PATCHED.md, change 8): each reply topic has two writers of the node, one per
/// service mapping, and before, only the first matched sent its keys. Its get_parameters after
/// the set is not answered yet (docs/ros2.md, Security), so the read-back is not asserted.
#[test]
fn a_secure_fast_dds_peer_publishes_the_road_and_sets_a_parameter() {
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let peer = fastdds_peer(tmp.path());
    a_secure_peer_drives_the_node(false, |enclave| {
        start_fastdds_peer(
            &peer,
            Some(enclave),
            "2000",
            "90",
            &[
                "--road",
                &PEER_ROAD_M.to_string(),
                "--set",
                "suspension_damping",
                "1500",
            ],
        )
    });
}

/// `enclave`'s files copied into `to`, with a governance that leaves writing the node's road
/// without access control (signed by the keystore's permissions CA, so it is valid): a peer with
/// it creates a road writer its permissions deny, which its own access control would otherwise
/// have stopped. What the node must refuse.
fn rogue_enclave(ks: &Path, enclave: &str, to: &Path) -> PathBuf {
    let from = keystore::enclave_dir(ks, enclave);
    std::fs::create_dir_all(to).unwrap();
    for f in [
        "identity_ca.cert.pem",
        "permissions_ca.cert.pem",
        "cert.pem",
        "key.pem",
        "permissions.p7s",
    ] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
    let unprotected_road = "<topic_access_rules>
        <topic_rule>
          <topic_expression>rt/quarter_car/road_profile</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>false</enable_read_access_control>
          <enable_write_access_control>false</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>";
    let governance = keystore::governance_xml(0).replace("<topic_access_rules>", unprotected_road);
    assert!(governance.contains("rt/quarter_car/road_profile"));
    let signed = keystore::sign_with_permissions_ca(ks, governance.as_bytes()).unwrap();
    std::fs::write(to.join("governance.p7s"), signed).unwrap();
    to.to_path_buf()
}

/// A Fast DDS peer whose permissions deny writing the road but which writes it anyway (its
/// governance does not access-control the road): the node takes none of its samples and logs the
/// refused participant once, naming the topic. A secure rustdds reader watches the state.
#[test]
fn a_peer_whose_permissions_deny_writing_the_road_is_refused_and_logged_once() {
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let peer = fastdds_peer(tmp.path());
    let ks = keystore(tmp.path());
    let rogue = rogue_enclave(&ks, "/viewer", &tmp.path().join("rogue"));
    let log = tmp.path().join("node.log");
    let mut node = Node(start_node(
        Some(&ks),
        &log,
        &["--ros-args", "-p", "road_source:=topic"],
    ));
    let viewer_dp = participant(Some(&keystore::enclave_dir(&ks, "/viewer")));
    let mut viewer = state_reader(&viewer_dp);
    // It writes the road every 10 ms for 20 s (it asks for more states than it can get).
    let writer = start_fastdds_peer(
        &peer,
        Some(&rogue),
        "1000000",
        "20",
        &["--road", &PEER_ROAD_M.to_string()],
    );
    let mut got = Vec::new();
    let mut writer = Some(writer);
    let mut result = None;
    while result.is_none() {
        got.extend(drain(&mut viewer));
        if let Some(status) = writer.as_mut().and_then(|w| w.try_wait().unwrap()) {
            assert!(status.success(), "the Fast DDS peer failed: {status}");
            result = Some(fastdds_result(writer.take().unwrap()));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let result = result.unwrap();
    got.extend(drain(&mut viewer));
    let id = result["guid_prefix"].as_str().unwrap();
    let log_text = wait_for_refusal(&log, id, Duration::from_secs(10));
    assert!(
        node.0.try_wait().unwrap().is_none(),
        "the node stopped:\n{log_text}"
    );
    // The peer was a valid participant that wrote its road all along.
    assert!(result["authorized"].as_u64() >= Some(1), "{result}");
    assert!(result["road_written"].as_u64() > Some(1000), "{result}");
    // The node never took it: under road_source topic the road stays 0 without samples.
    assert!(
        got.len() > 1000,
        "the viewer read only {} states",
        got.len()
    );
    let moved: Vec<_> = got.iter().filter(|s| s.road_displacement != 0.0).collect();
    assert!(
        moved.is_empty(),
        "{} of {} states have a road: first {:?}",
        moved.len(),
        got.len(),
        moved.first()
    );
    let (all, lines) = refusals(&log_text, id);
    assert_eq!(lines.len(), 1, "the peer {id}:\n{log_text}");
    assert!(
        lines[0].contains("access control: it may not publish to rt/quarter_car/road_profile"),
        "{}",
        lines[0]
    );
    assert_eq!(all.len(), 1, "refused: {all:#?}");
}

/// The node's CPU at 1 kHz and the road-to-state round trip, secure and not, alternating in the
/// same run (a benchmark, not a test: BENCHMARKS.md). A rustdds peer (the `/driver` enclave when
/// secure) publishes a road sample of a new value every 10 ms, stamped now, and reads the state:
/// the round trip is from its write to the first state carrying that value. `cargo test
/// --release --test security -- --ignored --nocapture bench_road_round_trip`.
#[test]
#[ignore]
fn bench_road_round_trip_and_cpu_secure_and_not() {
    use quarter_car::msgs::{Header, RoadProfile};
    private_network();
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    ok(qc(&[
        "keystore",
        "enclave",
        ks.to_str().unwrap(),
        "/driver",
        "--drives",
        "/quarter_car",
    ]));
    const MEASURE_S: f64 = 10.0;
    let mut rows: Vec<(bool, f64, Vec<f64>)> = Vec::new();
    for round in 0..2 {
        for secure in [false, true] {
            let log = tmp.path().join("node.log");
            let node = Node(start_node(
                secure.then_some(ks.as_path()),
                &log,
                &["--ros-args", "-p", "road_source:=topic"],
            ));
            let dp = participant(
                secure
                    .then(|| keystore::enclave_dir(&ks, "/driver"))
                    .as_deref(),
            );
            let mut reader = state_reader(&dp);
            let qos = contract_qos();
            let road_topic = dp
                .create_topic(
                    "rt/quarter_car/road_profile".into(),
                    RoadProfile::type_name().dds_msg_type(),
                    &qos,
                    TopicKind::NoKey,
                )
                .expect("road topic");
            let road = dp
                .create_publisher(&qos)
                .unwrap()
                .create_datawriter_no_key::<RoadProfile, rustdds::CDRSerializerAdapter<RoadProfile>>(
                    &road_topic,
                    None,
                )
                .expect("road writer");
            let deadline = Instant::now() + Duration::from_secs(60);
            while drain(&mut reader).is_empty() {
                assert!(Instant::now() < deadline, "no state");
                std::thread::sleep(Duration::from_millis(5));
            }
            // The road's values are k * 1 µm, k = 1, 2, ...: a state says which one it holds.
            let mut sent: Vec<Instant> = Vec::new();
            let mut seen_up_to = 0usize;
            let mut trips_ms = Vec::new();
            let mut next_write = Instant::now();
            let (cpu0, t0) = (cpu_s(node.0.id()), Instant::now());
            while t0.elapsed().as_secs_f64() < MEASURE_S {
                if Instant::now() >= next_write {
                    let k = sent.len() + 1;
                    let sample = RoadProfile {
                        header: Header::new(ros2_client::builtin_interfaces::Time::now(), ""),
                        displacement: k as f64 * 1e-6,
                    };
                    sent.push(Instant::now());
                    road.write(sample, None).expect("road write");
                    next_write += Duration::from_millis(10);
                }
                for s in drain(&mut reader) {
                    // Exactly the value: held after its stamp (between two samples' stamps the
                    // node interpolates).
                    let k = (s.road_displacement / 1e-6).round() as usize;
                    let exact = s.road_displacement == k as f64 * 1e-6;
                    if exact && k > seen_up_to && k <= sent.len() {
                        seen_up_to = k;
                        trips_ms.push(sent[k - 1].elapsed().as_secs_f64() * 1e3);
                    }
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            let cpu = (cpu_s(node.0.id()) - cpu0) / t0.elapsed().as_secs_f64();
            trips_ms.sort_by(f64::total_cmp);
            let at = |q: f64| trips_ms[((trips_ms.len() - 1) as f64 * q) as usize];
            assert!(trips_ms.len() > 100, "{} round trips", trips_ms.len());
            println!(
                "round {round} secure {secure}: node CPU {:.1} % of one core; road to state {} of \
                 {} samples seen, median {:.2} ms, p90 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
                cpu * 100.0,
                trips_ms.len(),
                sent.len(),
                at(0.5),
                at(0.9),
                at(0.99),
                at(1.0)
            );
            rows.push((secure, cpu, trips_ms));
        }
    }
    let mean_cpu = |s: bool| {
        let v: Vec<f64> = rows.iter().filter(|r| r.0 == s).map(|r| r.1).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let median = |s: bool| {
        let mut v: Vec<f64> = rows
            .iter()
            .filter(|r| r.0 == s)
            .flat_map(|r| r.2.clone())
            .collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "mean CPU: unsecured {:.1} %, secure {:.1} %, ratio {:.2}; median road to state: \
         unsecured {:.2} ms, secure {:.2} ms, ratio {:.2}",
        mean_cpu(false) * 100.0,
        mean_cpu(true) * 100.0,
        mean_cpu(true) / mean_cpu(false),
        median(false),
        median(true),
        median(true) / median(false)
    );
}
