//! Recorded game telemetry for `trislide cue --packets`: the UDP datagrams of a packet capture
//! (pcap, as `tcpdump -w` writes it, or pcapng, Wireshark's and dumpcap's), in capture order at
//! their capture times, decoded by the named game's [`Decoder`] as `drive --game` decodes
//! live packets: the same checks, and the stream taken as restarted after
//! [`trislide::drive::telemetry::STREAM_GAP`] s without an accepted packet.
//!
//! The formats are read here, by their specifications (the tcpdump.org pcap and link-layer
//! pages, the IETF pcapng draft): the classic pcap file (either byte order, micro- or
//! nanosecond timestamps); pcapng's section headers (either byte order), interface
//! descriptions (link type, `if_tsresol`) and enhanced and obsolete packet blocks (simple
//! packet blocks carry no time and are counted with the other frames); link layers Ethernet
//! (with VLAN tags), Linux cooked capture v1 and v2 (`tcpdump -i any`), the BSD loopback
//! header and raw IP; IPv4 (its total length, so that an Ethernet frame's padding is not
//! taken) and IPv6 (hop-by-hop, routing and destination options skipped); UDP. A datagram
//! split into IP fragments is not put together again (counted with the frames that carry no
//! datagram). Crates exist for these (pcap-file, etherparse); together they took longer to
//! compile than every PNG encoder this command links, for the few hundred bytes of headers
//! a game's datagram sits behind. The tests write their pcapng files with pcap-file.
//!
//! The samples' times are the capture times less the first sample's; two samples captured at
//! the same time keep the later (`cue` feeds them as the live loop feeds its packets:
//! `trislide::drive::offline::cue_arrivals`). A file that stops being readable before its end (a capture
//! stopped while writing a frame) gives the frames before that, and says where it stopped.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result, bail};
use trislide::drive::Input;
use trislide::drive::offline::VehicleSample;
use trislide::drive::telemetry::{Decoder, Game};

use crate::shared::diagnostics::Diagnostics;

/// What a capture held besides its samples.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct CaptureCounts {
    /// Frames (captured packets) in the file.
    pub frames: usize,
    /// Frames that carry no whole UDP datagram: other protocols, IP fragments, frames cut
    /// short by the capture's snap length, link layers other than those read, packets
    /// without a time.
    pub not_udp: usize,
    /// UDP datagrams sent to a port other than the one asked for.
    pub other_port: usize,
    /// The ports those went to, with their counts.
    pub other_ports: BTreeMap<u16, usize>,
    /// Datagrams the game's decoder took.
    pub accepted: usize,
    /// Datagrams the decoder refused, by [`trislide::drive::telemetry::Rejection::name`].
    pub rejected: BTreeMap<&'static str, usize>,
    /// Where the file stopped being readable, when it did before its end (a capture stopped
    /// in the middle of writing a frame, or damaged): what was read up to there is kept.
    pub cut_short: Option<String>,
}

impl CaptureCounts {
    /// Datagrams refused, all reasons.
    #[must_use]
    pub fn rejected_total(&self) -> usize {
        self.rejected.values().sum()
    }

