//! What the command prints: JSON objects and text tables, in millimetres and degrees.

use std::fmt::Write as _;
use std::io::{self, IsTerminal};

use serde_json::{Value, json};
use trislide::{ForwardKinematics, InverseKinematics, JointVector, Platform, Pose, Violation};

pub use trislide::answers::{joints_json, pose_json, pose_mm_deg_json, violation_json};
pub use trislide::batch::violations_cell;

/// Appends [`violations_cell`] to `out`, without the formatting machinery: the code from its
/// pieces, the excess as `Display` writes it.
pub fn write_violations_cell(out: &mut Vec<u8>, violations: &[Violation]) {
    let mut digits = ryu::Buffer::new();
    for (k, v) in violations.iter().enumerate() {
        let (_, _, excess, unit) = v.in_display_units();
        if k > 0 {
            out.push(b';');
        }
        write_code(out, v);
        out.push(b'=');
        // Rounded to 1e-6 and written in shortest form: cheap, and exact enough to read.
        push_display(out, (excess * 1e6).round() / 1e6, &mut digits);
        out.extend_from_slice(unit.as_bytes());
    }
}

/// Appends [`Violation::code`].
fn write_code(out: &mut Vec<u8>, v: &Violation) {
    let (prefix, suffix) = v.code_affixes();
    out.extend_from_slice(prefix.as_bytes());
    json_integer(out, v.leg as u64);
    if let Some(other) = v.code_other_leg() {
        json_integer(out, other as u64);
    }
    out.extend_from_slice(suffix.as_bytes());
}

/// Appends `v` as `format!("{v}")` writes it: the shortest round-trip digits in decimal
/// notation, no `.0` on a whole number. By ryu where its answer is the same: between 1e-5
/// and 1e16 (where ryu writes decimal notation too) and with at most 15 significant digits
/// (so the shortest decimal is unique: two 15-digit decimals are farther apart than a
/// double's rounding interval, and no tie-break can differ); elsewhere by the formatter.
fn push_display(out: &mut Vec<u8>, v: f64, digits: &mut ryu::Buffer) {
    if (1e-5..1e16).contains(&v.abs()) {
        let text = digits.format_finite(v);
        let text = text.strip_suffix(".0").unwrap_or(text);
        // The significant digits: from the first non-zero digit to the last.
        let (mut first, mut last) = (None, 0);
        for (k, d) in text.bytes().filter(u8::is_ascii_digit).enumerate() {
            if d != b'0' {
                first.get_or_insert(k);
                last = k;
            }
        }
        if let Some(first) = first
            && last - first < 15
        {
            out.extend_from_slice(text.as_bytes());
            return;
        }
    }
    use std::io::Write as _;
    let _ = write!(out, "{v}");
}

/// Appends a number as `serde_json` writes it (shortest round trip by zmij; `null` when not
/// finite).
#[inline(always)]
fn json_number(out: &mut Vec<u8>, digits: &mut zmij::Buffer, v: f64) {
    if v == 0.0 {
        out.extend_from_slice(if v.is_sign_negative() {
            b"-0.0"
        } else {
            b"0.0"
        });
    } else if v.is_finite() {
        out.extend_from_slice(digits.format_finite(v).as_bytes());
    } else {
        out.extend_from_slice(b"null");
    }
}

/// Appends an unsigned integer in decimal.
fn json_integer(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
}

/// Appends `[a,b,c]`.
#[inline(always)]
fn json_triple(out: &mut Vec<u8>, digits: &mut zmij::Buffer, v: [f64; 3]) {
    out.push(b'[');
    json_number(out, digits, v[0]);
    out.push(b',');
    json_number(out, digits, v[1]);
    out.push(b',');
    json_number(out, digits, v[2]);
    out.push(b']');
}

/// Appends `text` as a JSON string, escaped as `serde_json` escapes it.
fn write_json_string(out: &mut Vec<u8>, text: &str) {
    out.push(b'"');
    if !text.bytes().any(|b| b == b'"' || b == b'\\' || b < 0x20) {
        out.extend_from_slice(text.as_bytes());
        out.push(b'"');
        return;
    }
    for &b in text.as_bytes() {
        match b {
            b'"' => out.extend_from_slice(b"\\\""),
            b'\\' => out.extend_from_slice(b"\\\\"),
            b'\n' => out.extend_from_slice(b"\\n"),
            b'\r' => out.extend_from_slice(b"\\r"),
            b'\t' => out.extend_from_slice(b"\\t"),
            0x08 => out.extend_from_slice(b"\\b"),
            0x0c => out.extend_from_slice(b"\\f"),
            0..0x20 => {
                const HEX: &[u8; 16] = b"0123456789abcdef";
                out.extend_from_slice(b"\\u00");
                out.push(HEX[usize::from(b >> 4)]);
                out.push(HEX[usize::from(b & 15)]);
            }
            _ => out.push(b),
        }
    }
    out.push(b'"');
}

