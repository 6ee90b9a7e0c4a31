//! The desktop app (feature `gui`): eframe with the wgpu backend, egui_plot, and our own wgpu pass for
//! the 3D view. It drives the same `Simulation` as the headless commands.

mod app;
mod band;
mod exports;
mod history;
mod live;
mod loops;
mod numbers;
mod panel;
mod pinned;
mod plots;
pub use plots::time_step;
mod preview;
pub mod scene;
mod sensing;
pub mod session;
mod stream;
mod tune;
mod widgets;
pub mod workbench;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use eframe::egui;

pub use app::{AppOptions, FrameTimes, QuadsimApp, ScreenshotRequest};
pub use history::History;
pub use live::LiveRun;
pub use pinned::Pinned;
pub use plots::envelope;
pub use preview::{Preview, PreviewWorker};
pub use tune::{Offer, Tuner};

use crate::scenario::{Scenario, Setting};

/// `quadsim gui` options.
#[derive(Clone, Debug, Default)]
pub struct GuiArgs {
    pub scenario: Option<PathBuf>,
    pub overrides: Vec<Setting>,
    pub screenshot: Option<PathBuf>,
    pub at: f64,
    pub size: Option<[u32; 2]>,
    /// "Stream to Rerun" from the start, to this viewer; or why it could not be reached.
    pub viewer: Option<crate::record::Viewer>,
    pub viewer_error: Option<String>,
}

/// Parses `WxH`.
pub fn parse_size(text: &str) -> Result<[u32; 2]> {
    let (w, h) = text.split_once(['x', 'X']).with_context(|| format!("--size {text}: expected WxH, e.g. 1280x800"))?;
    let parse = |v: &str| v.trim().parse::<u32>().ok().filter(|v| (64..=8192).contains(v));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok([w, h]),
        _ => bail!("--size {text}: width and height must be whole numbers of pixels in [64, 8192]"),
    }
}

/// Opens the desktop app; with a screenshot path, renders one window to it and exits.
pub fn launch(args: GuiArgs) -> Result<ExitCode> {
    // A scenario that does not load is shown as an error in the app, which opens the paper's experiment.
    let loaded = match &args.scenario {
        Some(p) => Scenario::load(p, &args.overrides),
        None => Scenario::paper().with_settings(&args.overrides),
    };
    let (scenario, load_error) = match loaded {
        Ok(s) => (s, None),
        Err(e) => {
            eprintln!("error: {e}; the app opens the paper's experiment instead");
            (Scenario::paper(), Some(e.to_string()))
        }
    };
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        eprintln!(
            "error: quadsim gui needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set.\n\
             Without one, use the headless commands:\n  \
             quadsim run scenarios/paper_spiral.toml --rrd paper.rrd   (then: rerun paper.rrd)\n  \
             quadsim compare scenarios/paper_spiral.toml --controllers smc-ieso,smc,pid\n\
             or start the app under a virtual display: xvfb-run quadsim gui"
        );
        return Ok(ExitCode::from(2));
    }
    if args.screenshot.is_some() && args.at > scenario.sim.duration {
        eprintln!(
            "warning: --at {} s is past the end of the run (sim.duration = {} s): the screenshot shows t = {} s",
            args.at, scenario.sim.duration, scenario.sim.duration
        );
    }
    if let Some(path) = &args.screenshot {
        // Fail before opening a window if the picture could not be written.
        drop(crate::support::output::Output::create_binary("--screenshot", path)?);
    }
    let size = args.size.unwrap_or([1440, 900]);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([size[0] as f32, size[1] as f32])
            .with_title("quadsim")
            .with_resizable(args.screenshot.is_none()),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    // Screenshot mode reads no stored layout or session and stores none: a storage file that never exists.
    let options = match &args.screenshot {
        Some(_) => eframe::NativeOptions {
            persist_window: false,
            persistence_path: Some(std::env::temp_dir().join(format!("quadsim-no-session-{}.ron", std::process::id()))),
            ..options
        },
        None => options,
    };
    // The last session is restored when the app opens on nothing in particular (no scenario, no --set).
    let restore = args.scenario.is_none() && args.overrides.is_empty() && args.screenshot.is_none();
    let app_options = AppOptions {
        scenario_path: args.scenario.clone().filter(|_| load_error.is_none()),
        scenario: Some(scenario),
        screenshot: args.screenshot.clone().map(|path| ScreenshotRequest { path, at: args.at }),
        autoplay: args.screenshot.is_none(),
        load_error,
        viewer: args.viewer.clone(),
        viewer_error: args.viewer_error.clone(),
        session: None,
    };
    let create = move |cc: &eframe::CreationContext<'_>| {
        let mut app_options = app_options;
        if restore {
            app_options.session = cc.storage.and_then(|s| s.get_string(session::STORAGE_KEY));
        }
        Ok(Box::new(QuadsimApp::new(cc, app_options)) as Box<dyn eframe::App>)
    };
    eframe::run_native("quadsim", options, Box::new(create)).map_err(|e| {
        anyhow::anyhow!(
            "the desktop app could not start: {e}. The headless commands need no display: quadsim run --help"
        )
    })?;
    if let Some(path) = &args.screenshot {
        if !path.exists() {
            bail!("the window closed before the screenshot {} was written", path.display());
        }
        println!("screenshot: {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
