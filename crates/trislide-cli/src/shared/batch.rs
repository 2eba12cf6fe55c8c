//! Batch inverse and forward kinematics, CSV to CSV (or to JSON lines).
//!
//! Every input row gives exactly one output row, in order. A row that cannot be parsed, or
//! whose solve fails, keeps its place in the output with its error, is reported through the
//! `diagnostics` callback with its line number (formatted only if the callback does), and does not stop the rest.

use std::borrow::Cow;
use std::io::{BufRead, Write};

use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use trislide::tracking::{TrackOptions, Tracker};
use trislide::{Error, FkOptions, JointVector, Platform, Pose, inverse_kinematics};

use crate::shared::report::{fk_json, ik_json, violations_cell};

/// Header columns of a batch IK input (and of a trajectory's pose part).
pub const POSE_COLUMNS: [&str; 6] = ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"];

/// Header of a batch IK output.
pub const IK_OUTPUT_HEADER: [&str; 8] = [
    "d1_mm",
    "d2_mm",
    "d3_mm",
    "l1_mm",
    "l2_mm",
    "l3_mm",
    "reachable",
    "violations",
];

/// Header of a batch FK output (`residual` in mm).
pub const FK_OUTPUT_HEADER: [&str; 10] = [
    "x_mm",
    "y_mm",
    "z_mm",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "iterations",
    "residual",
    "reachable",
    "violations",
];

/// The CSV reader the motion and trajectory inputs share: fields trimmed, `#` lines skipped,
/// rows of any length (a short row is reported by the field it lacks).
pub(crate) fn csv_reader() -> csv::ReaderBuilder {
    let mut builder = csv::ReaderBuilder::new();
    builder
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .flexible(true);
    builder
}

/// The positions of `names` in a CSV header; the message names the first one missing.
///
/// # Errors
/// "the header has no NAME column".
pub(crate) fn header_columns(
    headers: &csv::StringRecord,
    names: &[&str],
) -> Result<Vec<usize>, String> {
    names
        .iter()
        .map(|n| {
            headers
                .iter()
                .position(|h| h == *n)
                .ok_or(format!("the header has no {n} column"))
        })
        .collect()
}

/// How to write the results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    /// CSV with the fixed header.
    Csv,
    /// One JSON object per line.
    JsonLines,
}

/// What a batch did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BatchReport {
    /// Rows read.
    pub rows: usize,
    /// Rows solved but unreachable, or not converged.
    pub failed: usize,
    /// Rows that could not be parsed or were invalid input.
    pub bad: usize,
}

impl BatchReport {
    /// The exit status: 0 all fine, 1 some row failed, 2 some row was bad input.
    #[must_use]
    pub fn exit_status(&self) -> u8 {
        if self.bad > 0 {
            2
        } else if self.failed > 0 {
            1
        } else {
            0
        }
    }
}

struct Columns {
    indices: [usize; 6],
    names: [&'static str; 6],
}

/// A line-oriented CSV reader that knows each record's true line number.
///
/// Records are single lines; fields are separated by commas, trimmed, and may be
/// double-quoted (with `""` for a quote inside). Blank lines and lines whose first non-blank
/// character is `#` are skipped, before and after the header.
struct LineReader<R> {
    input: R,
    buffer: Vec<u8>,
    line: u64,
}

/// One record: its line number and its text (or why it is not text).
struct Line<'a> {
    number: u64,
    text: Result<&'a str, String>,
}

impl<R: BufRead> LineReader<R> {
    fn new(input: R) -> Self {
        Self {
            input,
            buffer: Vec::with_capacity(256),
            line: 0,
        }
    }

    /// The next record that is not blank or a comment, or `None` at the end.
    fn next_line(&mut self) -> std::io::Result<Option<Line<'_>>> {
        loop {
            self.buffer.clear();
            if self.input.read_until(b'\n', &mut self.buffer)? == 0 {
                return Ok(None);
            }
            self.line += 1;
            if self.line == 1 && self.buffer.starts_with(b"\xEF\xBB\xBF") {
                // A UTF-8 byte-order mark, as spreadsheets write.
                self.buffer.drain(..3);
            }
            let trimmed = self.buffer.trim_ascii();
            if trimmed.is_empty() || trimmed.starts_with(b"#") {
                continue;
            }
            let number = self.line;
            let text = std::str::from_utf8(self.buffer.trim_ascii())
                .map_err(|_| "the line is not UTF-8 text".to_string());
            return Ok(Some(Line { number, text }));
        }
    }
}