/// Numbers formatted once and written several times.
struct Formatted {
    text: [[u8; 32]; 6],
    len: [usize; 6],
}

impl Formatted {
    fn new(values: &[f64; 6], digits: &mut zmij::Buffer) -> Self {
        let mut f = Self {
            text: [[0; 32]; 6],
            len: [0; 6],
        };
        for (k, &v) in values.iter().enumerate() {
            let text: &[u8] = if v.is_finite() {
                digits.format_finite(v).as_bytes()
            } else {
                b"null"
            };
            f.text[k][..text.len()].copy_from_slice(text);
            f.len[k] = text.len();
        }
        f
    }

    #[inline(always)]
    fn push(&self, out: &mut Vec<u8>, k: usize) {
        out.extend_from_slice(&self.text[k][..self.len[k]]);
    }
}

/// Appends the six joint values as `"d1_mm":..,..,"l3_mm":..` (no braces).
#[inline(always)]
fn json_joints(out: &mut Vec<u8>, q: &Formatted) {
    out.extend_from_slice(b"\"d1_mm\":");
    q.push(out, 0);
    out.extend_from_slice(b",\"d2_mm\":");
    q.push(out, 1);
    out.extend_from_slice(b",\"d3_mm\":");
    q.push(out, 2);
    out.extend_from_slice(b",\"l1_mm\":");
    q.push(out, 3);
    out.extend_from_slice(b",\"l2_mm\":");
    q.push(out, 4);
    out.extend_from_slice(b",\"l3_mm\":");
    q.push(out, 5);
}

/// Appends [`ik_json`] (compact, with `"line"` last when given) to `out`: the same text as
/// `serde_json` writes, built without a `Value` (keys as literals, numbers by zmij as
/// `serde_json` formats them). `machine_json` is the machine's name as a JSON string (quoted
/// and escaped).
pub fn write_ik_json(
    out: &mut Vec<u8>,
    machine_json: &str,
    pose_mm_deg: &[f64; 6],
    ik: &InverseKinematics,
    line: Option<u64>,
    digits: &mut zmij::Buffer,
) {
    // The joint values appear three times (top level, `joints`, each leg's `d_mm`, `l_mm`):
    // formatted once.
    let q = Formatted::new(&ik.joints.to_mm(), digits);
    out.push(b'{');
    json_joints(out, &q);
    out.extend_from_slice(if ik.is_reachable() {
        b",\"reachable\":true,\"violations\":["
    } else {
        b",\"reachable\":false,\"violations\":["
    });
    for (k, v) in ik.violations.iter().enumerate() {
        let (value, bound, excess, unit) = v.in_display_units();
        if k > 0 {
            out.push(b',');
        }
        out.extend_from_slice(b"{\"limit\":\"");
        write_code(out, v);
        out.push(b'"');
        out.extend_from_slice(b",\"leg\":");
        json_integer(out, v.leg as u64);
        out.extend_from_slice(b",\"other_leg\":");
        match v.other_leg {
            Some(o) => json_integer(out, o as u64),
            None => out.extend_from_slice(b"null"),
        }
        out.extend_from_slice(b",\"value\":");
        json_number(out, digits, value);
        out.extend_from_slice(b",\"bound\":");
        json_number(out, digits, bound);
        out.extend_from_slice(b",\"excess\":");
        json_number(out, digits, excess);
        out.extend_from_slice(b",\"unit\":");
        write_json_string(out, unit);
        out.extend_from_slice(b",\"message\":");
        let mut message = String::with_capacity(96);
        v.write_message(&mut message);
        write_json_string(out, &message);
        out.push(b'}');
    }
    out.extend_from_slice(b"],\"machine\":");
    out.extend_from_slice(machine_json.as_bytes());
    let p = pose_mm_deg;
    out.extend_from_slice(b",\"pose\":{\"x_mm\":");
    json_number(out, digits, p[0]);
    out.extend_from_slice(b",\"y_mm\":");
    json_number(out, digits, p[1]);
    out.extend_from_slice(b",\"z_mm\":");
    json_number(out, digits, p[2]);
    out.extend_from_slice(b",\"roll_deg\":");
    json_number(out, digits, p[3]);
    out.extend_from_slice(b",\"pitch_deg\":");
    json_number(out, digits, p[4]);
    out.extend_from_slice(b",\"yaw_deg\":");
    json_number(out, digits, p[5]);
    out.extend_from_slice(b"},\"joints\":{");
    json_joints(out, &q);
    out.extend_from_slice(b"},\"legs\":[");
    for (i, leg) in ik.legs.iter().enumerate() {
        out.extend_from_slice(match i {
            0 => b"{\"leg\":1,\"d_mm\":",
            1 => b",{\"leg\":2,\"d_mm\":",
            _ => b",{\"leg\":3,\"d_mm\":",
        });
        // `d_mm` and `l_mm` are the joint values (with any reading offsets), as in `joints`.
        q.push(out, i);
        out.extend_from_slice(b",\"l_mm\":");
        q.push(out, 3 + i);
        out.extend_from_slice(b",\"slide_margin_mm\":");
        json_number(out, digits, ik.slide_margin[i] * 1000.0);
        out.extend_from_slice(b",\"leg_margin_mm\":");
        json_number(out, digits, ik.leg_margin[i] * 1000.0);
        out.extend_from_slice(b",\"tilt_deg\":");
        json_number(out, digits, leg.tilt().to_degrees());
        out.extend_from_slice(b",\"cone_deg\":");
        json_number(out, digits, leg.cone_angle().to_degrees());
        out.extend_from_slice(b",\"axis\":");
        json_triple(out, digits, [leg.axis.x, leg.axis.y, leg.axis.z]);
        out.extend_from_slice(b",\"joint_mm\":");
        let mm = |v: &trislide::math::Vector3| [v.x * 1000.0, v.y * 1000.0, v.z * 1000.0];
        json_triple(out, digits, mm(&leg.joint));
        out.extend_from_slice(b",\"carriage_mm\":");
        json_triple(out, digits, mm(&leg.carriage));
        out.push(b'}');
    }
    out.push(b']');
    if let Some(line) = line {
        out.extend_from_slice(b",\"line\":");
        json_integer(out, line);
    }
    out.push(b'}');
}

