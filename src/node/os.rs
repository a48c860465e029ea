//! The operating-system side of the node: SIGINT/SIGTERM/SIGHUP, real-time scheduling, locked memory,
//! a pinned core, timer slack, and the check that a loopback-only node listens on loopback only.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP_SIGNAL: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP_SIGNAL.store(true, Ordering::SeqCst);
}

/// Installs handlers for SIGINT, SIGTERM and SIGHUP (the terminal closed) that only set a flag
/// (see [`stop_requested`]): each stops the node the same way, its recording finished. Without
/// `SA_RESTART`, so a blocking poll returns at once.
pub fn install_signal_handlers() -> std::io::Result<()> {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction with a handler that only stores to an atomic
        // (async-signal-safe).
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = 0;
            if libc::sigaction(sig, &sa, std::ptr::null_mut()) != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
    }
    Ok(())
}

/// Whether SIGINT, SIGTERM or SIGHUP arrived.
pub fn stop_requested() -> bool {
    STOP_SIGNAL.load(Ordering::SeqCst)
}

/// Stops the node as a signal would (`run --cars`: a car that fails stops the others).
pub fn request_stop() {
    STOP_SIGNAL.store(true, Ordering::SeqCst);
}

/// Lowers the calling thread's priority by `nice` steps (Linux: per thread; always allowed).
/// The ROS and recorder threads do this so that, on a busy machine, the loop thread wins the
/// CPU without any privilege.
pub fn nice_this_thread(nice: i32) -> bool {
    // SAFETY: plain syscalls; gettid names the calling thread.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        let now = libc::getpriority(libc::PRIO_PROCESS, tid);
        libc::setpriority(libc::PRIO_PROCESS, tid, (now + nice).min(19)) == 0
    }
}

/// What the loop thread asks for before its first step: SCHED_FIFO and locked memory
/// (`--realtime`), or only the pinning (`--cpu`) and a tight timer slack; says what it got.
pub fn prepare_loop_thread(realtime: bool, priority: i32, cpu: Option<usize>) -> RealtimeOutcome {
    if realtime {
        return make_realtime(priority, cpu);
    }
    let mut o = RealtimeOutcome::default();
    if let Some(core) = cpu {
        match pin_to_core(core) {
            Ok(()) => o.granted.push(format!("pinned to CPU {core}")),
            Err(e) => o
                .refused
                .push(format!("pinning to CPU {core} refused: {e}")),
        }
    }
    if tight_timer_slack() {
        o.granted.push("timer slack 1 ns".into());
    }
    o
}

/// Sets the calling thread's timer slack to 1 ns (the default 50 us delays every wake-up).
pub fn tight_timer_slack() -> bool {
    // SAFETY: plain prctl call.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) == 0 }
}

/// What `--realtime` asked for and got, one line each.
#[derive(Debug, Clone, Default)]
pub struct RealtimeOutcome {
    /// Lines saying what was granted.
    pub granted: Vec<String>,
    /// Lines saying what was refused, and why.
    pub refused: Vec<String>,
}

/// Asks for SCHED_FIFO at `priority`, locked memory and (optionally) a pinned core for the
/// calling thread. Each refusal is reported, none is fatal.
pub fn make_realtime(priority: i32, cpu: Option<usize>) -> RealtimeOutcome {
    let mut out = RealtimeOutcome::default();
    // SAFETY: plain libc calls with valid arguments.
    unsafe {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 {
            out.granted.push(format!("SCHED_FIFO priority {priority}"));
        } else {
            out.refused.push(format!(
                "SCHED_FIFO priority {priority} refused: {} (needs root or CAP_SYS_NICE, and an RLIMIT_RTPRIO of at least {priority}; in a container, --cap-add SYS_NICE; cgroup v2 may also need cpu.rt_runtime_us)",
                std::io::Error::last_os_error()
            ));
        }
        if libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 {
            out.granted.push("memory locked (mlockall)".into());
        } else {
            out.refused.push(format!(
                "mlockall refused: {} (needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK, ulimit -l)",
                std::io::Error::last_os_error()
            ));
        }
    }
    if let Some(core) = cpu {
        match pin_to_core(core) {
            Ok(()) => out.granted.push(format!("pinned to CPU {core}")),
            Err(e) => out
                .refused
                .push(format!("pinning to CPU {core} refused: {e}")),
        }
    }
    if tight_timer_slack() {
        out.granted.push("timer slack 1 ns".into());
    }
    out
}

