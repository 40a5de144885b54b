//! Processes of a run as the operating system sees them: a participant's whole process
//! group killed, and a signal's name (below the supervisor and its watched participants).

use std::process::Child;

/// A signal's name, for people.
pub fn signal_name(sig: i32) -> String {
    let name = match sig {
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGILL => "SIGILL",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGTERM => "SIGTERM",
        _ => return format!("signal {sig}"),
    };
    name.to_string()
}

/// Asks `child`'s whole process group to end (SIGTERM).
pub fn terminate_group(child: &Child) {
    // SAFETY: kill(2) on the process group this launcher created for the child.
    unsafe { libc::kill(-(child.id() as i32), libc::SIGTERM) };
}

/// Ends `child`'s whole process group (SIGKILL) and reaps it.
pub fn kill_group(child: &mut Child) {
    // SAFETY: kill(2) on the process group this launcher created for the child.
    unsafe { libc::kill(-(child.id() as i32), libc::SIGKILL) };
    let _ = child.kill();
    let _ = child.wait();
}