/// The full JSON of an inverse-kinematics answer: first the columns of a batch CSV row
/// (`d1_mm`..`l3_mm`, `reachable`, and `violations` as a list of objects), then `machine`,
/// `pose`, `joints` (the same values nested) and `legs` (per-leg detail).
///
/// `pose_mm_deg` is echoed as given (mm and degrees), so the answer repeats the request
/// exactly.
#[must_use]
pub fn ik_json(platform: &Platform, pose_mm_deg: &[f64; 6], ik: &InverseKinematics) -> Value {
    let legs: Vec<Value> = ik
        .legs
        .iter()
        .enumerate()
        .map(|(i, leg)| {
            json!({
                "leg": i + 1,
                "d_mm": ik.joints.slide[i] * 1000.0,
                "l_mm": ik.joints.leg[i] * 1000.0,
                "slide_margin_mm": ik.slide_margin[i] * 1000.0,
                "leg_margin_mm": ik.leg_margin[i] * 1000.0,
                "tilt_deg": leg.tilt().to_degrees(),
                "cone_deg": leg.cone_angle().to_degrees(),
                "axis": [leg.axis.x, leg.axis.y, leg.axis.z],
                "joint_mm": [leg.joint.x * 1000.0, leg.joint.y * 1000.0, leg.joint.z * 1000.0],
                "carriage_mm": [leg.carriage.x * 1000.0, leg.carriage.y * 1000.0, leg.carriage.z * 1000.0],
            })
        })
        .collect();
    let mut value = joints_json(&ik.joints);
    value["reachable"] = ik.is_reachable().into();
    value["violations"] = ik.violations.iter().map(violation_json).collect();
    value["machine"] = platform.name().into();
    value["pose"] = pose_mm_deg_json(pose_mm_deg);
    value["joints"] = joints_json(&ik.joints);
    value["legs"] = legs.into();
    value
}

/// The full JSON of a forward-kinematics answer: first the columns of a batch CSV row
/// (`x_mm`..`yaw_deg`, `iterations`, `residual` in mm, `reachable`, `violations` as a list),
/// then `machine`, `joints`, `pose` (the same pose nested) and `residual_mm`.
#[must_use]
pub fn fk_json(
    platform: &Platform,
    joints: &JointVector,
    fk: &ForwardKinematics,
    ik: &InverseKinematics,
) -> Value {
    let mut value = pose_json(&fk.pose);
    value["iterations"] = fk.iterations.into();
    value["residual"] = (fk.residual * 1000.0).into();
    value["reachable"] = ik.is_reachable().into();
    value["violations"] = ik.violations.iter().map(violation_json).collect();
    value["machine"] = platform.name().into();
    value["joints"] = joints_json(joints);
    value["pose"] = pose_json(&fk.pose);
    value["residual_mm"] = (fk.residual * 1000.0).into();
    value
}