/// Pins the calling thread to one core.
pub fn pin_to_core(core: usize) -> std::io::Result<()> {
    // SAFETY: a zeroed cpu_set_t with one bit set, for the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        if core >= libc::CPU_SETSIZE as usize {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "no such CPU",
            ));
        }
        libc::CPU_SET(core, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// What [`confine_udp_to_loopback`] found and did.
#[derive(Debug, Clone, Default)]
pub struct Confinement {
    /// UDP sockets bound to a loopback address already.
    pub loopback_bound: usize,
    /// Wildcard-bound UDP sockets now (or already) tied to `lo` with SO_BINDTODEVICE.
    pub tied_to_lo: usize,
    /// Sockets that could not be confined, with the reason ("addr:port: error").
    pub failed: Vec<String>,
}

fn fds() -> Vec<i32> {
    std::fs::read_dir("/proc/self/fd")
        .map(|d| {
            d.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
                .collect()
        })
        .unwrap_or_default()
}

/// The local address of a UDP socket `fd` (None when `fd` is not a UDP socket).
fn udp_local_addr(fd: i32) -> Option<std::net::SocketAddr> {
    // SAFETY: getsockopt/getsockname with buffers of the sizes passed.
    unsafe {
        let mut ty: libc::c_int = 0;
        let mut len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
        if libc::getsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_TYPE,
            &mut ty as *mut _ as *mut libc::c_void,
            &mut len,
        ) != 0
            || ty != libc::SOCK_DGRAM
        {
            return None;
        }
        let mut ss: libc::sockaddr_storage = std::mem::zeroed();
        let mut len = std::mem::size_of::<libc::sockaddr_storage>() as libc::socklen_t;
        if libc::getsockname(fd, &mut ss as *mut _ as *mut libc::sockaddr, &mut len) != 0 {
            return None;
        }
        match ss.ss_family as i32 {
            libc::AF_INET => {
                let sin = &*(&ss as *const _ as *const libc::sockaddr_in);
                let ip = std::net::Ipv4Addr::from(u32::from_be(sin.sin_addr.s_addr));
                Some(std::net::SocketAddr::new(
                    ip.into(),
                    u16::from_be(sin.sin_port),
                ))
            }
            libc::AF_INET6 => {
                let sin6 = &*(&ss as *const _ as *const libc::sockaddr_in6);
                let ip = std::net::Ipv6Addr::from(sin6.sin6_addr.s6_addr);
                Some(std::net::SocketAddr::new(
                    ip.into(),
                    u16::from_be(sin6.sin6_port),
                ))
            }
            _ => None,
        }
    }
}

/// The device a socket is tied to with SO_BINDTODEVICE ("" when none).
fn bound_device(fd: i32) -> String {
    let mut buf = [0u8; 32];
    let mut len = buf.len() as libc::socklen_t;
    // SAFETY: a buffer of the length passed.
    let r = unsafe {
        libc::getsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_BINDTODEVICE,
            buf.as_mut_ptr() as *mut libc::c_void,
            &mut len,
        )
    };
    if r != 0 {
        return String::new();
    }
    let end = buf[..len as usize]
        .iter()
        .position(|b| *b == 0)
        .unwrap_or(len as usize);
    String::from_utf8_lossy(&buf[..end]).into_owned()
}

/// Keeps every UDP socket of this process on loopback: rustdds binds its sockets to the
/// wildcard address even when told to use loopback only (FIELD_NOTES.md), so each such socket
/// is tied to `lo` with SO_BINDTODEVICE (needs CAP_NET_RAW, which root has): it then neither
/// receives from nor sends to any other interface. Sockets already on a loopback address are
/// left alone. Safe to call again (for sockets made later).
pub fn confine_udp_to_loopback() -> Confinement {
    let mut out = Confinement::default();
    for fd in fds() {
        let Some(addr) = udp_local_addr(fd) else {
            continue;
        };
        if addr.ip().is_loopback() {
            out.loopback_bound += 1;
            continue;
        }
        if bound_device(fd) == "lo" {
            out.tied_to_lo += 1;
            continue;
        }
        let dev = b"lo\0";
        // SAFETY: a NUL-terminated device name and its length.
        let r = unsafe {
            libc::setsockopt(
                fd,
                libc::SOL_SOCKET,
                libc::SO_BINDTODEVICE,
                dev.as_ptr() as *const libc::c_void,
                dev.len() as libc::socklen_t,
            )
        };
        if r == 0 {
            out.tied_to_lo += 1;
        } else {
            out.failed
                .push(format!("{addr}: {}", std::io::Error::last_os_error()));
        }
    }
    out
}

/// UDP sockets of this process that can talk on a non-loopback interface: bound to a
/// non-loopback address and not tied to `lo` ("addr:port").
pub fn non_loopback_udp_sockets() -> Vec<String> {
    fds()
        .into_iter()
        .filter_map(|fd| {
            let addr = udp_local_addr(fd)?;
            (!addr.ip().is_loopback() && bound_device(fd) != "lo").then(|| addr.to_string())
        })
        .collect()
}

/// How many threads of this process have a name starting with `prefix` (Linux keeps the first
/// 15 bytes of a name, in /proc/self/task/*/comm).
pub fn threads_named(prefix: &str) -> usize {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
        .filter(|name| name.starts_with(prefix))
        .count()
}
