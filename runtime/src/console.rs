//! The flight software's console under the launcher: its stdout and stderr read on their
//! own threads as they come (a full pipe never blocks it), written to a text file with
//! the wall time since its start, and copied to the recorder, which logs them on
//! `/gnc/console`. Bounded: the file stops at its cap (the lines left out are counted and
//! said at its end), lines longer than [`MAX_LINE`] are cut, and the copy to the recorder
//! drops lines rather than wait for it.

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The longest console line kept [bytes]: a longer one is cut into pieces of this size.
pub const MAX_LINE: usize = 4096;

/// Lines queued between the readers and the file (the file is fast; the readers block
/// on it only if the disk does).
const QUEUE: usize = 8192;

/// Where the console goes.
#[derive(Clone, Debug)]
pub struct ConsoleOptions {
    pub path: PathBuf,
    /// The file's cap [bytes].
    pub max_bytes: u64,
}

/// What became of the console.
#[derive(Clone, Debug, Default)]
pub struct ConsoleReport {
    pub path: PathBuf,
    /// Lines written to the file, and their bytes.
    pub lines: u64,
    pub bytes: u64,
    /// Lines left out past the file's cap.
    pub dropped: u64,
    /// Why the file could not be written, if it could not.
    pub error: Option<String>,
}

/// Which stream a line came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stream {
    Out,
    Err,
}

/// The console being kept.
pub struct Console {
    writer: JoinHandle<ConsoleReport>,
    /// The copy to the recorder, which also carries the launcher's verdict.
    to_recorder: Option<mpsc::SyncSender<String>>,
}

/// Reads `stream` line by line (cut at [`MAX_LINE`], invalid UTF-8 replaced), handing each
/// to `each` until the stream ends or `each` says stop.
fn read_lines(stream: impl Read, mut each: impl FnMut(String) -> bool) {
    let mut r = BufReader::with_capacity(64 * 1024, stream);
    let mut line: Vec<u8> = Vec::new();
    let emit = |line: &mut Vec<u8>, each: &mut dyn FnMut(String) -> bool| {
        let text = String::from_utf8_lossy(line)
            .trim_end_matches('\r')
            .to_string();
        line.clear();
        each(text)
    };
    loop {
        let buf = match r.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => break,
        };
        if buf.is_empty() {
            if !line.is_empty() {
                emit(&mut line, &mut each);
            }
            return;
        }
        let room = MAX_LINE - line.len();
        let newline = buf.iter().take(room).position(|b| *b == b'\n');
        let (take, complete) = match newline {
            Some(i) => (i + 1, true),
            None => (
                buf.len().min(room),
                line.len() + buf.len().min(room) >= MAX_LINE,
            ),
        };
        line.extend_from_slice(&buf[..take]);
        r.consume(take);
        if complete {
            if line.last() == Some(&b'\n') {
                line.pop();
            }
            if !emit(&mut line, &mut each) {
                return;
            }
        }
    }
}

impl Console {
    /// Keeps `child`'s console: takes its stdout and stderr (both piped), and returns the
    /// stderr lines too, for the launcher's watch (a participant's last words name what
    /// went wrong). With `recorder`, a copy of each line goes to the recorder's stdin.
    pub fn start(
        child: &mut Child,
        opts: ConsoleOptions,
        recorder: Option<ChildStdin>,
    ) -> (Console, mpsc::Receiver<String>) {
        let (tx, rx) = mpsc::sync_channel::<(Stream, String, Duration)>(QUEUE);
        let (stderr_tx, stderr_rx) = mpsc::channel();
        let start = Instant::now();
        if let Some(out) = child.stdout.take() {
            let tx = tx.clone();
            std::thread::spawn(move || {
                read_lines(out, |l| tx.send((Stream::Out, l, start.elapsed())).is_ok())
            });
        }
        if let Some(err) = child.stderr.take() {
            let tx = tx.clone();
            std::thread::spawn(move || {
                read_lines(err, |l| {
                    let _ = stderr_tx.send(l.clone());
                    tx.send((Stream::Err, l, start.elapsed())).is_ok()
                })
            });
        }
        drop(tx);
        let to_recorder = recorder.map(forward_to_recorder);
        let copy = to_recorder.clone();
        let writer = std::thread::spawn(move || write_file(&opts, &rx, copy));
        (
            Console {
                writer,
                to_recorder,
            },
            stderr_rx,
        )
    }

