//! Real-time scheduling for the drive loop's thread: the `SCHED_FIFO` policy at a priority
//! (so that ordinary work on the machine does not preempt a tick), the process's memory locked
//! in RAM (`mlockall`: no page fault in a tick), and the thread pinned to one CPU. Linux only.
//!
//! Each is asked for on its own and either done or refused with the reason and what would
//! allow it; nothing is half-applied silently.

use anyhow::Result;

/// What the loop asked for: `SCHED_FIFO` at `priority` (1 to 99, with the memory locked), and
/// the CPU to run on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Realtime {
    /// The `SCHED_FIFO` priority, 1 (lowest) to 99; `None`: the ordinary scheduler.
    pub priority: Option<u8>,
    /// The CPU (from 0) to pin the thread to; `None`: wherever the OS runs it.
    pub cpu: Option<usize>,
}

impl Realtime {
    /// Applies it to the calling thread (and, for the memory lock, to the process). Threads
    /// the calling thread starts afterwards inherit the policy and the CPU: call it after
    /// starting the helper threads that should stay ordinary.
    ///
    /// # Errors
    /// When the OS refuses: not permitted (needs root, `CAP_SYS_NICE` and `CAP_IPC_LOCK`, or
    /// `rtprio` and `memlock` limits), no such CPU, or not Linux.
    pub fn apply(&self) -> Result<()> {
        if let Some(cpu) = self.cpu {
            pin(cpu)?;
        }
        if let Some(priority) = self.priority {
            fifo(priority)?;
            lock_memory()?;
        }
        Ok(())
    }

    /// What it does, in words (`SCHED_FIFO priority 80, memory locked, on CPU 1`), or
    /// `None` when nothing is asked for.
    #[must_use]
    pub fn describe(&self) -> Option<String> {
        let mut parts = Vec::new();
        if let Some(p) = self.priority {
            parts.push(format!("SCHED_FIFO priority {p}, memory locked"));
        }
        if let Some(cpu) = self.cpu {
            parts.push(format!("on CPU {cpu}"));
        }
        (!parts.is_empty()).then(|| parts.join(", "))
    }
}

/// Puts the calling thread back on the ordinary scheduler (after a refused or half-done
/// [`Realtime::apply`]); nothing to do where it never left it.
pub fn ordinary() {
    #[cfg(target_os = "linux")]
    {
        use thread_priority::{
            NormalThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
            set_thread_priority_and_policy, thread_native_id,
        };
        if let Ok(zero) = ThreadPriorityValue::try_from(0u8) {
            let _ = set_thread_priority_and_policy(
                thread_native_id(),
                ThreadPriority::Crossplatform(zero),
                ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other),
            );
        }
    }
}

#[cfg(target_os = "linux")]
fn pin(cpu: usize) -> Result<()> {
    use nix::sched::{CpuSet, sched_setaffinity};
    use nix::unistd::Pid;
    let online = std::thread::available_parallelism().map_or(0, std::num::NonZero::get);
    let mut set = CpuSet::new();
    set.set(cpu).map_err(|_| {
        anyhow::anyhow!("--cpu {cpu}: there is no CPU {cpu} (this machine has {online})")
    })?;
    // Pid 0: the calling thread.
    sched_setaffinity(Pid::from_raw(0), &set).map_err(|e| {
        anyhow::anyhow!(
            "--cpu {cpu}: cannot run the loop on CPU {cpu}: {} (this process may use {online} CPUs)",
            std::io::Error::from(e)
        )
    })
}

#[cfg(target_os = "linux")]
fn fifo(priority: u8) -> Result<()> {
    use thread_priority::{
        RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let value = ThreadPriorityValue::try_from(priority)
        .map_err(|e| anyhow::anyhow!("--realtime {priority}: {e}"))?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| {
        let reason = match e {
            thread_priority::Error::OS(code) => std::io::Error::from_raw_os_error(code).to_string(),
            other => other.to_string(),
        };
        anyhow::anyhow!(
            "--realtime {priority}: the OS refused SCHED_FIFO: {reason} (it needs root, the CAP_SYS_NICE capability, or an rtprio limit of at least {priority} in /etc/security/limits.conf)"
        )
    })
}

#[cfg(target_os = "linux")]
fn lock_memory() -> Result<()> {
    use nix::sys::mman::{MlockAllFlags, mlockall};
    mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE).map_err(|e| {
        anyhow::anyhow!(
            "--realtime: cannot lock the process's memory (mlockall): {} (it needs root, the CAP_IPC_LOCK capability, or a memlock limit of unlimited in /etc/security/limits.conf)",
            std::io::Error::from(e)
        )
    })
}

#[cfg(not(target_os = "linux"))]
fn pin(_cpu: usize) -> Result<()> {
    Err(anyhow::anyhow!("--cpu is supported on Linux only"))
}

#[cfg(not(target_os = "linux"))]
fn fifo(_priority: u8) -> Result<()> {
    Err(anyhow::anyhow!("--realtime is supported on Linux only"))
}

#[cfg(not(target_os = "linux"))]
fn lock_memory() -> Result<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_asked_is_nothing_done() {
        let none = Realtime::default();
        assert_eq!(none.describe(), None);
        none.apply().unwrap();
        let both = Realtime {
            priority: Some(80),
            cpu: Some(1),
        };
        assert_eq!(
            both.describe().as_deref(),
            Some("SCHED_FIFO priority 80, memory locked, on CPU 1")
        );
    }

    /// A CPU the machine does not have is refused by name, on a thread of its own (the pin
    /// would otherwise stay on the test harness's thread).
    #[test]
    fn a_missing_cpu_is_refused_by_name() {
        let error = std::thread::spawn(|| {
            Realtime {
                priority: None,
                cpu: Some(100_000),
            }
            .apply()
            .unwrap_err()
            .to_string()
        })
        .join()
        .unwrap();
        assert!(error.starts_with("--cpu 100000: "), "{error}");
    }
}
