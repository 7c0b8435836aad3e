//! How much memory the machine lets this process have, for the default
//! memory limit of a command (`--memory-limit`), and a clean check that the
//! system will grant an amount.

use crate::error::{Error, Result};

/// The limit used where the machine's memory cannot be read (not Linux, no
/// `/proc`): 8 GiB.
pub const FALLBACK_LIMIT: u128 = 8 << 30;

/// Bytes of memory available to this process: `MemAvailable` from
/// `/proc/meminfo`, or the memory limit of the process's cgroup (v2
/// `memory.max`, v1 `memory.limit_in_bytes`, of its own cgroup or any
/// ancestor) where one is set and smaller. `None` where neither can be read.
pub fn available_bytes() -> Option<u128> {
    let meminfo = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| mem_available(&t));
    let cgroup = std::fs::read_to_string("/proc/self/cgroup")
        .ok()
        .and_then(|t| cgroup_limit(&t, &|p| std::fs::read_to_string(p).ok()));
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// The default memory limit of a command: [`available_bytes`], or
/// [`FALLBACK_LIMIT`] where it is unknown.
pub fn default_limit() -> u128 {
    available_bytes().unwrap_or(FALLBACK_LIMIT)
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<u128> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line.split_whitespace().skip(1);
    let value: u128 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") => Some(value * 1024),
        None => Some(value),
        Some(_) => None,
    }
}

/// The smallest memory limit set on the cgroups of a `/proc/self/cgroup`
/// text, reading the control files with `read` (a path to its text).
fn cgroup_limit(cgroups: &str, read: &dyn Fn(&str) -> Option<String>) -> Option<u128> {
    let mut smallest: Option<u128> = None;
    for line in cgroups.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(_), Some(controllers), Some(path)) = (parts.next(), parts.next(), parts.next()) else {
            continue;
        };
        let (base, file) = if controllers.is_empty() {
            ("/sys/fs/cgroup", "memory.max")
        } else if controllers.split(',').any(|c| c == "memory") {
            ("/sys/fs/cgroup/memory", "memory.limit_in_bytes")
        } else {
            continue;
        };
        // The cgroup and each ancestor: the tightest limit binds.
        let mut dir = path.trim_end_matches('/').to_string();
        loop {
            let limit = read(&format!("{base}{dir}/{file}")).and_then(|t| t.trim().parse::<u128>().ok());
            if let Some(l) = limit {
                smallest = Some(smallest.map_or(l, |s| s.min(l)));
            }
            match dir.rfind('/') {
                Some(i) => dir.truncate(i),
                None => break,
            }
        }
    }
    smallest
}

/// Checks that the system grants `bytes` of memory now, by asking the
/// allocator for them once (the memory is not touched, so this costs no
/// more than a map and an unmap). Limits that the kernel enforces when
/// memory is asked for (`ulimit -v`, strict overcommit) are found here,
/// before work that would need the memory later.
///
/// # Errors
/// [`Error::OutOfMemory`] naming `what` and the bytes.
pub fn check_grantable(what: &'static str, bytes: u128) -> Result<()> {
    let refused = Error::OutOfMemory { what, bytes };
    let len = usize::try_from(bytes).map_err(|_| Error::OutOfMemory { what, bytes })?;
    let mut probe: Vec<u8> = Vec::new();
    probe.try_reserve_exact(len).map_err(|_| refused)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_mem_available() {
        let t = "MemTotal:       16000000 kB\nMemFree:  100 kB\nMemAvailable:    2000 kB\n";
        assert_eq!(mem_available(t), Some(2_048_000));
        assert_eq!(mem_available("MemTotal: 1 kB\n"), None);
    }

    #[test]
    fn reads_the_tightest_cgroup_limit() {
        let files = |p: &str| match p {
            "/sys/fs/cgroup/user.slice/a/memory.max" => Some("max\n".to_string()),
            "/sys/fs/cgroup/user.slice/memory.max" => Some("1073741824\n".to_string()),
            "/sys/fs/cgroup/memory/box/memory.limit_in_bytes" => Some("2147483648\n".to_string()),
            _ => None,
        };
        assert_eq!(cgroup_limit("0::/user.slice/a\n", &files), Some(1 << 30));
        assert_eq!(cgroup_limit("4:memory:/box\n3:cpu:/x\n", &files), Some(2 << 30));
        assert_eq!(cgroup_limit("0::/\n", &files), None);
    }

    #[test]
    fn small_amounts_are_granted_and_impossible_ones_refused() {
        assert!(check_grantable("a test", 1 << 20).is_ok());
        let e = check_grantable("a test", u128::MAX).unwrap_err();
        assert!(matches!(e, Error::OutOfMemory { .. }), "{e}");
        let e = check_grantable("a test", (isize::MAX as u128) + 1).unwrap_err();
        assert!(e.to_string().starts_with("cannot allocate"), "{e}");
    }
}