    /// Tells the recorder who failed, as the launcher saw it (`L<TAB>text`): it closes a
    /// log whose plant it then sees go with that, not with "the plant died".
    pub fn tell_recorder(&self, verdict: &str) {
        if let Some(tx) = &self.to_recorder {
            let _ = tx.try_send(format!("L\t{}\n", verdict.replace('\n', " ")));
        }
    }

    /// Waits for both streams to end and the file to be closed, at most `bound` (a process
    /// the flight software left behind may hold its pipes open).
    pub fn finish(self, bound: Duration) -> Option<ConsoleReport> {
        let deadline = Instant::now() + bound;
        while !self.writer.is_finished() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        if self.writer.is_finished() {
            self.writer.join().ok()
        } else {
            None
        }
    }
}

/// A thread that writes lines to the recorder's stdin; the sender drops lines rather than
/// wait when the recorder falls behind.
fn forward_to_recorder(mut stdin: ChildStdin) -> mpsc::SyncSender<String> {
    let (tx, rx) = mpsc::sync_channel::<String>(QUEUE);
    std::thread::spawn(move || {
        block_sigpipe();
        for line in rx {
            if stdin.write_all(line.as_bytes()).is_err() {
                break;
            }
        }
    });
    tx
}

/// Makes a write to a closed pipe (a recorder that has exited) fail with EPIPE in this
/// thread, rather than end the launcher with SIGPIPE (its default, for `| head`).
fn block_sigpipe() {
    // SAFETY: sigemptyset, sigaddset and pthread_sigmask on a local set; this thread's
    // mask only.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGPIPE);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
    }
}

/// The file, line by line, until both streams have ended.
fn write_file(
    opts: &ConsoleOptions,
    rx: &mpsc::Receiver<(Stream, String, Duration)>,
    to_recorder: Option<mpsc::SyncSender<String>>,
) -> ConsoleReport {
    let mut report = ConsoleReport {
        path: opts.path.clone(),
        ..Default::default()
    };
    let mut file = match File::create(&opts.path) {
        Ok(f) => Some(BufWriter::new(f)),
        Err(e) => {
            report.error = Some(format!("{}: {e}", opts.path.display()));
            None
        }
    };
    for (stream, text, at) in rx {
        if let Some(tx) = &to_recorder {
            let tag = if stream == Stream::Err { 'E' } else { 'O' };
            let _ = tx.try_send(format!("{tag}\t{text}\n"));
        }
        let line = format!(
            "[{:>10.3} s] {}| {text}\n",
            at.as_secs_f64(),
            if stream == Stream::Err { "err" } else { "out" }
        );
        if report.bytes + line.len() as u64 > opts.max_bytes {
            report.dropped += 1;
            continue;
        }
        if let Some(f) = file.as_mut() {
            if let Err(e) = f.write_all(line.as_bytes()) {
                report.error = Some(format!("{}: {e}", opts.path.display()));
                file = None;
                continue;
            }
            report.lines += 1;
            report.bytes += line.len() as u64;
        }
    }
    if let Some(mut f) = file {
        if report.dropped > 0 {
            let _ = writeln!(
                f,
                "[spacehil: the console file is capped at {} bytes: {} more lines were left out]",
                opts.max_bytes, report.dropped
            );
        }
        if let Err(e) = f.flush() {
            report.error = Some(format!("{}: {e}", opts.path.display()));
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines_of(bytes: &[u8]) -> Vec<String> {
        let mut out = Vec::new();
        read_lines(bytes, |l| {
            out.push(l);
            true
        });
        out
    }

    #[test]
    fn lines_are_split_cut_and_made_text() {
        assert_eq!(lines_of(b"a\nb\r\nc"), ["a", "b", "c"]);
        assert_eq!(lines_of(b"\xffx\n"), ["\u{fffd}x"]);
        let long = vec![b'x'; MAX_LINE * 2 + 3];
        let cut = lines_of(&long);
        assert_eq!(cut.len(), 3);
        assert_eq!(cut[0].len(), MAX_LINE);
        assert_eq!(cut[2].len(), 3);
    }
}