/// Every assembly mode as JSON: `{"count", "solutions": [{"pose", "residual_mm",
/// "reachable", "det_sign", "violations"}], "odd_count_reason"}` (`null` for an even count).
///
/// # Errors
/// Only for a pose the library rejects (not from [`trislide::assembly_modes::assembly_modes`]).
pub fn assembly_modes_json(
    platform: &Platform,
    modes: &[trislide::assembly_modes::AssemblyMode],
) -> trislide::Result<Value> {
    let mut list = Vec::with_capacity(modes.len());
    for m in modes {
        let ik = trislide::inverse_kinematics(platform, &m.pose)?;
        list.push(serde_json::json!({
            "pose": pose_json(&m.pose),
            "residual_mm": m.residual * 1000.0,
            "reachable": ik.is_reachable(),
            "det_sign": m.det_sign,
            "violations": ik.violations.iter().map(violation_json).collect::<Vec<_>>(),
        }));
    }
    let reason = trislide::assembly_modes::odd_count_reason(platform, modes)?;
    Ok(serde_json::json!({
        "count": modes.len(),
        "solutions": list,
        "odd_count_reason": reason.map(|r| r.to_string()),
    }))
}

/// A buffered writer to `path`, or to standard output for `None` or `-`.
///
/// # Errors
/// When the file cannot be created.
pub fn open_output(path: Option<&std::path::Path>) -> anyhow::Result<Box<dyn std::io::Write>> {
    use anyhow::Context;
    let inner: Box<dyn std::io::Write> = match path {
        Some(p) if p.as_os_str() != "-" => Box::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        ),
        _ => Box::new(std::io::stdout().lock()),
    };
    Ok(Box::new(std::io::BufWriter::new(inner)))
}

/// `v` rounded to 3 decimals for a table, without a sign on a value that rounds to zero.
#[must_use]
pub fn tidy(v: f64) -> f64 {
    if v.abs() < 5e-4 { 0.0 } else { v }
}

/// The pose as one line of text.
#[must_use]
pub fn pose_text(pose: &Pose) -> String {
    let v = pose.to_mm_deg().map(tidy);
    format!(
        "x {:.3} mm, y {:.3} mm, z {:.3} mm, roll {:.3}°, pitch {:.3}°, yaw {:.3}°",
        v[0], v[1], v[2], v[3], v[4], v[5]
    )
}