/// Splits one CSV line into trimmed fields.
fn split_fields(line: &str) -> Result<Vec<Cow<'_, str>>, String> {
    let mut fields = Vec::with_capacity(8);
    let mut rest = line;
    loop {
        let trimmed = rest.trim_start();
        if let Some(quoted) = trimmed.strip_prefix('"') {
            let mut value = String::new();
            let mut chars = quoted.char_indices();
            let after = loop {
                match chars.next() {
                    None => return Err("a quoted field is not closed".into()),
                    Some((i, '"')) => {
                        if quoted[i + 1..].starts_with('"') {
                            value.push('"');
                            chars.next();
                        } else {
                            break &quoted[i + 1..];
                        }
                    }
                    Some((_, c)) => value.push(c),
                }
            };
            fields.push(Cow::Owned(value));
            let after = after.trim_start();
            match after.strip_prefix(',') {
                Some(next) => rest = next,
                None if after.is_empty() => return Ok(fields),
                None => return Err("text after a closing quote".into()),
            }
        } else {
            match trimmed.find(',') {
                Some(i) => {
                    fields.push(Cow::Borrowed(trimmed[..i].trim_end()));
                    rest = &trimmed[i + 1..];
                }
                None => {
                    fields.push(Cow::Borrowed(trimmed.trim_end()));
                    return Ok(fields);
                }
            }
        }
    }
}

