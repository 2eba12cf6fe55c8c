//! What several commands use: the machine they work on, the parsers of the command line's
//! number tuples, where input comes from and output goes, batch CSV processing, the JSON and
//! text reports, plots, motions, vehicle input (a CSV, or a game's packets recorded in a capture), the UDP packets, the motion controllers' outputs, the rig file and the wiring test of `drive`, what the machine cannot give a training profile, the 3D page with its API, and the feeder of `drive --view`'s live page. No command module
//! imports another; each imports from here.

use std::fs::File;
use std::io::{self, BufRead, BufReader};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::shared::batch::OutputFormat;

pub mod batch;
pub mod capture;
pub mod controllers;
pub mod diagnostics;
pub mod http;
pub mod live;
pub mod machine;
pub mod motion;
pub mod packets;
pub mod plot;
pub mod realtime;
pub mod report;
pub mod rig;
pub mod timing;
pub mod trainer;
pub mod vehicle;
pub mod web;
pub mod wiring;

/// How a pose argument is named in messages.
pub const POSE_NAMES: &str = "X,Y,Z,ROLL,PITCH,YAW";
/// How a joint-vector argument is named in messages.
pub const JOINT_NAMES: &str = "D1,D2,D3,L1,L2,L3";

/// Opens a batch input: a file, or standard input for `-`; with the name to use in messages.
///
/// # Errors
/// When the file cannot be opened.
pub fn open_input(path: &Path) -> Result<(Box<dyn BufRead>, String)> {
    if path.as_os_str() == "-" {
        Ok((Box::new(io::stdin().lock()), "<stdin>".into()))
    } else {
        let file =
            File::open(path).with_context(|| format!("cannot open input {}", path.display()))?;
        Ok((
            Box::new(BufReader::with_capacity(1 << 16, file)),
            path.display().to_string(),
        ))
    }
}

/// The batch output format: JSON lines with `--json`, else CSV.
pub fn format_of(json: bool) -> OutputFormat {
    if json {
        OutputFormat::JsonLines
    } else {
        OutputFormat::Csv
    }
}

/// Where the per-sample rows go: `--output`, or standard output when neither `--output` nor
/// `--json` is given (then the summary goes to standard error).
pub fn rows_destination(output: Option<&Path>, json: bool) -> Option<PathBuf> {
    match output {
        Some(p) => Some(p.to_path_buf()),
        None if json => None,
        None => Some(PathBuf::from("-")),
    }
}

/// Parses `N` numbers separated by commas (spaces allowed) from one argument.
///
/// # Errors
/// As [`parse_six`].
pub fn parse_n<const N: usize>(text: &str, what: &str, names: &str) -> anyhow::Result<[f64; N]> {
    let fields: Vec<&str> = text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if fields.len() != N {
        anyhow::bail!(
            "{what}: expected {N} numbers {names}, got {} in '{text}'",
            fields.len()
        );
    }
    let labels: Vec<&str> = names.split(',').collect();
    let mut values = [0.0; N];
    for (k, field) in fields.iter().enumerate() {
        let label = labels.get(k).copied().unwrap_or("?");
        let v: f64 = field
            .parse()
            .map_err(|_| anyhow::anyhow!("{what}: {label}: '{field}' is not a number"))?;
        if !v.is_finite() {
            anyhow::bail!("{what}: {label}: '{field}' is not a finite number");
        }
        values[k] = v;
    }
    Ok(values)
}

/// Parses six numbers separated by commas (spaces allowed) from one or more arguments.
///
/// # Errors
/// A message naming `what` and the `names` of the expected values when there are not exactly
/// six numbers, or one is not a finite number.
pub fn parse_six(parts: &[String], what: &str, names: &str) -> anyhow::Result<[f64; 6]> {
    parse_n::<6>(&parts.join(","), what, names)
}

/// Six finite numbers from the `columns` of a CSV record (`names` for the message: "x_mm:
/// 'abc' is not a finite number").
///
/// # Errors
/// The first cell that is not a finite number, named.
pub fn six_fields(
    record: &csv::StringRecord,
    columns: &[usize],
    names: &[&str],
) -> Result<[f64; 6], String> {
    fields::<6>(record, columns, names)
}

/// `N` finite numbers from the `columns` of a CSV record, as [`six_fields`].
///
/// # Errors
/// The first cell that is not a finite number, named.
pub fn fields<const N: usize>(
    record: &csv::StringRecord,
    columns: &[usize],
    names: &[&str],
) -> Result<[f64; N], String> {
    let mut v = [0.0; N];
    for (k, &c) in columns.iter().enumerate().take(N) {
        let text = record.get(c).unwrap_or("").trim();
        v[k] = text
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{}: '{text}' is not a finite number", names[k]))?;
    }
    Ok(v)
}

/// Refuses a non-loopback address unless `allowed` (the `--allow-remote` flag): on any other
/// address, anyone on the network could reach the machine.
///
/// # Errors
/// For a non-loopback address without the flag, naming the option.
pub fn check_loopback(option: &str, address: std::net::SocketAddr, allowed: bool) -> Result<()> {
    if address.ip().is_loopback() || allowed {
        Ok(())
    } else {
        anyhow::bail!(
            "{option} {address} is not a loopback address: anyone on the network could reach the machine; add --allow-remote to mean it (see the README)"
        )
    }
}

/// What to say when `address`, given to `option`, cannot be bound: when another program has
/// it already, how to pick another port.
pub fn bind_failure(option: &str, address: std::net::SocketAddr, e: &io::Error) -> anyhow::Error {
    if e.kind() == io::ErrorKind::AddrInUse {
        let mut other = address;
        other.set_port(address.port().wrapping_add(1).max(1));
        let mut any = address;
        any.set_port(0);
        anyhow::anyhow!(
            "{option} {address}: the port is already in use (another program, or another trislide, listens there): pick another port, e.g. {option} {other}, or {option} {any} for any free one (the address taken is printed)"
        )
    } else {
        anyhow::anyhow!("{option}: cannot listen on {address}: {e}")
    }
}

/// Binds a TCP listener for `option` (`--view`, `--bind`), with [`bind_failure`]'s words.
///
/// # Errors
/// When the address cannot be bound.
pub fn bind_tcp(option: &str, address: std::net::SocketAddr) -> Result<std::net::TcpListener> {
    std::net::TcpListener::bind(address).map_err(|e| bind_failure(option, address, &e))
}

/// Where a packet may come from: an address (any port) or an address and port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sender {
    /// Any port of this address.
    Ip(std::net::IpAddr),
    /// Exactly this address and port.
    Socket(std::net::SocketAddr),
}

impl Sender {
    /// Parses `IP` or `IP:PORT` (`[IPv6]:PORT`).
    ///
    /// # Errors
    /// For anything else, with the text.
    pub fn parse(text: &str) -> std::result::Result<Self, String> {
        if let Ok(a) = text.parse::<std::net::SocketAddr>() {
            return Ok(Self::Socket(a));
        }
        text.parse::<std::net::IpAddr>()
            .map(Self::Ip)
            .map_err(|_| format!("'{text}' is not an IP address or IP:PORT"))
    }

    /// Whether a packet from `from` is this sender's.
    #[must_use]
    pub fn matches(self, from: std::net::SocketAddr) -> bool {
        match self {
            Self::Ip(ip) => from.ip() == ip,
            Self::Socket(a) => from == a,
        }
    }
}