/// The joint table of an inverse-kinematics answer: each joint's value, range and margin,
/// each leg's tilt and cone angle, and the reachability.
#[must_use]
pub fn ik_text(platform: &Platform, ik: &InverseKinematics) -> String {
    let mut out = String::new();
    let [l_min, l_max] = platform.leg_length_range();
    let _ = writeln!(
        out,
        "{:<6}{:>12}{:>12}{:>12}{:>12}",
        "joint", "value mm", "min mm", "max mm", "margin mm"
    );
    // Carriages d1..d3 over [0, S_i], then legs l1..l3 over [l_min, l_max].
    for k in 0..6 {
        let i = k % 3;
        let (name, value, lo, hi, margin) = if k < 3 {
            let s_max = platform.slideways()[i].length;
            ("d", ik.joints.slide[i], 0.0, s_max, ik.slide_margin[i])
        } else {
            ("l", ik.joints.leg[i], l_min, l_max, ik.leg_margin[i])
        };
        let _ = writeln!(
            out,
            "{:<6}{:>12.3}{:>12.3}{:>12.3}{:>12.3}",
            format!("{name}{}", i + 1),
            value * 1000.0,
            lo * 1000.0,
            hi * 1000.0,
            tidy(margin * 1000.0)
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "{:<6}{:>12}{:>12}", "leg", "tilt deg", "cone deg");
    for (i, leg) in ik.legs.iter().enumerate() {
        let _ = writeln!(
            out,
            "{:<6}{:>12.3}{:>12.3}",
            i + 1,
            leg.tilt().to_degrees(),
            leg.cone_angle().to_degrees()
        );
    }
    let _ = writeln!(out);
    out.push_str(&reachability_text(&ik.violations));
    out
}

/// `reachable: yes`, or `reachable: NO` and one line per violated limit.
#[must_use]
pub fn reachability_text(violations: &[Violation]) -> String {
    if violations.is_empty() {
        return "reachable: yes\n".into();
    }
    let mut out = String::from("reachable: NO\n");
    for v in violations {
        let _ = writeln!(out, "  - {v}");
    }
    out
}

/// A progress bar on stderr when it is a terminal, else nothing.
pub fn progress_bar(what: &str) -> indicatif::ProgressBar {
    if io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(1000);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {percent}% ({elapsed}, {eta} left)",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_owned());
        bar
    } else {
        indicatif::ProgressBar::hidden()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use trislide::{ExplicitGeometry, Limits, inverse_kinematics};

    /// The batch's hand-written JSON line is byte for byte what `serde_json` writes for
    /// [`ik_json`] with the line number added: over reachable and unreachable poses, every
    /// kind of violation (optional limits on), and a machine name that needs escaping.
    #[test]
    fn the_written_json_is_serde_jsons() {
        let e = *trislide::Platform::paper_optimum().explicit_geometry();
        let limits = Limits {
            spherical_joint_cone: Some(20f64.to_radians()),
            leg_tilt_range: Some([-25f64.to_radians(), 20f64.to_radians()]),
            leg_clearance: Some(0.05),
        };
        let name = "rig \"A\\B\"\n\t\u{1}é";
        // Reading offsets too: the legs' `d_mm`, `l_mm` are the joint values with them.
        let platform = trislide::Platform::from_explicit(name, ExplicitGeometry { ..e }, limits)
            .and_then(|p| {
                p.with_reading_offsets(trislide::JointVector::from_mm([
                    0.7, -0.4, 1.1, -0.9, 0.3, 0.6,
                ]))
            })
            .unwrap();
        let machine_json = serde_json::Value::from(platform.name()).to_string();
        let mut digits = zmij::Buffer::new();
        let mut seen_unreachable = 0;
        for k in 0..400u32 {
            let t = f64::from(k);
            let pose = [
                (t * 7.3) % 300.0 - 150.0,
                (t * 3.1) % 260.0 - 130.0,
                (t * 1.7) % 200.0 - 100.0,
                (t * 0.9) % 50.0 - 25.0,
                (t * 1.3) % 50.0 - 25.0,
                (t * 2.9) % 80.0 - 40.0 + 1e-13 * t,
            ];
            let ik = inverse_kinematics(&platform, &Pose::from_mm_deg(pose)).unwrap();
            seen_unreachable += usize::from(!ik.is_reachable());
            let mut expected = ik_json(&platform, &pose, &ik);
            expected["line"] = (u64::from(k) * 1_000_003).into();
            let mut written = Vec::new();
            write_ik_json(
                &mut written,
                &machine_json,
                &pose,
                &ik,
                Some(u64::from(k) * 1_000_003),
                &mut digits,
            );
            assert_eq!(String::from_utf8(written).unwrap(), expected.to_string());
        }
        assert!(seen_unreachable > 100 && seen_unreachable < 400);
    }

    /// The cell written without the formatter is the one `format!` wrote: codes of every
    /// kind and excesses of every size (whole numbers, tiny ones, huge ones, zero).
    #[test]
    fn the_violations_cell_is_the_formatters() {
        use trislide::LimitKind::*;
        let kinds = [
            SlideMin,
            SlideMax,
            LegMin,
            LegMax,
            SphericalCone,
            TiltMin,
            TiltMax,
            Clearance,
        ];
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for round in 0..20_000 {
            let n = 1 + (next() % 3) as usize;
            let violations: Vec<Violation> = (0..n)
                .map(|_| {
                    let limit = kinds[(next() % 8) as usize];
                    let scale = 10f64.powi((next() % 24) as i32 - 12);
                    let excess = match round % 4 {
                        0 => (next() % 1000) as f64 * 1e-3,
                        1 => (next() % 5000) as f64 / 1e6,
                        _ => (next() >> 11) as f64 / (1u64 << 53) as f64 * scale,
                    };
                    Violation {
                        limit,
                        leg: 1 + (next() % 3) as usize,
                        other_leg: (limit == Clearance).then(|| 1 + (next() % 3) as usize),
                        value: 0.1 + excess,
                        bound: 0.1,
                    }
                })
                .collect();
            let mut expected = String::new();
            for (k, v) in violations.iter().enumerate() {
                let (_, _, excess, unit) = v.in_display_units();
                if k > 0 {
                    expected.push(';');
                }
                let excess = (excess * 1e6).round() / 1e6;
                expected.push_str(&format!("{}={excess}{unit}", v.code()));
            }
            // The fast writer gives the library's cell, byte for byte.
            let mut cell = Vec::new();
            write_violations_cell(&mut cell, &violations);
            assert_eq!(String::from_utf8(cell).unwrap(), expected);
            assert_eq!(violations_cell(&violations), expected);
        }
    }
}
