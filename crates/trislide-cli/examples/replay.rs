//! Replays a vehicle-motion CSV (or a built-in scenario) to a running `trislide drive` at
//! 60 Hz and records the set-points that come back.
//!
//! ```sh
//! trislide drive --listen 127.0.0.1:9000 --send 127.0.0.1:9001 &
//! cargo run --release --example replay -- braking 127.0.0.1:9000 127.0.0.1:9001 back.csv
//! ```
//!
//! Arguments: a vehicle CSV or scenario name, `drive`'s listen address, the address to
//! receive on (`drive`'s `--send`), and the CSV to record to
//! (`arrival_s,time_s,sequence,status,d1_mm..l3_mm,d1_mm_s..l3_mm_s`).

use std::io::Write;
use std::net::UdpSocket;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, to, listen, output] = args.as_slice() else {
        anyhow::bail!("usage: replay VEHICLE_CSV|SCENARIO DRIVE_LISTEN_ADDR RECEIVE_ADDR OUT_CSV");
    };
    let samples = if std::path::Path::new(input).exists() {
        let mut diagnostics = trislide_cli::shared::diagnostics::Diagnostics::stderr(true);
        trislide_cli::shared::vehicle::read_vehicle(std::path::Path::new(input), &mut diagnostics)?
            .0
    } else {
        trislide_cli::shared::vehicle::scenario(input)?
    };
    let socket = UdpSocket::bind(listen)?;
    let received =
        trislide_cli::shared::packets::replay(&socket, to.parse()?, &samples, 60.0, 1.0)?;
    let mut out = std::io::BufWriter::new(std::fs::File::create(output)?);
    writeln!(
        out,
        "arrival_s,time_s,sequence,status,d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,d1_mm_s,d2_mm_s,d3_mm_s,l1_mm_s,l2_mm_s,l3_mm_s"
    )?;
    for (arrival, p) in &received {
        let values: Vec<String> = p
            .positions
            .iter()
            .chain(&p.speeds)
            .map(|v| v.to_string())
            .collect();
        writeln!(
            out,
            "{arrival},{},{},{},{}",
            p.time,
            p.sequence,
            p.status,
            values.join(",")
        )?;
    }
    eprintln!(
        "replayed {} samples, received {} set-points",
        samples.len(),
        received.len()
    );
    Ok(())
}