/// Reads the header (the first record) and finds the needed columns in it.
fn find_columns(
    reader: &mut LineReader<impl BufRead>,
    names: [&'static str; 6],
    input_name: &str,
) -> Result<Columns> {
    let Some(header) = reader
        .next_line()
        .with_context(|| format!("{input_name}: cannot read the CSV header"))?
    else {
        bail!(
            "{input_name}: empty input: expected a header line {}",
            names.join(",")
        );
    };
    let line = header.number;
    let text = header
        .text
        .map_err(|e| anyhow::anyhow!("{input_name}: line {line}: {e}"))?;
    let fields =
        split_fields(text).map_err(|e| anyhow::anyhow!("{input_name}: line {line}: {e}"))?;
    let mut indices = [0; 6];
    for (k, name) in names.iter().enumerate() {
        indices[k] = fields.iter().position(|h| h == name).with_context(|| {
            format!(
                "{input_name}: line {line}: the header has no column {name} (it must name {})",
                names.join(",")
            )
        })?;
    }
    Ok(Columns { indices, names })
}

fn parse_row(text: Result<&str, String>, columns: &Columns) -> Result<[f64; 6], String> {
    let fields = split_fields(text?)?;
    let mut values = [0.0; 6];
    for (k, slot) in values.iter_mut().enumerate() {
        let name = columns.names[k];
        let field = fields.get(columns.indices[k]).ok_or_else(|| {
            format!(
                "{name}: missing value (the row has {} fields)",
                fields.len()
            )
        })?;
        if field.is_empty() {
            return Err(format!("{name}: empty value"));
        }
        let value: f64 = field
            .parse()
            .map_err(|_| format!("{name}: '{field}' is not a number"))?;
        if !value.is_finite() {
            return Err(format!("{name}: '{field}' is not a finite number"));
        }
        *slot = value;
    }
    Ok(values)
}

/// Rows per parallel work unit of [`ik_batch`].
const BLOCK: usize = 1024;
/// Rows read before they are handed to the workers.
const CHUNK: usize = 32 * BLOCK;

/// A read row: its line number and its text (or why it is not text).
type RawRow = (u64, Result<String, String>);

/// What the workers made of a block of rows, in order.
#[derive(Default)]
struct BlockOutput {
    bytes: Vec<u8>,
    diagnostics: Vec<String>,
    failed: usize,
    bad: usize,
}

/// Appends `v` in shortest round-trip form (`135.0`, `570.087712549569`).
fn push_float(out: &mut Vec<u8>, v: f64, buffer: &mut ryu::Buffer) {
    out.extend_from_slice(buffer.format(v).as_bytes());
}

/// Appends a CSV field, quoted when it holds a comma, quote or line break.
fn push_field(out: &mut Vec<u8>, text: &str) {
    if text.contains([',', '"', '\n', '\r']) {
        out.push(b'"');
        out.extend_from_slice(text.replace('"', "\"\"").as_bytes());
        out.push(b'"');
    } else {
        out.extend_from_slice(text.as_bytes());
    }
}

/// Solves and formats one block of rows (run on a worker thread).
fn ik_block(
    platform: &Platform,
    columns: &Columns,
    rows: &[RawRow],
    format: OutputFormat,
    input_name: &str,
) -> BlockOutput {
    let mut block = BlockOutput {
        bytes: Vec::with_capacity(rows.len() * 128),
        ..BlockOutput::default()
    };
    let mut buffer = ryu::Buffer::new();
    for (line, text) in rows {
        let line = *line;
        let result = parse_row(text.as_deref().map_err(Clone::clone), columns).and_then(|v| {
            inverse_kinematics(platform, &Pose::from_mm_deg(v))
                .map(|ik| (v, ik))
                .map_err(|e| e.to_string())
        });
        let out = &mut block.bytes;
        match (result, format) {
            (Ok((_, ik)), OutputFormat::Csv) => {
                for v in ik.joints.to_mm() {
                    push_float(out, v, &mut buffer);
                    out.push(b',');
                }
                if ik.is_reachable() {
                    out.extend_from_slice(b"true,\n");
                } else {
                    let cell = violations_cell(&ik.violations);
                    out.extend_from_slice(b"false,");
                    out.extend_from_slice(cell.as_bytes());
                    out.push(b'\n');
                    block.failed += 1;
                    block
                        .diagnostics
                        .push(format!("{input_name} line {line}: unreachable: {cell}"));
                }
            }
            (Ok((pose, ik)), OutputFormat::JsonLines) => {
                let mut value = ik_json(platform, &pose, &ik);
                value["line"] = line.into();
                out.extend_from_slice(value.to_string().as_bytes());
                out.push(b'\n');
                if !ik.is_reachable() {
                    block.failed += 1;
                    block.diagnostics.push(format!(
                        "{input_name} line {line}: unreachable: {}",
                        violations_cell(&ik.violations)
                    ));
                }
            }
            (Err(message), format) => {
                match format {
                    OutputFormat::Csv => {
                        out.extend_from_slice(b",,,,,,false,");
                        push_field(out, &format!("error: {message}"));
                        out.push(b'\n');
                    }
                    OutputFormat::JsonLines => {
                        let value = serde_json::json!({
                            "line": line, "reachable": false, "error": message,
                        });
                        out.extend_from_slice(value.to_string().as_bytes());
                        out.push(b'\n');
                    }
                }
                block.bad += 1;
                block
                    .diagnostics
                    .push(format!("{input_name} line {line}: {message}"));
            }
        }
    }
    block
}

/// Batch inverse kinematics: reads poses (header [`POSE_COLUMNS`], mm and degrees, other
/// columns ignored) and writes one row per pose (header [`IK_OUTPUT_HEADER`], or JSON lines).
///
/// Joint values are written for unreachable poses too, with `reachable` false and the
/// violated limits in `violations`; a bad row has empty joint values and its error there.
/// Rows are read in chunks and solved on all cores (rayon); output and diagnostics keep the
/// input's order.
///
/// # Errors
/// When the header lacks a column, or reading or writing fails.
pub fn ik_batch(
    platform: &Platform,
    input: impl BufRead,
    input_name: &str,
    output: impl Write,
    format: OutputFormat,
    diagnostics: &mut dyn FnMut(std::fmt::Arguments<'_>),
) -> Result<BatchReport> {
    let mut reader = LineReader::new(input);
    let columns = find_columns(&mut reader, POSE_COLUMNS, input_name)?;
    let mut output = std::io::BufWriter::with_capacity(1 << 16, output);
    if format == OutputFormat::Csv {
        writeln!(output, "{}", IK_OUTPUT_HEADER.join(","))?;
    }
    let report = run_blocks(
        &mut reader,
        input_name,
        &mut output,
        |block| ik_block(platform, &columns, block, format, input_name),
        diagnostics,
    )?;
    output.flush()?;
    Ok(report)
}

/// Reads the data rows in chunks, solves each chunk's blocks on all cores with `solve`, and
/// writes the blocks' output and diagnostics in the input's order.
fn run_blocks(
    reader: &mut LineReader<impl BufRead>,
    input_name: &str,
    output: &mut impl Write,
    solve: impl Fn(&[RawRow]) -> BlockOutput + Sync,
    diagnostics: &mut dyn FnMut(std::fmt::Arguments<'_>),
) -> Result<BatchReport> {
    let mut report = BatchReport::default();
    let mut rows: Vec<RawRow> = Vec::with_capacity(CHUNK);
    loop {
        rows.clear();
        while rows.len() < CHUNK {
            match reader
                .next_line()
                .with_context(|| format!("{input_name}: read error {}", reader_line(&report)))?
            {
                Some(line) => rows.push((line.number, line.text.map(str::to_owned))),
                None => break,
            }
        }
        if rows.is_empty() {
            break;
        }
        report.rows += rows.len();
        let blocks: Vec<BlockOutput> = rows.par_chunks(BLOCK).map(&solve).collect();
        for block in blocks {
            output.write_all(&block.bytes)?;
            for message in &block.diagnostics {
                diagnostics(format_args!("{message}"));
            }
            report.failed += block.failed;
            report.bad += block.bad;
        }
    }
    Ok(report)
}

/// Header of a batch `fk --all` output: one row per solution (`line` is the input line,
/// `mode` counts from 1, nearest the guess first, `count` is how many the row has).
pub const FK_ALL_OUTPUT_HEADER: [&str; 13] = [
    "line",
    "mode",
    "count",
    "x_mm",
    "y_mm",
    "z_mm",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "residual_mm",
    "reachable",
    "det_sign",
    "violations",
];

/// One block of `fk --all` rows.
fn fk_all_block(
    platform: &Platform,
    columns: &Columns,
    rows: &[RawRow],
    format: OutputFormat,
    reference: &Pose,
    input_name: &str,
) -> BlockOutput {
    let mut block = BlockOutput::default();
    let mut buffer = ryu::Buffer::new();
    for (line, text) in rows {
        let line = *line;
        let parsed = parse_row(text.as_deref().map_err(Clone::clone), columns);
        // A row with no solution has failed; a row that cannot be read is bad input.
        let solved = match parsed {
            Err(message) => Err((message, true)),
            Ok(v) => trislide::assembly_modes::assembly_modes(
                platform,
                &JointVector::from_mm(v),
                reference,
            )
            .map_err(|e| {
                let bad = !matches!(e, Error::NoAssembly { .. });
                (e.to_string(), bad)
            }),
        };
        let out = &mut block.bytes;
        let modes = match solved {
            Ok(modes) => modes,
            Err((message, bad)) => {
                if bad {
                    block.bad += 1;
                } else {
                    block.failed += 1;
                }
                block
                    .diagnostics
                    .push(format!("{input_name} line {line}: {message}"));
                match format {
                    OutputFormat::Csv => {
                        out.extend_from_slice(format!("{line},,0,,,,,,,,false,,").as_bytes());
                        push_field(out, &format!("error: {message}"));
                        out.push(b'\n');
                    }
                    OutputFormat::JsonLines => {
                        let value = serde_json::json!({
                            "line": line, "count": 0, "solutions": [], "error": message,
                        });
                        out.extend_from_slice(value.to_string().as_bytes());
                        out.push(b'\n');
                    }
                }
                continue;
            }
        };
        match trislide::assembly_modes::odd_count_reason(platform, &modes) {
            Ok(Some(reason)) => block.diagnostics.push(format!(
                "{input_name} line {line}: {} solutions, an odd count: {reason}",
                modes.len()
            )),
            Ok(None) => {}
            Err(e) => block
                .diagnostics
                .push(format!("{input_name} line {line}: {e}")),
        }
        match format {
            OutputFormat::Csv => {
                for (k, m) in modes.iter().enumerate() {
                    let ik = match inverse_kinematics(platform, &m.pose) {
                        Ok(ik) => ik,
                        Err(e) => {
                            block
                                .diagnostics
                                .push(format!("{input_name} line {line}: {e}"));
                            continue;
                        }
                    };
                    out.extend_from_slice(format!("{line},{},{},", k + 1, modes.len()).as_bytes());
                    for v in m.pose.to_mm_deg() {
                        push_float(out, v, &mut buffer);
                        out.push(b',');
                    }
                    push_float(out, m.residual * 1000.0, &mut buffer);
                    out.extend_from_slice(if ik.is_reachable() {
                        b",true,"
                    } else {
                        b",false,"
                    });
                    out.extend_from_slice(format!("{},", m.det_sign).as_bytes());
                    push_field(out, &violations_cell(&ik.violations));
                    out.push(b'\n');
                }
            }
            OutputFormat::JsonLines => {
                match crate::shared::report::assembly_modes_json(platform, &modes) {
                    Ok(mut value) => {
                        value["line"] = line.into();
                        out.extend_from_slice(value.to_string().as_bytes());
                        out.push(b'\n');
                    }
                    Err(e) => block
                        .diagnostics
                        .push(format!("{input_name} line {line}: {e}")),
                }
            }
        }
    }
    block
}

/// Batch `fk --all`: reads joint vectors (header `d1_mm..l3_mm`) and writes every assembly
/// mode of each (header [`FK_ALL_OUTPUT_HEADER`], one row per solution; or one JSON object
/// per input row, shaped as `trislide fk --all --json`). A row with no real solution, or a
/// bad row, gives one row with `count` 0 and its error; an odd count is reported with its
/// reason through `diagnostics`. Rows are solved on all cores, output in input order.
///
/// # Errors
/// When the header lacks a column, or reading or writing fails.
pub fn fk_all_batch(
    platform: &Platform,
    input: impl BufRead,
    input_name: &str,
    output: impl Write,
    format: OutputFormat,
    reference: &Pose,
    diagnostics: &mut dyn FnMut(std::fmt::Arguments<'_>),
) -> Result<BatchReport> {
    let mut reader = LineReader::new(input);
    let columns = find_columns(&mut reader, JointVector::COLUMNS, input_name)?;
    let mut output = std::io::BufWriter::with_capacity(1 << 16, output);
    if format == OutputFormat::Csv {
        writeln!(output, "{}", FK_ALL_OUTPUT_HEADER.join(","))?;
    }
    let report = run_blocks(
        &mut reader,
        input_name,
        &mut output,
        |block| fk_all_block(platform, &columns, block, format, reference, input_name),
        diagnostics,
    )?;
    output.flush()?;
    Ok(report)
}

/// Reads poses as [`ik_batch`] does and writes them back, parsed and re-formatted, under the
/// header [`POSE_COLUMNS`] (bad rows are dropped and reported), on one thread. This is a
/// batch's own I/O, parsing and number formatting without the kinematics: the baseline of
/// the batch benchmark, and a way to check and normalise a pose file.
///
/// # Errors
/// When the header lacks a column, or reading or writing fails.
pub fn echo_poses(
    input: impl BufRead,
    input_name: &str,
    output: impl Write,
    diagnostics: &mut dyn FnMut(std::fmt::Arguments<'_>),
) -> Result<BatchReport> {
    let mut reader = LineReader::new(input);
    let columns = find_columns(&mut reader, POSE_COLUMNS, input_name)?;
    let mut output = std::io::BufWriter::with_capacity(1 << 16, output);
    writeln!(output, "{}", POSE_COLUMNS.join(","))?;
    let mut report = BatchReport::default();
    let mut buffer = ryu::Buffer::new();
    let mut bytes = Vec::with_capacity(256);
    while let Some(record) = reader
        .next_line()
        .with_context(|| format!("{input_name}: read error {}", reader_line(&report)))?
    {
        report.rows += 1;
        match parse_row(record.text, &columns) {
            Ok(values) => {
                bytes.clear();
                for (k, v) in values.iter().enumerate() {
                    if k > 0 {
                        bytes.push(b',');
                    }
                    push_float(&mut bytes, *v, &mut buffer);
                }
                bytes.push(b'\n');
                output.write_all(&bytes)?;
            }
            Err(message) => {
                report.bad += 1;
                diagnostics(format_args!(
                    "{input_name} line {}: {message}",
                    record.number
                ));
            }
        }
    }
    output.flush()?;
    Ok(report)
}

/// Largest change of any joint (mm) from one row to the next for which a batch FK row starts
/// from the previous row's pose rather than from the guess.
pub const WARM_START_MM: f64 = 10.0;

/// How a batch FK solves: the first guess and Newton's settings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FkSettings {
    /// The start of the first row, and of any row after a failed one.
    pub guess: Pose,
    /// Newton's method settings.
    pub options: FkOptions,
}

/// Batch forward kinematics: reads joint vectors (header `d1_mm..l3_mm`) and writes one pose
/// per row (header [`FK_OUTPUT_HEADER`], or JSON lines).
///
/// A row whose joint vector is within [`WARM_START_MM`] of the previous row's (a smooth
/// trajectory) is tracked from the previous row's pose ([`trislide::tracking::Tracker`]), so
/// the trajectory is followed on one assembly branch, and a row where it may have left that
/// branch (near a singularity, a change of the sign of det J, or a jump) gets a warning
/// through `diagnostics` (and in the JSON line's `warnings`, beside its `det_sign`); any
/// other row (the first, one after a failed row, or a jump) starts from `settings.guess`, so
/// unrelated rows are solved independently of their order. A row whose joints are outside
/// their ranges is solved and flagged unreachable.
///
/// # Errors
/// When the header lacks a column, or reading or writing fails.
pub fn fk_batch(
    platform: &Platform,
    input: impl BufRead,
    input_name: &str,
    output: impl Write,
    format: OutputFormat,
    settings: &FkSettings,
    diagnostics: &mut dyn FnMut(std::fmt::Arguments<'_>),
) -> Result<BatchReport> {
    let mut reader = LineReader::new(input);
    let columns = find_columns(&mut reader, JointVector::COLUMNS, input_name)?;
    let mut sink = Sink::new(output, format, &FK_OUTPUT_HEADER)?;
    let mut report = BatchReport::default();
    let mut tracker = Tracker::new(
        platform,
        settings.guess,
        TrackOptions {
            fk: settings.options,
            ..TrackOptions::default()
        },
    );
    // The previous row's joints, when it was solved.
    let mut previous: Option<JointVector> = None;
    while let Some(record) = reader
        .next_line()
        .with_context(|| format!("{input_name}: read error {}", reader_line(&report)))?
    {
        report.rows += 1;
        let line = record.number;
        let joints = match parse_row(record.text, &columns) {
            Ok(v) => JointVector::from_mm(v),
            Err(message) => {
                report.bad += 1;
                diagnostics(format_args!("{input_name} line {line}: {message}"));
                sink.write_failure(line, &message, None)?;
                previous = None;
                continue;
            }
        };
        let continues = previous.is_some_and(|q| {
            q.to_mm()
                .iter()
                .zip(joints.to_mm())
                .all(|(a, b)| (a - b).abs() <= WARM_START_MM)
        });
        if !continues {
            tracker.restart();
        }
        let solved = tracker.step(&joints).and_then(|tracked| {
            let placement = tracked.fk.placement;
            trislide::inverse_kinematics_at(platform, &placement).map(|ik| (tracked, ik))
        });
        match solved {
            Ok((tracked, ik)) => {
                previous = Some(joints);
                let fk = tracked.fk;
                for warning in &tracked.warnings {
                    diagnostics(format_args!("{input_name} line {line}: warning: {warning}"));
                }
                let cell = violations_cell(&ik.violations);
                if !ik.is_reachable() {
                    report.failed += 1;
                    diagnostics(format_args!(
                        "{input_name} line {line}: joints outside their limits: {cell}"
                    ));
                }
                match &mut sink {
                    Sink::Csv(w) => w.serialize((
                        fk.pose.to_mm_deg(),
                        fk.iterations,
                        fk.residual * 1000.0,
                        ik.is_reachable(),
                        cell,
                    ))?,
                    Sink::Json(w) => {
                        let mut value = fk_json(platform, &joints, &fk, &ik);
                        value["line"] = line.into();
                        value["det_sign"] = tracked.det_sign.into();
                        value["warnings"] = tracked
                            .warnings
                            .iter()
                            .map(|w| serde_json::Value::from(w.to_string()))
                            .collect();
                        writeln!(w, "{value}")?;
                    }
                }
            }
            Err(error) => {
                previous = None;
                let message = error.to_string();
                diagnostics(format_args!("{input_name} line {line}: {message}"));
                match &error {
                    Error::InvalidInput { .. } => report.bad += 1,
                    _ => report.failed += 1,
                }
                let progress = match error {
                    Error::NotConverged {
                        iterations,
                        residual,
                    } => Some((iterations, residual * 1000.0)),
                    _ => None,
                };
                sink.write_failure(line, &message, progress)?;
            }
        }
    }
    sink.finish()?;
    Ok(report)
}

/// The data row being read, for read errors (the line number is not at hand there).
fn reader_line(report: &BatchReport) -> String {
    format!("after data row {}", report.rows)
}

enum Sink<W: Write> {
    Csv(Box<csv::Writer<W>>),
    Json(std::io::BufWriter<W>),
}

impl<W: Write> Sink<W> {
    fn new(output: W, format: OutputFormat, header: &[&str]) -> Result<Self> {
        Ok(match format {
            OutputFormat::Csv => {
                let mut w = csv::Writer::from_writer(output);
                w.write_record(header)?;
                Self::Csv(Box::new(w))
            }
            OutputFormat::JsonLines => Self::Json(std::io::BufWriter::new(output)),
        })
    }

    /// A row for a failed input: `empty` empty fields, then `false` and the message.
    fn write_error(&mut self, line: u64, message: &str, empty: usize) -> Result<()> {
        match self {
            Self::Csv(w) => {
                for _ in 0..empty {
                    w.write_field("")?;
                }
                w.write_field("false")?;
                w.write_field(format!("error: {message}"))?;
                w.write_record(None::<&[u8]>)?;
            }
            Self::Json(w) => {
                let value = serde_json::json!({
                    "line": line, "reachable": false, "error": message,
                });
                writeln!(w, "{value}")?;
            }
        }
        Ok(())
    }

    /// A failed FK row: empty pose, the Newton steps and residual (mm) when known, `false`
    /// and the message.
    fn write_failure(
        &mut self,
        line: u64,
        message: &str,
        progress: Option<(usize, f64)>,
    ) -> Result<()> {
        match (self, progress) {
            (Self::Csv(w), Some((iterations, residual_mm))) => w.serialize((
                [None::<f64>; 6],
                iterations,
                residual_mm,
                false,
                format!("error: {message}"),
            ))?,
            (Self::Json(w), Some((iterations, residual_mm))) => {
                let value = serde_json::json!({
                    "line": line, "reachable": false, "error": message,
                    "iterations": iterations, "residual_mm": residual_mm,
                });
                writeln!(w, "{value}")?;
            }
            (sink, None) => sink.write_error(line, message, 8)?,
        }
        Ok(())
    }

    fn finish(self) -> Result<()> {
        match self {
            Self::Csv(mut w) => w.flush()?,
            Self::Json(mut w) => w.flush()?,
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_split_trimmed_and_unquoted() {
        let f = split_fields(" 1 , 2,\"a, \"\"b\"\"\" ,,x").unwrap();
        assert_eq!(f, ["1", "2", "a, \"b\"", "", "x"]);
        assert!(split_fields("\"open").is_err());
        assert!(split_fields("\"a\" b").is_err());
        assert_eq!(split_fields("").unwrap(), [""]);
    }

    #[test]
    fn line_numbers_count_blank_and_comment_lines() {
        let text = "\u{feff}# c\n\nh\r\n\n# c\n1\n2";
        let mut r = LineReader::new(text.as_bytes());
        let mut seen = Vec::new();
        while let Some(line) = r.next_line().unwrap() {
            seen.push((line.number, line.text.unwrap().to_string()));
        }
        assert_eq!(
            seen,
            [
                (3, "h".to_string()),
                (6, "1".to_string()),
                (7, "2".to_string())
            ]
        );
    }

    #[test]
    fn exit_status_ranks_bad_input_above_failures() {
        let mut r = BatchReport::default();
        assert_eq!(r.exit_status(), 0);
        r.failed = 1;
        assert_eq!(r.exit_status(), 1);
        r.bad = 1;
        assert_eq!(r.exit_status(), 2);
    }
}
