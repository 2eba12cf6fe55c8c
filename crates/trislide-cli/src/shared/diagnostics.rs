//! What a long run says about its problem rows on standard error: the first
//! [`SHOWN`] of them with their line numbers, then a count of the rest (every one with
//! `--verbose`). The output file keeps every row's detail either way.

use std::fmt::Arguments;
use std::io::{self, Write};

use clap::Args;

/// How many problem rows a run reports one by one before it only counts them.
pub const SHOWN: usize = 20;

/// `--verbose`, for every command with problem rows.
#[derive(Debug, Clone, Copy, Args)]
pub struct Verbosity {
    /// Print every problem row on standard error (default: the first 20, then a count; the
    /// output has every row's detail either way).
    #[arg(long, short = 'v')]
    pub verbose: bool,
}

impl Verbosity {
    /// The diagnostics on standard error that this asks for.
    #[must_use]
    pub fn diagnostics(self) -> Diagnostics<'static> {
        Diagnostics::stderr(self.verbose)
    }
}

/// The problem-row messages of a run: shown up to a limit, counted beyond it.
pub struct Diagnostics<'a> {
    sink: Box<dyn FnMut(Arguments<'_>) + 'a>,
    limit: usize,
    shown: usize,
    hidden: usize,
}

impl<'a> Diagnostics<'a> {
    /// Messages to `sink`, the first `limit` of them (`usize::MAX`: every one).
    pub fn new(limit: usize, sink: impl FnMut(Arguments<'_>) + 'a) -> Self {
        Self {
            sink: Box::new(sink),
            limit,
            shown: 0,
            hidden: 0,
        }
    }

    /// To standard error (buffered, each line prefixed `trislide: `): the first [`SHOWN`],
    /// or every one when `verbose`.
    #[must_use]
    pub fn stderr(verbose: bool) -> Self {
        let mut stderr = io::BufWriter::new(io::stderr());
        Self::new(if verbose { usize::MAX } else { SHOWN }, move |line| {
            let _ = writeln!(stderr, "trislide: {line}");
            let _ = stderr.flush();
        })
    }

    /// Nowhere: every message is counted, none shown.
    #[must_use]
    pub fn silent() -> Self {
        Self::new(0, |_| {})
    }

    /// Shows the message, or counts it once the limit is reached.
    pub fn report(&mut self, message: Arguments<'_>) {
        if self.shown < self.limit {
            self.shown += 1;
            (self.sink)(message);
        } else {
            self.hidden += 1;
        }
    }

    /// Counts `n` messages that were not even formatted (the limit was reached).
    pub fn count_hidden(&mut self, n: usize) {
        self.hidden += n;
    }

    /// How many more messages will be shown.
    #[must_use]
    pub fn remaining(&self) -> usize {
        self.limit - self.shown.min(self.limit)
    }

    /// Messages counted but not shown.
    #[must_use]
    pub fn hidden(&self) -> usize {
        self.hidden
    }

    /// Writes how many messages were not shown and how to see them, when some were not.
    pub fn note_hidden(&mut self) {
        if self.hidden > 0 {
            let hidden = self.hidden;
            self.summary(format_args!(
                "{hidden} more problem rows not shown (--verbose prints every one; the output \
                 has every row's detail)"
            ));
        }
    }

    /// Writes a summary line through the sink, always (not counted against the limit).
    pub fn summary(&mut self, line: Arguments<'_>) {
        (self.sink)(line);
    }
}