    /// `"12 size, 3 clock"`, or `"none"`.
    #[must_use]
    pub fn rejected_text(&self) -> String {
        if self.rejected.is_empty() {
            return "none".into();
        }
        self.rejected
            .iter()
            .map(|(reason, n)| format!("{n} {reason}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Link-layer types (tcpdump.org's LINKTYPE_ values).
mod link {
    pub const NULL: u32 = 0;
    pub const ETHERNET: u32 = 1;
    pub const RAW: u32 = 101;
    pub const LOOP: u32 = 108;
    pub const LINUX_SLL: u32 = 113;
    pub const IPV4: u32 = 228;
    pub const IPV6: u32 = 229;
    pub const LINUX_SLL2: u32 = 276;
}

fn be16(data: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_be_bytes(data.get(at..at + 2)?.try_into().ok()?))
}

/// The UDP datagram (destination port, payload) in an IPv4 or IPv6 packet, or `None`.
fn udp_in_ip(ip: &[u8]) -> Option<(u16, &[u8])> {
    let (protocol, mut udp) = match ip.first()? >> 4 {
        4 => {
            let header = usize::from(ip.first()? & 0x0F) * 4;
            let total = usize::from(be16(ip, 2)?);
            let fragment = be16(ip, 6)? & 0x3FFF; // more-fragments bit and offset
            if header < 20 || total < header || fragment != 0 {
                return None;
            }
            (*ip.get(9)?, ip.get(header..total)?)
        }
        6 => {
            let length = usize::from(be16(ip, 4)?);
            let (mut next, mut rest) = (*ip.get(6)?, ip.get(40..40 + length)?);
            // Hop-by-hop, routing and destination options: (next, length in 8 bytes beyond 8).
            while matches!(next, 0 | 43 | 60) {
                let skip = (usize::from(*rest.get(1)?) + 1) * 8;
                next = *rest.first()?;
                rest = rest.get(skip..)?;
            }
            (next, rest)
        }
        _ => return None,
    };
    if protocol != 17 {
        return None;
    }
    let length = usize::from(be16(udp, 4)?);
    if length < 8 {
        return None;
    }
    udp = udp.get(..length)?;
    Some((be16(udp, 2)?, udp.get(8..)?))
}

/// The UDP datagram (destination port, payload) a captured frame of link type `link`
/// carries, or `None`.
fn datagram(link: u32, frame: &[u8]) -> Option<(u16, &[u8])> {
    let ip = match link {
        link::ETHERNET => {
            // Destination, source, then the type, after any 802.1Q or 802.1ad tags.
            let mut at = 12;
            while matches!(be16(frame, at)?, 0x8100 | 0x88A8) {
                at += 4;
            }
            match be16(frame, at)? {
                0x0800 | 0x86DD => frame.get(at + 2..)?,
                _ => return None,
            }
        }
        link::LINUX_SLL => frame.get(16..)?,
        link::LINUX_SLL2 => frame.get(20..)?,
        link::NULL | link::LOOP => frame.get(4..)?,
        link::RAW | link::IPV4 | link::IPV6 => frame,
        _ => return None,
    };
    udp_in_ip(ip)
}

/// A frame: its capture time (s since the epoch, or any origin), link type and bytes.
struct Frame<'a> {
    time: f64,
    link: u32,
    data: &'a [u8],
}

/// Reads a file's words in its byte order.
#[derive(Clone, Copy)]
struct Order {
    big: bool,
}

impl Order {
    /// `N` bytes at `at`, little-endian first.
    fn bytes<const N: usize>(self, data: &[u8], at: usize) -> Option<[u8; N]> {
        let mut b: [u8; N] = data.get(at..at + N)?.try_into().ok()?;
        if self.big {
            b.reverse();
        }
        Some(b)
    }

    fn u16(self, data: &[u8], at: usize) -> Option<u16> {
        self.bytes(data, at).map(u16::from_le_bytes)
    }

    fn u32(self, data: &[u8], at: usize) -> Option<u32> {
        self.bytes(data, at).map(u32::from_le_bytes)
    }
}

/// A classic pcap file's byte order and timestamp unit (s) from its magic number, or `None`
/// for another file.
fn pcap_format(bytes: &[u8]) -> Option<(Order, f64)> {
    let magic = u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?);
    Some(match magic {
        0xA1B2_C3D4 => (Order { big: false }, 1e-6),
        0xA1B2_3C4D => (Order { big: false }, 1e-9),
        0xD4C3_B2A1 => (Order { big: true }, 1e-6),
        0x4D3C_B2A1 => (Order { big: true }, 1e-9),
        _ => return None,
    })
}

/// The frames of a classic pcap file (of [`pcap_format`]'s `order` and timestamp unit
/// `fraction`) to `each`; `Err` with where it stopped being readable.
fn pcap_frames(
    bytes: &[u8],
    (order, fraction): (Order, f64),
    mut each: impl FnMut(Frame<'_>),
) -> Result<(), String> {
    let link = order.u32(bytes, 20).ok_or("a pcap file header cut short")? & 0xFFFF;
    let mut at = 24;
    while at < bytes.len() {
        let record = (|| {
            let seconds = order.u32(bytes, at)?;
            let part = order.u32(bytes, at + 4)?;
            let length = order.u32(bytes, at + 8)? as usize;
            let data = bytes.get(at + 16..(at + 16).checked_add(length)?)?;
            Some((f64::from(seconds) + f64::from(part) * fraction, data))
        })();
        let Some((time, data)) = record else {
            return Err(format!("a pcap record cut short at byte {at}"));
        };
        each(Frame { time, link, data });
        at += 16 + data.len();
    }
    Ok(())
}

/// The frames of a pcapng file to `each`; `Err` with where it stopped being readable.
fn pcapng_frames(bytes: &[u8], mut each: impl FnMut(Frame<'_>)) -> Result<(), String> {
    // Per interface of the present section: its link type and the seconds of a time unit.
    let mut interfaces: Vec<(u32, f64)> = Vec::new();
    let mut order = Order { big: false };
    let mut at = 0;
    while at < bytes.len() {
        if bytes.get(at..at + 4) == Some(&[0x0A, 0x0D, 0x0D, 0x0A]) {
            // A section header: its byte-order magic sets the order of what follows.
            order = match bytes.get(at + 8..at + 12) {
                Some([0x4D, 0x3C, 0x2B, 0x1A]) => Order { big: false },
                Some([0x1A, 0x2B, 0x3C, 0x4D]) => Order { big: true },
                _ => {
                    return Err(format!(
                        "a pcapng section header without its byte-order magic at byte {at}"
                    ));
                }
            };
            interfaces.clear();
        }
        let cut = || format!("a pcapng block cut short at byte {at}");
        let kind = order.u32(bytes, at).ok_or_else(cut)?;
        let length = order.u32(bytes, at + 4).ok_or_else(cut)? as usize;
        if length < 12 || !length.is_multiple_of(4) {
            return Err(format!("a pcapng block of length {length} at byte {at}"));
        }
        let block = bytes
            .get(at..at.checked_add(length).ok_or_else(cut)?)
            .ok_or_else(cut)?;
        let body = &block[8..length - 4];
        match kind {
            // Interface description: link type, reserved, snap length, options.
            1 => {
                let link = u32::from(order.u16(body, 0).ok_or_else(cut)?);
                let mut unit = 1e-6;
                let mut options = body.get(8..).unwrap_or_default();
                while let (Some(code), Some(size)) = (order.u16(options, 0), order.u16(options, 2))
                {
                    let size = usize::from(size);
                    if code == 0 {
                        break;
                    }
                    if code == 9 && size == 1 {
                        let v = options.get(4).copied().unwrap_or(6);
                        unit = if v & 0x80 == 0 {
                            10f64.powi(-i32::from(v))
                        } else {
                            2f64.powi(-i32::from(v & 0x7F))
                        };
                    }
                    options = options.get(4 + size.div_ceil(4) * 4..).unwrap_or_default();
                }
                interfaces.push((link, unit));
            }
            // Enhanced packet (interface u32) and the obsolete packet block (interface u16,
            // drops u16): then the time's high and low words and the captured length.
            2 | 6 => {
                let interface = if kind == 6 {
                    order.u32(body, 0).ok_or_else(cut)? as usize
                } else {
                    usize::from(order.u16(body, 0).ok_or_else(cut)?)
                };
                let high = order.u32(body, 4).ok_or_else(cut)?;
                let low = order.u32(body, 8).ok_or_else(cut)?;
                let captured = order.u32(body, 12).ok_or_else(cut)? as usize;
                let data = body.get(20..20 + captured).ok_or_else(cut)?;
                let (link, unit) = interfaces
                    .get(interface)
                    .copied()
                    .unwrap_or((u32::MAX, 1e-6));
                let ticks = (u64::from(high) << 32) | u64::from(low);
                each(Frame {
                    time: ticks as f64 * unit,
                    link,
                    data,
                });
            }
            // A simple packet carries no time: a frame without a datagram to take.
            3 => each(Frame {
                time: 0.0,
                link: u32::MAX,
                data: &[],
            }),
            _ => {}
        }
        at += length;
    }
    Ok(())
}

/// The frames of the pcap or pcapng file at `path`, in file order, to `each`; where the file
/// stops being readable before its end, why (the frames before it were given).
///
/// # Errors
/// When the file cannot be read or is neither format.
fn frames(path: &Path, each: impl FnMut(Frame<'_>)) -> Result<Option<String>> {
    let origin = path.display();
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {origin}"))?;
    let stopped = if bytes.starts_with(&[0x0A, 0x0D, 0x0D, 0x0A]) {
        pcapng_frames(&bytes, each)
    } else if let Some(format) = pcap_format(&bytes).filter(|_| bytes.len() >= 24) {
        pcap_frames(&bytes, format, each)
    } else {
        bail!("{origin}: not a packet capture (pcap or pcapng, as tcpdump -w or Wireshark write)")
    };
    Ok(stopped.err())
}

/// The vehicle samples `game`'s packets in the capture at `path` give (decoded at `gravity`,
/// m/s², as `drive` decodes them), with only the datagrams to `port` when one is given; each
/// refused datagram reported to `diagnostics` (frame number and reason).
///
/// # Errors
/// When the file cannot be read, is no pcap or pcapng file, is damaged, or gives no sample.
pub fn read_capture(
    path: &Path,
    game: Game,
    port: Option<u16>,
    gravity: f64,
    diagnostics: &mut Diagnostics<'_>,
) -> Result<(Vec<VehicleSample>, CaptureCounts)> {
    let origin = path.display().to_string();
    let mut decoder = Decoder::new(game, gravity);
    let mut counts = CaptureCounts::default();
    let mut samples: Vec<VehicleSample> = Vec::new();
    let mut start: Option<f64> = None;
    let cut_short = frames(path, |frame| {
        counts.frames += 1;
        let Some((to, payload)) = datagram(frame.link, frame.data) else {
            counts.not_udp += 1;
            return;
        };
        if port.is_some_and(|p| p != to) {
            counts.other_port += 1;
            *counts.other_ports.entry(to).or_default() += 1;
            return;
        }
        let t = frame.time - *start.get_or_insert(frame.time);
        match decoder.decode_at(t, payload) {
            Ok(input) => {
                counts.accepted += 1;
                if let Some(Input::Vehicle {
                    specific_force,
                    angular_velocity,
                }) = input
                {
                    let sample = (t, specific_force, angular_velocity.map(f64::to_degrees));
                    match samples.last_mut() {
                        Some(last) if last.0 >= t => *last = sample,
                        _ => samples.push(sample),
                    }
                }
            }
            Err(reason) => {
                *counts.rejected.entry(reason.name()).or_default() += 1;
                diagnostics.report(format_args!(
                    "{origin} frame {}: a datagram of {} bytes to port {to} is not {}'s ({}: {})",
                    counts.frames,
                    payload.len(),
                    game.title(),
                    reason.name(),
                    reason.expected(game),
                ));
            }
        }
    })?
    .map(|why| format!("after frame {}: {why}", counts.frames));
    counts.cut_short = cut_short;
    let Some(first) = samples.first().map(|s| s.0) else {
        let ports = counts
            .other_ports
            .iter()
            .map(|(p, n)| format!("{n} to port {p}"))
            .collect::<Vec<_>>()
            .join(", ");
        bail!(
            "{origin}: no {} motion in its {} frames ({} UDP datagrams{}, {} refused: {}){}",
            game.title(),
            counts.frames,
            counts.frames - counts.not_udp,
            port.map_or(String::new(), |p| format!(
                ", {} to a port other than {p} ({ports})",
                counts.other_port
            )),
            counts.rejected_total(),
            counts.rejected_text(),
            counts
                .cut_short
                .as_ref()
                .map_or(String::new(), |why| format!(
                    "; the capture stops being readable {why}"
                )),
        );
    };
    for s in &mut samples {
        s.0 -= first;
    }
    Ok((samples, counts))
}
