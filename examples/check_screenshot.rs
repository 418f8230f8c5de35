//! `check-screenshot FILE.png R,G,B [R,G,B …]`: exits 0 if the picture holds
//! at least 200 pixels within a small distance of each colour (a ring's
//! fill), 1 otherwise, naming what is missing. CI runs it on every
//! example's screenshot.

use std::process::ExitCode;

/// Largest per-channel difference still counted as the colour.
const TOLERANCE: i32 = 12;
/// Pixels of a colour needed to count as a ring on screen.
const MIN_PIXELS: usize = 200;

fn parse(spec: &str) -> Option<[u8; 3]> {
    let mut it = spec.split(',').map(|c| c.trim().parse::<u8>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some((path, colours)) = args.split_first().filter(|(_, c)| !c.is_empty()) else {
        eprintln!("usage: check-screenshot FILE.png R,G,B [R,G,B ...]");
        return ExitCode::FAILURE;
    };
    let image = match image::open(path) {
        Ok(i) => i.to_rgb8(),
        Err(e) => {
            eprintln!("{path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut ok = true;
    for spec in colours {
        let Some(c) = parse(spec) else {
            eprintln!("not a colour: {spec} (want R,G,B)");
            return ExitCode::FAILURE;
        };
        let count = image
            .pixels()
            .filter(|p| (0..3).all(|k| (p.0[k] as i32 - c[k] as i32).abs() <= TOLERANCE))
            .count();
        println!("{path}: {count} pixels of {spec}");
        ok &= count >= MIN_PIXELS;
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        eprintln!("{path}: a ring colour is missing (fewer than {MIN_PIXELS} pixels)");
        ExitCode::FAILURE
    }
}
