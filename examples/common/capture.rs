//! `--screenshot FILE --frames N`: render N frames, save the last as a PNG,
//! exit.

use bevy::prelude::*;
use bevy::render::view::window::screenshot::{Screenshot, ScreenshotCaptured};
use std::path::PathBuf;

/// Takes the screenshot after `frames` frames and exits.
pub struct CapturePlugin {
    /// Where the PNG goes.
    pub path: PathBuf,
    /// Frames to render first.
    pub frames: u32,
}

#[derive(Resource)]
struct Capture {
    path: PathBuf,
    frames: u32,
    seen: u32,
    requested: bool,
}

/// Frames to wait for the capture before giving up.
const PATIENCE: u32 = 600;

impl Plugin for CapturePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(Capture {
            path: self.path.clone(),
            frames: self.frames.max(1),
            seen: 0,
            requested: false,
        })
        .add_systems(Last, count);
    }
}

fn count(mut commands: Commands, mut capture: ResMut<Capture>, mut exit: MessageWriter<AppExit>) {
    capture.seen += 1;
    if !capture.requested && capture.seen >= capture.frames {
        capture.requested = true;
        let path = capture.path.clone();
        commands.spawn(Screenshot::primary_window()).observe(
            move |captured: On<ScreenshotCaptured>, mut exit: MessageWriter<AppExit>| {
                let saved = captured
                    .image
                    .clone()
                    .try_into_dynamic()
                    .map_err(|e| e.to_string())
                    .and_then(|image| image.to_rgb8().save(&path).map_err(|e| e.to_string()));
                match saved {
                    Ok(()) => {
                        info!("screenshot saved to {}", path.display());
                        exit.write(AppExit::Success);
                    }
                    Err(e) => {
                        error!("cannot save the screenshot to {}: {e}", path.display());
                        exit.write(AppExit::error());
                    }
                }
            },
        );
    }
    if capture.seen > capture.frames + PATIENCE {
        error!("no screenshot after {PATIENCE} more frames");
        exit.write(AppExit::error());
    }
}
